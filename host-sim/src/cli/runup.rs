//! `host-sim runup --from-rpm 600 --to-rpm 1800 --rate-rpm-s 200 [--json] [--out DIR]`: every law through the
//! first critical speed; the peak radius and the speed where it occurs.
//!
//! Every law first runs closed loop at the start speed for `--law-settle-s`, then the ramp; the rows cover the ramp
//! only, so a coast-down starts from each law's own steady state rather than from the 0 A settle.

use host_sim::sil::experiments::{self, RunupResult};
use rotor::integrate::SpeedProfile;
use rotor::spec::rpm_to_rad_s;
use rotor::spec::run_limits::{FROM_RPM, RATE_RPM_S, TO_RPM};

use super::compare::SilArgs;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[arg(long, default_value_t = 600.0, allow_hyphen_values = true)]
    pub from_rpm: f64,
    #[arg(long, default_value_t = 1800.0, allow_hyphen_values = true)]
    pub to_rpm: f64,
    /// Acceleration (rpm/s), > 0.
    #[arg(long, default_value_t = 200.0, allow_hyphen_values = true)]
    pub rate_rpm_s: f64,
    /// Closed loop at the start speed before the ramp (s), so each law starts the ramp from its own steady state.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub law_settle_s: f64,
    #[command(flatten)]
    pub sil: SilArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    FROM_RPM.check(a.from_rpm)?;
    TO_RPM.check(a.to_rpm)?;
    RATE_RPM_S.check(a.rate_rpm_s)?;
    let ramp_s = (a.to_rpm - a.from_rpm).abs() / a.rate_rpm_s;
    if ramp_s <= 0.0 {
        anyhow::bail!("`--from-rpm` and `--to-rpm` must differ");
    }
    if !(a.law_settle_s.is_finite() && (0.0..=100.0).contains(&a.law_settle_s)) {
        anyhow::bail!("invalid `--law-settle-s` = {}: expected 0 ..= 100 s", a.law_settle_s);
    }
    let spec = a.sil.spec()?;
    let settle = a.sil.settle_s.max(1e-6);
    let ramp_start = settle + a.law_settle_s.max(1e-6);
    let profile = SpeedProfile::piecewise_linear_rad_s(vec![
        (0.0, rpm_to_rad_s(a.from_rpm)),
        (settle, rpm_to_rad_s(a.from_rpm)),
        (ramp_start, rpm_to_rad_s(a.from_rpm)),
        (ramp_start + ramp_s, rpm_to_rad_s(a.to_rpm)),
    ])?;
    let scn = a.sil.scenario(spec, profile, ramp_start - settle + ramp_s, "--rate-rpm-s")?;
    let res = experiments::runup(&scn, ramp_start, a.sil.progress())?;
    a.sil.emit(&scn, &res, RunupResult::table, RunupResult::write_outputs)
}
