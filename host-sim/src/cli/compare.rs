//! `host-sim compare [--rpm R] [--duration-s T] [--paper] [--json] [--out DIR]`: every law in the loop at one speed
//! (the paper's Table 6 and Figs. 7-15, plus baselines, full-state references and a constant-current sweep).

use std::path::{Path, PathBuf};

use anyhow::Context;
use controller_core::law::LawGains;
use host_sim::integrate::SpeedProfile;
use host_sim::plot::PlotError;
use host_sim::sil::actuator::ActuatorSettings;
use host_sim::sil::cases::Scenario;
use host_sim::sil::experiments::{self, CompareResult};
use host_sim::sil::run::LoopSettings;
use host_sim::spec::RotorSpec;

use super::{check_step, load_spec, prepare_out_dir};
use host_sim::spec::run_limits::{DURATION_S, FULL_MODES, NOISE_UM, PERIOD_US, RUN_RPM, SETTLE_S, WINDOW_REV};
use host_sim::spec::{rad_s_to_rpm, Num};

/// Options shared by the SIL commands.
#[derive(Debug, Clone, clap::Args)]
pub struct SilArgs {
    /// Partial TOML overriding any subset of the built-in rotor (rotor-default.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The paper's instant actuator: coil and MR-fluid lags set to zero.
    #[arg(long)]
    pub paper: bool,
    /// Seed of the sensor noise (runs are deterministic for a seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Probe noise, RMS (um).
    #[arg(long, default_value_t = 0.5)]
    pub noise_um: f64,
    /// Control period (us).
    #[arg(long, default_value_t = 100.0)]
    pub period_us: f64,
    /// Open-loop settling before the laws start, from the linear steady state (s).
    #[arg(long, default_value_t = 0.5)]
    pub settle_s: f64,
    /// Statistics over the last this many revolutions of the run.
    #[arg(long, default_value_t = 10.0)]
    pub window_rev: f64,
    /// Modes kept in the full-state laws' disc-acceleration rows (0: the exact inverse mass matrix, all modes).
    #[arg(long, default_value_t = 4)]
    pub full_modes: usize,
    /// Setpoint of the `limit` law: the maximum disc orbit radius to hold (um).
    #[arg(long, value_name = "UM")]
    pub limit_um: Option<f64>,
    /// Attack exponent of the `limit` law's per-revolution viscosity update (default: the core's).
    #[arg(long)]
    pub limit_attack_gain: Option<f32>,
    /// Release exponent of the `limit` law (<= the attack exponent).
    #[arg(long)]
    pub limit_release_gain: Option<f32>,
    /// The `limit` law's base viscosity (the rotor's own damping as film viscosity, Pa s).
    #[arg(long)]
    pub limit_base_viscosity_pa_s: Option<f32>,
    /// JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write CSV time series, PNG plots and the JSON result into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

impl SilArgs {
    /// The rotor, after the shared flags (a bad flag is reported before a bad file is read).
    pub fn spec(&self) -> anyhow::Result<RotorSpec> {
        self.check()?;
        load_spec(&self.config)
    }

    /// The flags every SIL command shares, checked before any rotor is built.
    pub fn check(&self) -> anyhow::Result<()> {
        NOISE_UM.check(self.noise_um)?;
        PERIOD_US.check(self.period_us)?;
        SETTLE_S.check(self.settle_s)?;
        WINDOW_REV.check(self.window_rev)?;
        FULL_MODES.check_count(self.full_modes)?;
        if let Some(dir) = &self.out {
            prepare_out_dir("--out", dir)?;
        }
        Ok(())
    }

