//! Sub-commands of the `host-sim` binary, one file each.
//!
//! To add a sub-command `foo`: write `cli/foo.rs` with `#[derive(clap::Args)] pub struct Args` and
//! `pub fn run(args: Args) -> anyhow::Result<()>`, then add three lines here: `pub mod foo;`, a variant
//! `Foo(foo::Args)` in [`Command`] and an arm `Command::Foo(a) => foo::run(a)` in [`dispatch`]. Give every numeric
//! flag `allow_hyphen_values = true`: clap otherwise takes `--rpm -5` (or `-inf`, `-1e-3`) for an unknown option and
//! refuses it without naming the flag, instead of passing the value on to the range check that does.

pub mod campbell;
pub mod compare;
pub mod config;
pub mod critical;
pub mod faults;
pub mod modal;
pub mod report;
pub mod robustness;
pub mod runup;
pub mod simulate;
pub mod step;
pub mod unbalance;

use clap::{Parser, Subcommand};
use rotor::spec::run_limits::{self, DAMPER_VISCOSITY_PA_S};
use rotor::spec::{Bound, Num, RotorSpec, MIN_STEPS_PER_REVOLUTION};
use std::path::{Path, PathBuf};

/// Full 81-node FE rotor with a magnetorheological squeeze-film damper: analyses and simulations.
#[derive(Debug, Parser)]
#[command(name = "host-sim", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Damped modes at one speed (frequency, damping ratio, whirl).
    Modal(modal::Args),
    /// Critical speeds (damped frequency = 1x) up to a speed.
    Critical(critical::Args),
    /// Campbell diagram as PNG and CSV.
    Campbell(campbell::Args),
    /// Linear unbalance response against speed (frequency-domain solve).
    Unbalance(unbalance::Args),
    /// Open-loop nonlinear time simulation at one speed and viscosity.
    Simulate(simulate::Args),
    /// Software-in-the-loop: every control law at one speed through frames (the main job).
    Compare(compare::Args),
    /// Software-in-the-loop with the plant perturbed and the controllers nominal.
    Robustness(robustness::Args),
    /// Software-in-the-loop run-up through the first critical speed.
    Runup(runup::Args),
    /// Software-in-the-loop: a sudden unbalance change at one speed.
    Step(step::Args),
    /// Fault campaign: one fault class at a time in the closed loop, next to the no-fault run.
    Faults(faults::Args),
    /// The merged rig file (built-in rig plus `--config` overrides).
    Config(config::Args),
    /// One HTML report of the rig: rotor, modes, Campbell, unbalance, API 684 margins, SIL, fidelity, faults.
    Report(report::Args),
}

pub fn dispatch(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Modal(a) => modal::run(a),
        Command::Critical(a) => critical::run(a),
        Command::Campbell(a) => campbell::run(a),
        Command::Unbalance(a) => unbalance::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Robustness(a) => robustness::run(a),
        Command::Runup(a) => runup::run(a),
        Command::Faults(a) => faults::run(a),
        Command::Step(a) => step::run(a),
        Command::Config(a) => config::run(a),
        Command::Report(a) => report::run(a),
    }
}

/// Options shared by the analyses of the linear rotor.
#[derive(Debug, Clone, clap::Args)]
pub struct RotorArgs {
    /// Partial TOML overriding any subset of the built-in rotor (rotor-default.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Include the MRSFD as its small-motion damping pi mu R L^3 / (2 c^3) at this viscosity (Pa s); without it
    /// the linear model is the rotor on its bearings only.
    #[arg(long, value_name = "MU", allow_hyphen_values = true)]
    pub damper_viscosity_pa_s: Option<f64>,
}

pub use host_sim::sil::parse_law;

/// The built-in rotor, or the built-in rotor with the `--config` overrides merged in.
pub fn load_spec(config: &Option<PathBuf>) -> anyhow::Result<RotorSpec> {
    Ok(match config {
        None => RotorSpec::default(),
        Some(path) => RotorSpec::from_override_file(path).map_err(|e| anyhow::anyhow!("`--config`: {e}"))?,
    })
}

