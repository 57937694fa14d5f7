//! `host-sim modal --rpm R [--json] [--modes N] [--out DIR]`: damped modes at one speed.

use super::{check_modes, emit, prepare_out_dir, RotorArgs};
use rotor::spec::run_limits::MODAL_RPM;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Spin speed in rpm.
    #[arg(long, allow_hyphen_values = true)]
    pub rpm: f64,
    /// Number of modes, lowest frequency first.
    #[arg(long, default_value_t = 12, allow_hyphen_values = true)]
    pub modes: usize,
    /// JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write modes.json, modes.csv and mode_shapes.png into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub rotor: RotorArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    MODAL_RPM.check(a.rpm)?;
    if let Some(dir) = &a.out {
        prepare_out_dir("--out", dir)?;
    }
    let rotor = a.rotor.linear_rotor()?;
    check_modes(a.modes, &rotor)?;
    let res = rotor.damped_modes_rpm(a.rpm, a.modes)?;
    if let Some(dir) = &a.out {
        res.write_all(dir)?;
    }
    emit(a.json, || res.to_json(), || res.table())
}