    /// A scenario on the nominal rotor with `profile`, closed loop for `duration_s` after the settle.
    /// `duration_source` names what set the duration (`--duration-s`, or the run-up's rate) for the errors.
    pub fn scenario(
        &self,
        spec: RotorSpec,
        profile: SpeedProfile,
        duration_s: f64,
        duration_source: &str,
    ) -> anyhow::Result<Scenario> {
        if !DURATION_S.contains(duration_s) {
            anyhow::bail!(
                "invalid `{duration_source}`: a closed-loop run of {} s; expected {}",
                Num(duration_s),
                DURATION_S.expected()
            );
        }
        let fastest_rad_s = profile.points().iter().map(|p| p.1).fold(0.0, f64::max);
        let end_rad_s = profile.speed_rad_s(self.settle_s + duration_s);
        for rad_s in [fastest_rad_s, end_rad_s] {
            RUN_RPM.check(rad_s_to_rpm(rad_s))?;
        }
        check_step(
            "--period-us",
            self.period_us * 1e-6,
            2.0 * std::f64::consts::PI / fastest_rad_s,
            self.settle_s + duration_s,
        )?;
        let window_s = self.window_rev * 2.0 * std::f64::consts::PI / end_rad_s;
        if window_s > duration_s {
            anyhow::bail!(
                "invalid `--window-rev` = {}: {} s at {} rpm, longer than the closed-loop run ({} s, `{duration_source}`)",
                Num(self.window_rev),
                Num(window_s),
                Num(rad_s_to_rpm(end_rad_s)),
                Num(duration_s)
            );
        }
        let actuator = if self.paper { ActuatorSettings::default().paper() } else { ActuatorSettings::default() };
        let mut settings = LoopSettings::new(spec.sfd.mu_f_pa_s, duration_s, self.seed);
        settings.control_period_s = self.period_us * 1e-6;
        host_sim::sil::link::check_design_period(settings.control_period_s)?;
        settings.sensors.probe_noise_rms_m = self.noise_um * 1e-6;
        settings.actuator = actuator;
        settings.validate()?;
        let mut gains = LawGains::default();
        if let Some(um) = self.limit_um {
            gains.limit_r_set_m = (um * 1e-6) as f32;
        }
        gains.limit_attack_gain = self.limit_attack_gain.unwrap_or(gains.limit_attack_gain);
        gains.limit_release_gain = self.limit_release_gain.unwrap_or(gains.limit_release_gain);
        gains.limit_base_viscosity_pa_s = self.limit_base_viscosity_pa_s.unwrap_or(gains.limit_base_viscosity_pa_s);
        gains.validate().map_err(|e| anyhow::anyhow!("{e} (from the `--limit-*` options)"))?;
        Ok(Scenario {
            plant_spec: spec.clone(),
            nominal_spec: spec,
            profile,
            settle_s: self.settle_s,
            settings,
            gains,
            full_modes: (self.full_modes > 0).then_some(self.full_modes),
        })
    }

    pub fn progress(&self) -> bool {
        true
    }

    /// Write the outputs (with `--out`) and print JSON (with `--json`) or the table.
    pub fn emit<T: serde::Serialize>(
        &self,
        res: &T,
        table: impl FnOnce(&T) -> String,
        write: impl FnOnce(&T, &Path) -> Result<(), PlotError>,
    ) -> anyhow::Result<()> {
        if let Some(dir) = &self.out {
            write(res, dir).with_context(|| format!("writing outputs to {}", dir.display()))?;
        }
        if self.json {
            println!("{}", serde_json::to_string_pretty(res)?);
        } else {
            print!("{}", table(res));
        }
        Ok(())
    }
}

/// The speed of a constant-speed run: `--rpm`, or the spec's operating speed when the flag is absent.
pub fn run_rpm(flag: Option<f64>, spec: &RotorSpec) -> anyhow::Result<f64> {
    match flag {
        Some(rpm) => RUN_RPM.check(rpm).map(|_| rpm),
        None => RUN_RPM
            .check_as("operation.speed_rpm (the default of --rpm)", spec.operation.speed_rpm)
            .map(|_| spec.operation.speed_rpm),
    }
    .map_err(Into::into)
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Shaft speed (rpm); default: the rotor spec's `operation.speed_rpm` (1000).
    #[arg(long)]
    pub rpm: Option<f64>,
    /// Closed-loop duration after the settle (s).
    #[arg(long, default_value_t = 2.0)]
    pub duration_s: f64,
    /// Only these controlled laws (comma-separated: on-off, fl, smc, fuzzy, limit, fl-full, smc-full,
    /// fuzzy-full); the
    /// baselines and the constant-current sweep always run.
    #[arg(long, value_delimiter = ',')]
    pub laws: Option<Vec<String>>,
    #[command(flatten)]
    pub sil: SilArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if let Some(laws) = &a.laws {
        let known: Vec<String> = host_sim::sil::cases::controlled_cases().into_iter().map(|c| c.label).collect();
        if let Some(bad) = laws.iter().find(|l| !known.contains(l)) {
            anyhow::bail!("invalid `--laws` = {bad}: expected one of {}", known.join(", "));
        }
    }
    let spec = a.sil.spec()?;
    let rpm = run_rpm(a.rpm, &spec)?;
    DURATION_S.check(a.duration_s)?;
    let profile = SpeedProfile::constant_rpm(rpm)?;
    let scn = a.sil.scenario(spec, profile, a.duration_s, "--duration-s")?;
    let res = experiments::compare(&scn, a.sil.window_rev, a.laws.as_deref(), a.sil.progress())?;
    a.sil.emit(&res, CompareResult::table, CompareResult::write_outputs)
}