impl RotorArgs {
    pub fn linear_rotor(&self) -> anyhow::Result<rotor::analysis::LinearRotor> {
        if let Some(mu) = self.damper_viscosity_pa_s {
            DAMPER_VISCOSITY_PA_S.check(mu)?;
        }
        let spec = load_spec(&self.config)?;
        Ok(rotor::analysis::LinearRotor::new(&spec, self.damper_viscosity_pa_s)?)
    }
}

/// An output directory given by `flag`, checked (and created) before the run so that a path that cannot take
/// the outputs fails in a second, not after the whole run.
pub fn prepare_out_dir(flag: &str, dir: &Path) -> anyhow::Result<()> {
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!("`{flag}` {}: exists and is not a directory", dir.display());
    }
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("`{flag}` {}: cannot create: {e}", dir.display()))?;
    let probe = dir.join(format!(".host-sim-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .map_err(|e| anyhow::anyhow!("`{flag}` {}: cannot write into it: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The step of a loop that advances `revolution_s` per revolution, from its source (a flag or a spec field):
/// long enough to end in bounded time, short enough to resolve the revolution.
pub fn check_step(source: &str, step_s: f64, revolution_s: f64, duration_s: f64) -> anyhow::Result<()> {
    let max_s = (revolution_s / MIN_STEPS_PER_REVOLUTION as f64).min(run_limits::MAX_STEP_S);
    if !(step_s.is_finite() && step_s >= run_limits::MIN_STEP_S && step_s <= max_s) {
        anyhow::bail!(
            "invalid `{source}`: a step of {} s; expected [{}, {}] s (at least {MIN_STEPS_PER_REVOLUTION} steps per \
             revolution of {} s, at most {} s)",
            Num(step_s),
            Num(run_limits::MIN_STEP_S),
            Num(max_s),
            Num(revolution_s),
            Num(run_limits::MAX_STEP_S)
        );
    }
    if duration_s < step_s {
        anyhow::bail!(
            "invalid `--duration-s` = {}: shorter than one step of {} s (`{source}`)",
            Num(duration_s),
            Num(step_s)
        );
    }
    let steps = duration_s / step_s;
    if steps > run_limits::MAX_STEPS {
        anyhow::bail!(
            "`{source}` and `--duration-s`: {} steps of {} s for {} s; expected at most {} steps",
            Num(steps.round()),
            Num(step_s),
            Num(duration_s),
            Num(run_limits::MAX_STEPS)
        );
    }
    Ok(())
}

/// Print a JSON value on stdout.
pub fn print_json(v: &serde_json::Value) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

/// An analysis result on stdout: its JSON with `--json`, else its table.
pub fn emit(
    json: bool,
    to_json: impl FnOnce() -> serde_json::Value,
    table: impl FnOnce() -> String,
) -> anyhow::Result<()> {
    if json {
        print_json(&to_json())
    } else {
        print!("{}", table());
        Ok(())
    }
}

/// The validated `--max-rpm` / `--points` pair as an even speed grid from 0, rpm.
pub fn speed_grid(max_rpm: f64, points: usize, points_bound: Bound) -> anyhow::Result<Vec<f64>> {
    run_limits::MAX_RPM_FLAG.check(max_rpm)?;
    points_bound.check_count(points)?;
    Ok(rotor::analysis::campbell::speed_grid_rpm(max_rpm, points))
}

/// `--modes` for an analysis of `rotor`: at least one, at most its number of modes.
pub fn check_modes(modes: usize, rotor: &rotor::analysis::LinearRotor) -> anyhow::Result<()> {
    run_limits::MODES.check_count(modes)?;
    let n = rotor.ndof();
    if modes > n {
        anyhow::bail!("invalid `--modes` = {modes}: expected an integer in 1..={n} (this rotor has {n} modes)");
    }
    Ok(())
}
