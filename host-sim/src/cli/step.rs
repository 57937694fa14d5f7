//! `host-sim step --rpm S --unbalance-factor F --at-s T [--limit-um R] [--laws ...] [--json] [--out DIR]`: every
//! law through a sudden change of the unbalance magnitude.

use host_sim::sil::step::{self, StepResult};
use rotor::integrate::SpeedProfile;
use rotor::spec::run_limits::{AT_S, UNBALANCE_FACTOR};
use rotor::spec::Num;

use super::compare::SilArgs;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Shaft speed (rpm); default: the rotor spec's `operation.speed_rpm`.
    #[arg(long, allow_hyphen_values = true)]
    pub rpm: Option<f64>,
    /// The unbalance magnitude after the step over the one before.
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub unbalance_factor: f64,
    /// Time of the step after the closed loop starts (s).
    #[arg(long, default_value_t = 1.5, allow_hyphen_values = true)]
    pub at_s: f64,
    /// Closed-loop duration (s), including the time before the step.
    #[arg(long, default_value_t = 3.5, allow_hyphen_values = true)]
    pub duration_s: f64,
    /// Only these controlled laws (comma-separated: on-off, fl, smc, fuzzy, limit, schedule, schedule-limit); `none` and `passive-max`
    /// always run.
    #[arg(long, value_delimiter = ',')]
    pub laws: Option<Vec<String>>,
    #[command(flatten)]
    pub sil: SilArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    UNBALANCE_FACTOR.check(a.unbalance_factor)?;
    AT_S.check(a.at_s)?;
    let spec = a.sil.spec()?;
    let rpm = super::compare::run_rpm(a.rpm, &spec)?;
    // the study's statistics windows lie before and after the step: refused here, not after the runs
    let window_s = a.sil.window_rev * 60.0 / rpm;
    if window_s >= a.duration_s {
        // no `--at-s` can fit: say which flags make the room instead of an empty interval
        anyhow::bail!(
            "invalid `--duration-s` = {} s: the step needs one statistics window before it (`--window-rev` = {} at {} \
             rpm = {} s) and time after it; lengthen `--duration-s` or shorten `--window-rev`",
            Num(a.duration_s),
            Num(a.sil.window_rev),
            Num(rpm),
            Num(window_s)
        );
    }
    if !(a.at_s >= window_s && a.at_s < a.duration_s) {
        anyhow::bail!(
            "invalid `--at-s` = {} s: expected a step in [{}, {}) s, after one statistics window (`--window-rev` = {} \
             at {} rpm) and before the end of the run (`--duration-s`)",
            Num(a.at_s),
            Num(window_s),
            Num(a.duration_s),
            Num(a.sil.window_rev),
            Num(rpm)
        );
    }
    let scn = a.sil.scenario(spec, SpeedProfile::constant_rpm(rpm)?, a.duration_s, "--duration-s")?;
    let res = step::step(&scn, a.unbalance_factor, a.at_s, a.sil.window_rev, a.laws.as_deref(), a.sil.progress())?;
    a.sil.emit(&scn, &res, StepResult::table, StepResult::write_outputs)
}
