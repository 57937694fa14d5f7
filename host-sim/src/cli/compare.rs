//! `host-sim compare [--rpm R] [--duration-s T] [--paper] [--json] [--out DIR]`: every law in the loop at one speed
//! (the paper's Table 6 and Figs. 7-15, plus baselines, full-state references and a constant-current sweep).

use std::path::{Path, PathBuf};

use anyhow::Context;
use host_sim::sil::cases::Scenario;
use host_sim::sil::experiments::{self, CompareResult};
use host_sim::sil::run::LoopSettings;
use plots::PlotError;
use rotor::integrate::SpeedProfile;
use rotor::spec::RotorSpec;

use super::{check_step, load_spec, prepare_out_dir};
use rotor::spec::run_limits::{
    DURATION_S, FULL_MODES, LIMIT_ATTACK_GAIN, LIMIT_BASE_VISCOSITY_PA_S, LIMIT_RELEASE_GAIN, LIMIT_UM, NOISE_UM,
    PERIOD_US, RUN_RPM, SETTLE_S, WINDOW_REV,
};
use rotor::spec::{rad_s_to_rpm, Num};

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
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: u64,
    /// Probe noise, RMS (um); default: the rig's `sensors.probe_noise_rms_m` (0.5 um in the built-in rig).
    #[arg(long, allow_hyphen_values = true)]
    pub noise_um: Option<f64>,
    /// Control period (us); default: the rig's `controller.period_us` (100 us in the built-in rig). The design
    /// follows the period: another period is another design.
    #[arg(long, allow_hyphen_values = true)]
    pub period_us: Option<f64>,
    /// Open-loop settling before the laws start, from the linear steady state (s).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub settle_s: f64,
    /// Statistics over the last this many revolutions of the run.
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    pub window_rev: f64,
    /// Modes kept in the full-state laws' disc-acceleration rows (0: the exact inverse mass matrix, all modes).
    #[arg(long, default_value_t = 4, allow_hyphen_values = true)]
    pub full_modes: usize,
    /// Setpoint of the `limit` laws: the maximum disc orbit radius to hold (um); default: the rig's
    /// `controller.gains.limit_r_set_m`. It changes the rig, so the design's speed schedule is for this limit
    /// (another limit is another design).
    #[arg(long, value_name = "UM", allow_hyphen_values = true)]
    pub limit_um: Option<f64>,
    /// Attack exponent of the `limit` law's per-revolution viscosity update (default: the core's).
    #[arg(long, allow_hyphen_values = true)]
    pub limit_attack_gain: Option<f64>,
    /// Release exponent of the `limit` law (<= the attack exponent).
    #[arg(long, allow_hyphen_values = true)]
    pub limit_release_gain: Option<f64>,
    /// The `limit` law's base viscosity (the rotor's own damping as film viscosity, Pa s).
    #[arg(long, allow_hyphen_values = true)]
    pub limit_base_viscosity_pa_s: Option<f64>,
    /// Run this design (a directory written by `reduced-model design`) instead of deriving the rig's own; refused
    /// unless its fingerprint is the rig's.
    #[arg(long, value_name = "DIR")]
    pub design: Option<PathBuf>,
    /// JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write CSV time series, PNG plots and the JSON result into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

impl SilArgs {
    /// The rig, after the shared flags (a bad flag is reported before a bad file is read), with the flags that
    /// change the rig (`--noise-um`, `--period-us`, `--paper`, `--limit-um`) applied to it, so that its design is
    /// the one that runs.
    pub fn spec(&self) -> anyhow::Result<RotorSpec> {
        self.check()?;
        let mut spec = load_spec(&self.config)?;
        if let Some(um) = self.noise_um {
            spec.sensors.probe_noise_rms_m = um * 1e-6;
        }
        if let Some(us) = self.period_us {
            spec.controller.period_us = us;
        }
        if self.paper {
            spec.actuator = spec.actuator.paper();
        }
        if let Some(um) = self.limit_um {
            spec.controller.gains.limit_r_set_m = (um * 1e-6) as f32;
        }
        spec.validate().map_err(|e| anyhow::anyhow!("the rig with the command's flags: {e}"))?;
        Ok(spec)
    }

