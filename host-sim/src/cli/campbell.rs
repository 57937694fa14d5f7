//! `host-sim campbell --max-rpm R --out DIR`: Campbell diagram (campbell.png, campbell.csv, critical_speeds.json).

use super::{print_json, RotorArgs};
use host_sim::analysis::campbell::speed_grid_rpm;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Highest speed, rpm.
    #[arg(long)]
    pub max_rpm: f64,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of speeds from 0 to the maximum.
    #[arg(long, default_value_t = 41)]
    pub points: usize,
    /// Number of modes on the diagram.
    #[arg(long, default_value_t = 8)]
    pub modes: usize,
    /// Print the critical speeds as JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub rotor: RotorArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if !(a.max_rpm.is_finite() && a.max_rpm > 0.0) {
        anyhow::bail!("invalid --max-rpm {}: expected a speed > 0 rpm", a.max_rpm);
    }
    if !(2..=2000).contains(&a.points) {
        anyhow::bail!("invalid --points {}: expected an integer in 2..=2000", a.points);
    }
    let rotor = a.rotor.linear_rotor()?;
    let res = rotor.campbell(&speed_grid_rpm(a.max_rpm, a.points), a.modes)?;
    res.write_all(&a.out)?;
    if a.json {
        print_json(&res.critical.to_json())
    } else {
        print!("{}", res.critical.table());
        println!("wrote {}/campbell.png, campbell.csv, critical_speeds.json", a.out.display());
        Ok(())
    }
}
