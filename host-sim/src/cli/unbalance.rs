//! `host-sim unbalance --max-rpm R [--out DIR] [--json]`: linear unbalance response against speed.

use super::{print_json, RotorArgs};
use host_sim::analysis::campbell::speed_grid_rpm;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Highest speed, rpm.
    #[arg(long)]
    pub max_rpm: f64,
    /// Number of speeds from 0 to the maximum.
    #[arg(long, default_value_t = 401)]
    pub points: usize,
    /// Write unbalance.json, unbalance.csv and unbalance.png into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub rotor: RotorArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if !(a.max_rpm.is_finite() && a.max_rpm > 0.0) {
        anyhow::bail!("invalid --max-rpm {}: expected a speed > 0 rpm", a.max_rpm);
    }
    if !(2..=100_000).contains(&a.points) {
        anyhow::bail!("invalid --points {}: expected an integer in 2..=100000", a.points);
    }
    let rotor = a.rotor.linear_rotor()?;
    let res = rotor.unbalance_sweep(&speed_grid_rpm(a.max_rpm, a.points))?;
    if let Some(dir) = &a.out {
        res.write_all(dir)?;
    }
    if a.json {
        print_json(&res.to_json())
    } else {
        print!("{}", res.table());
        Ok(())
    }
}
