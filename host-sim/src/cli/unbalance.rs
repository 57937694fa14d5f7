//! `host-sim unbalance [--max-rpm R] [--out DIR] [--json]`: linear unbalance response against speed. Without
//! `--max-rpm` the range is chosen from the rotor's critical speeds: 1.5 times the highest critical speed up to
//! three times the operating speed (or twice the operating speed when there is none), so every critical speed near
//! the operating range is inside the sweep with margin beyond it.

use super::{emit, load_spec, prepare_out_dir, speed_grid, RotorArgs};
use rotor::spec::run_limits::UNBALANCE_POINTS;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Highest speed, rpm (default: from the critical speeds, see the command's doc).
    #[arg(long, allow_hyphen_values = true)]
    pub max_rpm: Option<f64>,
    /// Number of speeds from 0 to the maximum.
    #[arg(long, default_value_t = 401, allow_hyphen_values = true)]
    pub points: usize,
    /// Write unbalance.json, unbalance.csv (long format), unbalance.png, unbalance_bode.png, unbalance_polar.png,
    /// transmitted_force.png/.csv
    /// and deflected_shape_first_critical.png/.csv into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Leave the MRSFD out of the linear model. Without it the damper is included as its small-motion damping at
    /// the rig's field-off viscosity `sfd.mu_f_pa_s` (the damper at 0 A), or at `--damper-viscosity-pa-s`.
    #[arg(long, conflicts_with = "damper_viscosity_pa_s")]
    pub no_damper: bool,
    #[command(flatten)]
    pub rotor: RotorArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    // the flags first: a bad --points or --out fails before the eigen-solves of the default range
    if let Some(rpm) = a.max_rpm {
        speed_grid(rpm, a.points, UNBALANCE_POINTS)?;
    }
    UNBALANCE_POINTS.check_count(a.points)?;
    if let Some(dir) = &a.out {
        prepare_out_dir("--out", dir)?;
    }
    let spec = load_spec(&a.rotor.config)?;
    let mu = if a.no_damper { None } else { Some(a.rotor.damper_viscosity_pa_s.unwrap_or(spec.sfd.mu_f_pa_s)) };
    let lr = RotorArgs { damper_viscosity_pa_s: mu, ..a.rotor.clone() }.linear_rotor()?;
    let max_rpm = match a.max_rpm {
        Some(rpm) => rpm,
        None => default_max_rpm(&lr, spec.operation.speed_rpm)?,
    };
    let speeds = speed_grid(max_rpm, a.points, UNBALANCE_POINTS)?;
    let mut res = lr.unbalance_sweep(&speeds)?;
    if let Some(dir) = &a.out {
        let crit = lr.critical_speeds(max_rpm, 21)?;
        res.critical_rpm = crit.labels().into_iter().map(|(rpm, _, t)| (rpm, t)).collect();
        res.write_all(dir)?;
        if let Some(c) = crit.first_forward() {
            let what = format!("first forward critical, {:.0} rpm", c.rpm);
            lr.write_deflected_shape(dir, "first_critical", c.rpm, &what)?;
        }
    }
    emit(a.json, || res.to_json(), || res.table())
}

/// 1.5 x the highest critical speed up to 3 x the operating speed, else 2 x the operating speed; rounded up to
/// 100 rpm and kept within the `--max-rpm` bound.
pub(super) fn default_max_rpm(lr: &rotor::analysis::LinearRotor, operating_rpm: f64) -> anyhow::Result<f64> {
    let search = rotor::spec::run_limits::MAX_RPM_FLAG.max.min(3.0 * operating_rpm.max(100.0));
    let crit = lr.critical_speeds(search, 21)?;
    let top = crit.critical_speeds_rpm.iter().map(|c| c.rpm).fold(f64::NAN, f64::max);
    let raw = if top.is_finite() { 1.5 * top } else { 2.0 * operating_rpm };
    Ok(((raw / 100.0).ceil() * 100.0).clamp(100.0, rotor::spec::run_limits::MAX_RPM_FLAG.max))
}
