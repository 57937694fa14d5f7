//! `host-sim campbell --max-rpm R --out DIR`: Campbell diagram with tracked modes (campbell.png, campbell.csv,
//! campbell.json, critical_speeds.json); prints the critical speeds and the tracked curves.

use super::{check_modes, emit, prepare_out_dir, speed_grid, RotorArgs};
use rotor::spec::run_limits::CAMPBELL_POINTS;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Highest speed, rpm.
    #[arg(long, allow_hyphen_values = true)]
    pub max_rpm: f64,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of speeds from 0 to the maximum.
    #[arg(long, default_value_t = 41, allow_hyphen_values = true)]
    pub points: usize,
    /// Number of modes on the diagram.
    #[arg(long, default_value_t = 8, allow_hyphen_values = true)]
    pub modes: usize,
    /// Print the critical speeds as JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub rotor: RotorArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let speeds = speed_grid(a.max_rpm, a.points, CAMPBELL_POINTS)?;
    prepare_out_dir("--out", &a.out)?;
    let rotor = a.rotor.linear_rotor()?;
    check_modes(a.modes, &rotor)?;
    let res = rotor.campbell(&speeds, a.modes)?;
    res.write_all(&a.out)?;
    emit(
        a.json,
        || res.critical.to_json(),
        || {
            format!(
                "{}\nTracked modes (MAC between consecutive speeds)\n{}wrote {}/campbell.png, campbell.csv, \
                 campbell.json, critical_speeds.json\n",
                res.critical.table(),
                res.curves_table(),
                a.out.display()
            )
        },
    )
}
