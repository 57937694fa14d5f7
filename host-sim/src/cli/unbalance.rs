//! `host-sim unbalance --max-rpm R [--out DIR] [--json]`: linear unbalance response against speed.

use super::{emit, prepare_out_dir, speed_grid, RotorArgs};
use rotor::spec::run_limits::UNBALANCE_POINTS;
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
    let speeds = speed_grid(a.max_rpm, a.points, UNBALANCE_POINTS)?;
    if let Some(dir) = &a.out {
        prepare_out_dir("--out", dir)?;
    }
    let res = a.rotor.linear_rotor()?.unbalance_sweep(&speeds)?;
    if let Some(dir) = &a.out {
        res.write_all(dir)?;
    }
    emit(a.json, || res.to_json(), || res.table())
}
