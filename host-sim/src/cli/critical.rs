//! `host-sim critical --max-rpm R [--json]`: critical speeds (damped frequency = 1x) up to `R`.

use super::{emit, RotorArgs};
use rotor::spec::run_limits::{GRID_POINTS, MAX_RPM_FLAG};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Highest speed searched, rpm.
    #[arg(long)]
    pub max_rpm: f64,
    /// Speeds of the bracketing grid (each a full eigen-solve); roots are then refined to machine precision.
    #[arg(long, default_value_t = 21)]
    pub grid_points: usize,
    /// JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub rotor: RotorArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    MAX_RPM_FLAG.check(a.max_rpm)?;
    GRID_POINTS.check_count(a.grid_points)?;
    let res = a.rotor.linear_rotor()?.critical_speeds(a.max_rpm, a.grid_points)?;
    emit(a.json, || res.to_json(), || res.table())
}
