//! `host-sim unbalance --max-rpm R [--out DIR] [--json]`: linear unbalance response against speed.

use super::{emit, speed_grid, RotorArgs};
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
    let speeds = speed_grid(a.max_rpm, a.points, 100_000)?;
    let res = a.rotor.linear_rotor()?.unbalance_sweep(&speeds)?;
    if let Some(dir) = &a.out {
        res.write_all(dir)?;
    }
    emit(a.json, || res.to_json(), || res.table())
}
