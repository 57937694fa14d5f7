//! `host-sim robustness --param unbalance|length|viscosity --alpha 0.95,1.0,1.05 [--json] [--out DIR]`: the paper's
//! Figs. 16-18. The plant is perturbed by `alpha`; every controller keeps the nominal model.

use host_sim::sil::experiments::{self, RobustParam, RobustnessResult};
use rotor::integrate::SpeedProfile;

use super::compare::{run_rpm, SilArgs};
use rotor::spec::run_limits::{ALPHA, DURATION_S, RUN_RPM};

/// More factors than a study plots legibly; each is a full set of closed-loop runs.
const MAX_ALPHAS: usize = 20;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which plant parameter is scaled.
    #[arg(long, value_enum)]
    pub param: RobustParam,
    /// Scale factors, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.95,1.0,1.05", allow_hyphen_values = true)]
    pub alpha: Vec<f64>,
    /// Shaft speed (rpm); default: the rotor spec's `operation.speed_rpm`.
    #[arg(long, allow_hyphen_values = true)]
    pub rpm: Option<f64>,
    /// Closed-loop duration after the settle (s).
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub duration_s: f64,
    #[command(flatten)]
    pub sil: SilArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.alpha.is_empty() || a.alpha.len() > MAX_ALPHAS {
        anyhow::bail!("invalid `--alpha`: {} factors; expected 1..={MAX_ALPHAS}", a.alpha.len());
    }
    for &alpha in &a.alpha {
        ALPHA.check(alpha)?;
    }
    if let Some(rpm) = a.rpm {
        RUN_RPM.check(rpm)?;
    }
    DURATION_S.check(a.duration_s)?;
    let spec = a.sil.spec()?;
    let rpm = run_rpm(a.rpm, &spec)?;
    let scn = a.sil.scenario(spec, SpeedProfile::constant_rpm(rpm)?, a.duration_s, "--duration-s")?;
    let res = experiments::robustness(&scn, a.param, &a.alpha, a.sil.window_rev, a.sil.progress())?;
    a.sil.emit(&scn, &res, RobustnessResult::table, RobustnessResult::write_outputs)
}
