//! `host-sim critical --max-rpm R [--out DIR] [--json]`: critical speeds (damped frequency = 1x) up to `R`.

use super::{emit, prepare_out_dir, RotorArgs};
use anyhow::Context;
use rotor::analysis::campbell::CriticalSpeeds;
use rotor::spec::run_limits::{GRID_POINTS, MAX_RPM_FLAG};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Highest speed searched, rpm.
    #[arg(long, allow_hyphen_values = true)]
    pub max_rpm: f64,
    /// Speeds of the bracketing grid (each a full eigen-solve); roots are then refined to machine precision.
    #[arg(long, default_value_t = 21, allow_hyphen_values = true)]
    pub grid_points: usize,
    /// Write critical.json and critical.csv into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub rotor: RotorArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    MAX_RPM_FLAG.check(a.max_rpm)?;
    GRID_POINTS.check_count(a.grid_points)?;
    if let Some(dir) = &a.out {
        prepare_out_dir("--out", dir)?;
    }
    let res = a.rotor.linear_rotor()?.critical_speeds(a.max_rpm, a.grid_points)?;
    if let Some(dir) = &a.out {
        write_outputs(&res, dir)?;
    }
    emit(a.json, || res.to_json(), || res.table())
}

/// `critical.json` (as `--json` prints) and a tidy `critical.csv`: one row per critical speed, units in the names;
/// `whirl_kappa` is the whirl indicator (+1 forward circular, -1 backward, 0 planar).
fn write_outputs(res: &CriticalSpeeds, dir: &Path) -> anyhow::Result<()> {
    let json = dir.join("critical.json");
    std::fs::write(&json, serde_json::to_string_pretty(&res.to_json())?)
        .with_context(|| format!("writing {}", json.display()))?;
    let mut csv = String::from("mode,whirl,speed_rpm,freq_hz,damping_ratio,log_decrement,whirl_kappa\n");
    for c in &res.critical_speeds_rpm {
        let z = c.damping_ratio;
        let log_dec = rotor::analysis::campbell::log_dec(z);
        let whirl = format!("{:?}", c.whirl).to_lowercase();
        let _ =
            writeln!(csv, "{},{whirl},{:.3},{:.4},{:.4e},{:.4e},{:.4}", c.mode, c.rpm, c.freq_hz, z, log_dec, c.kappa);
    }
    let path = dir.join("critical.csv");
    std::fs::write(&path, csv).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