    /// The flags every SIL command shares, checked before any rotor is built.
    pub fn check(&self) -> anyhow::Result<()> {
        if let Some(um) = self.noise_um {
            NOISE_UM.check(um)?;
        }
        if let Some(us) = self.period_us {
            PERIOD_US.check(us)?;
        }
        SETTLE_S.check(self.settle_s)?;
        WINDOW_REV.check(self.window_rev)?;
        for (bound, v) in [
            (LIMIT_UM, self.limit_um),
            (LIMIT_ATTACK_GAIN, self.limit_attack_gain),
            (LIMIT_RELEASE_GAIN, self.limit_release_gain),
            (LIMIT_BASE_VISCOSITY_PA_S, self.limit_base_viscosity_pa_s),
        ] {
            if let Some(v) = v {
                bound.check(v)?;
            }
        }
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
            if self.period_us.is_some() { "--period-us" } else { "controller.period_us" },
            spec.controller.period_s(),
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
        let settings = LoopSettings::new(&spec, duration_s, self.seed);
        settings.validate()?;
        let design = match &self.design {
            Some(dir) => host_sim::sil::design_in(dir, &spec)?,
            None => host_sim::sil::design_for(&spec)?,
        };
        let mut gains = spec.controller.gains;
        if let Some(um) = self.limit_um {
            gains.limit_r_set_m = (um * 1e-6) as f32;
        }
        gains.limit_attack_gain = self.limit_attack_gain.map_or(gains.limit_attack_gain, |v| v as f32);
        gains.limit_release_gain = self.limit_release_gain.map_or(gains.limit_release_gain, |v| v as f32);
        gains.limit_base_viscosity_pa_s =
            self.limit_base_viscosity_pa_s.map_or(gains.limit_base_viscosity_pa_s, |v| v as f32);
        gains.validate().map_err(|e| anyhow::anyhow!("{e} (from the `--limit-*` options)"))?;
        Ok(Scenario {
            plant_spec: spec.clone(),
            nominal_spec: spec,
            profile,
            settle_s: self.settle_s,
            settings,
            gains,
            full_modes: (self.full_modes > 0).then_some(self.full_modes),
            design,
        })
    }

    pub fn progress(&self) -> bool {
        true
    }

    /// Write the outputs (with `--out`, plus the design's `design.json`) and print JSON (with `--json`, with the
    /// design that ran as `"design"`) or the table (with a line naming the design).
    pub fn emit<T: serde::Serialize>(
        &self,
        scn: &Scenario,
        res: &T,
        table: impl FnOnce(&T) -> String,
        write: impl FnOnce(&T, &Path) -> Result<(), PlotError>,
    ) -> anyhow::Result<()> {
        let d = &scn.design.summary;
        let design = d.design_object();
        if let Some(dir) = &self.out {
            write(res, dir).with_context(|| format!("writing outputs to {}", dir.display()))?;
            let p = dir.join(reduced_model::design::JSON_FILE);
            std::fs::write(&p, serde_json::to_string_pretty(d)?).with_context(|| format!("writing {}", p.display()))?;
            let p = dir.join(reduced_model::design::FIDELITY_CSV_FILE);
            std::fs::write(&p, d.fidelity.csv()).with_context(|| format!("writing {}", p.display()))?;
        }
        if self.json {
            let mut v = serde_json::to_value(res)?;
            if let Some(m) = v.as_object_mut() {
                m.insert("design".into(), design);
            }
            println!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            println!(
                "design {} ({}{} states, period {} us, designed at {:.0} rpm)",
                d.fingerprint,
                if d.built_in { "built-in, " } else { "" },
                d.states,
                d.period_s * 1e6,
                d.design_speed_rpm
            );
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
    #[arg(long, allow_hyphen_values = true)]
    pub rpm: Option<f64>,
    /// Closed-loop duration after the settle (s).
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub duration_s: f64,
    /// Only these controlled laws (comma-separated: on-off, fl, smc, fuzzy, limit, schedule, schedule-limit, fl-full, smc-full,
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
    a.sil.emit(&scn, &res, CompareResult::table, CompareResult::write_outputs)
}
