//! `cargo xtask pil`: processor-in-the-loop. The firmware runs in QEMU (mps2-an386) and host-sim's SIL loop
//! drives it through the same byte transport it uses for the in-process controller.
//!
//! `cargo xtask pil --law fl|smc|fuzzy [--duration-s T] [--rpm R] [--seed S] [--json]` builds the release firmware
//! of `qemu-an386`, settles the plant open loop on the host (as `host-sim compare` does), then runs the law closed
//! loop with the controller in the emulator and prints the compare row of that law (reductions relative to an
//! uncontrolled host run from the same settled plant) plus the firmware's instructions per control step.
//! `--modes M` uploads a larger design of the rig first (5: 16 states, the most the firmware runs), for the step cost;
//! `--design DIR` runs a design written by `reduced-model design` (the rig's, checked by its fingerprint).

pub mod qemu;
pub mod stimulus;
pub mod transport;

use std::path::Path;
use std::time::Duration;

use anyhow::Context;
use controller_core::law::LawKind;
use host_sim::sil::cases::{Case, LawSpec};
use host_sim::sil::scenario::Scenario;
use host_sim::sil::table::{row_of, set_reductions, CompareRow, SteadyWindow};
use rotor::spec::run_limits::{DURATION_S, LIMIT_UM, RUN_RPM, SETTLE_S, WINDOW_REV};
use rotor::spec::RotorSpec;
use serde::Serialize;

use host_sim::sil::parse_law;

#[derive(Debug, clap::Args)]
pub struct PilArgs {
    /// The law the firmware runs (fl, smc, fuzzy, limit, on-off, passive).
    #[arg(long, value_parser = parse_law)]
    pub law: LawKind,
    /// Rig file overriding the built-in rig; its design (derived or cached as in SIL) is uploaded to the firmware
    /// before the run.
    #[arg(long, value_name = "FILE")]
    pub config: Option<std::path::PathBuf>,
    /// Closed-loop duration after the settle (s); QEMU takes ~1-6 ms of wall time per 100 us period.
    #[arg(long, default_value_t = 0.05, allow_hyphen_values = true)]
    pub duration_s: f64,
    /// Shaft speed (rpm); default: the rotor spec's `operation.speed_rpm`.
    #[arg(long, allow_hyphen_values = true)]
    pub rpm: Option<f64>,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: u64,
    /// Setpoint of the `limit` law: the maximum disc orbit radius to hold (um).
    #[arg(long, value_name = "UM", allow_hyphen_values = true)]
    pub limit_um: Option<f64>,
    /// Open-loop settling on the host before the law starts (s).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub settle_s: f64,
    /// Statistics over the last this many revolutions of the run (the whole run if it is shorter).
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    pub window_rev: f64,
    /// Timeout of one exchange with the emulator (s).
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub timeout_s: f64,
    /// Upload a design of the rig with this many real modes (both planes, with the damper residual shapes:
    /// 2 (M + 2) + 2 states) instead of the rig's own: the step cost of a larger observer. 5 gives 16 states, the
    /// largest design the firmware accepts (`MAX_STATES`). Only the model differs from the rig's design.
    #[arg(long, value_name = "M", allow_hyphen_values = true, conflicts_with = "design")]
    pub modes: Option<usize>,
    /// Run this design (a directory written by `reduced-model design`, for instance with its own `--modes`)
    /// instead of deriving the rig's own, uploaded to the firmware; refused unless its fingerprint is the rig's.
    #[arg(long, value_name = "DIR")]
    pub design: Option<std::path::PathBuf>,
    /// JSON on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The rig's design with `modes` real modes and the damper residual shapes, as a blob for the firmware with the
/// configuration of the scenario's own design (gains, supervisor, damper, map and schedule: the schedule does not
/// depend on the reduction), and the design.
fn design_with_modes(
    scn: &host_sim::sil::cases::Scenario,
    modes: usize,
) -> anyhow::Result<(Vec<u8>, reduced_model::design::Design)> {
    use controller_core::design::DecodedDesign;
    use controller_core::{MAX_RULES, MAX_STATES};
    let (own, _) = host_sim::sil::link::design_blob(scn)?;
    let cfg = DecodedDesign::<MAX_STATES, MAX_RULES>::from_blob(&own)
        .map_err(|e| anyhow::anyhow!("the rig's own design: {e}"))?
        .config
        .controller;
    let settings =
        reduced_model::design::DesignSettings { reduction: Some((modes, "damper".into())), ..Default::default() };
    let d = reduced_model::design::design(&scn.nominal_spec, &settings)
        .map_err(|e| anyhow::anyhow!("design with {modes} modes: {e}"))?
        .design;
    let blob = d.blob_with(cfg, &scn.settings.sensors).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((blob, d))
}

/// Instructions the firmware spent per control step.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct InstructionsPerStep {
    pub mean: f64,
    pub max: u32,
    pub steps: u64,
}

/// The compare row of the PIL run plus the step cost.
#[derive(Debug, Clone, Serialize)]
pub struct PilRow {
    #[serde(flatten)]
    pub row: CompareRow,
    pub transport: &'static str,
    pub speed_rpm: f64,
    pub duration_s: f64,
    pub settle_s: f64,
    pub seed: u64,
    pub instructions_per_step: InstructionsPerStep,
    /// The design the firmware ran, as it reported it (uploaded unless it is the built-in one).
    pub firmware_design: transport::ActiveDesign,
    /// The rig's design (fingerprint, states, retained frequencies, design speed, period).
    pub design: serde_json::Value,
}

/// The PIL run of `a`: its compare row, step cost and design, and the path of the firmware's defmt log.
pub fn run(a: &PilArgs) -> anyhow::Result<(PilRow, std::path::PathBuf)> {
    // bounded above too: a timeout past `Duration`'s range would panic when it is made a `Duration`
    if !(a.timeout_s.is_finite() && a.timeout_s > 0.0 && a.timeout_s <= 3600.0) {
        anyhow::bail!("invalid `--timeout-s` = {}: expected 0 < s <= 3600", a.timeout_s);
    }
    let root = repo_root();
    let spec = match &a.config {
        None => RotorSpec::default(),
        Some(p) => RotorSpec::from_override_file(p).map_err(|e| anyhow::anyhow!("`--config`: {e}"))?,
    };
    // the ranges every SIL command has for these flags, checked before the firmware build
    let rpm = a.rpm.unwrap_or(spec.operation.speed_rpm);
    match a.rpm {
        Some(_) => RUN_RPM.check(rpm),
        None => RUN_RPM.check_as("operation.speed_rpm (the default of --rpm)", rpm),
    }?;
    DURATION_S.check(a.duration_s)?;
    SETTLE_S.check(a.settle_s)?;
    WINDOW_REV.check(a.window_rev)?;
    if let Some(um) = a.limit_um {
        LIMIT_UM.check(um)?;
    }
    let mut scn = match &a.design {
        None => transport::compare_scenario(spec, rpm, a.duration_s, a.seed, a.settle_s)?,
        Some(dir) => {
            let design = host_sim::sil::design_in(dir, &spec)?;
            Scenario::constant_speed_with(spec, rpm, a.duration_s, a.seed, a.settle_s, design)?
        }
    };
    if let Some(um) = a.limit_um {
        scn.gains.limit_r_set_m = (um * 1e-6) as f32;
        scn.gains.validate().map_err(|e| anyhow::anyhow!("{e} (from `--limit-um`)"))?;
    }
    // the larger design is checked before the firmware build, the settle and the reference run
    let larger = match a.modes {
        None => None,
        Some(m) => {
            let bad = |why: String| {
                anyhow::anyhow!(
                    "invalid `--modes` = {m}: expected real modes whose design has at most {} states ({why})",
                    controller_core::MAX_STATES
                )
            };
            // the design step refuses a count past the state budget before it reduces anything
            let (blob, d) = design_with_modes(&scn, m).map_err(|e| bad(e.to_string()))?;
            eprintln!("pil: uploading a design of {m} modes, {} states", d.summary.states);
            Some((blob, d))
        }
    };
    let elf = qemu::build_firmware(&root, "qemu-an386", &[], None).context("building the QEMU firmware")?;
    eprintln!("pil: settling the plant open loop for {} s on the host", a.settle_s);
    let prep = scn.prepare()?;
    let start = prep.plant.time_s();
    let end = start + scn.settings.duration_s;
    let window = SteadyWindow::last_revolutions(end, scn.profile.speed_rad_s(end), a.window_rev);
    let r_ohm = scn.settings.actuator.coil_resistance_ohm;
    let none = scn.run_case(&prep, &Case::new("none", LawSpec::Constant(0.0)))?;
    let none_row = row_of("none", &none, &window, r_ohm).context("uncontrolled run shorter than a sample")?;

    let log = std::env::temp_dir().join(format!("mrsfd-pil-{}.defmt", std::process::id()));
    eprintln!("pil: $ {:?}", qemu::qemu_command(&elf, Path::new("<socket>")));
    let link = qemu::QemuLink::spawn(&elf, &log)?;
    let timeout = Duration::from_secs_f64(a.timeout_s);
    let upload = larger.as_ref().map(|(b, d)| (b.as_slice(), d.fingerprint.0));
    let transport::PilRun { run, cost, design } =
        transport::run_pil_from(&scn, &prep, a.law, link, timeout, (0, 0), upload)?;
    let row = row_of(a.law.name(), &run, &window, r_ohm).context("PIL run shorter than a sample")?;
    let reference = none_row.radius_um;
    let mut rows = [none_row, row];
    set_reductions(&mut rows, &reference);
    let [_, row] = rows;
    let out = PilRow {
        row,
        transport: "qemu",
        speed_rpm: scn.profile.speed_rad_s(start) * 60.0 / std::f64::consts::TAU,
        duration_s: scn.settings.duration_s,
        settle_s: scn.settle_s,
        seed: scn.settings.seed,
        instructions_per_step: InstructionsPerStep { mean: cost.mean, max: cost.max, steps: cost.steps },
        firmware_design: design,
        design: larger.as_ref().map_or(&scn.design.summary, |(_, d)| &d.summary).design_object(),
    };
    Ok((out, log))
}

/// `cargo xtask pil`: [`run`], printed as JSON (`--json`) or text.
pub fn pil(a: &PilArgs) -> anyhow::Result<()> {
    let (out, log) = run(a)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let r = &out.row;
        println!(
            "PIL {} in QEMU at {:.0} rpm, {} s after a {} s settle (seed {}), defmt log {}",
            r.law,
            out.speed_rpm,
            out.duration_s,
            out.settle_s,
            out.seed,
            log.display()
        );
        println!(
            "  disc radius (um): min {:.3} mean {:.3} max {:.3}; reduction vs none: max {:.1} % mean {:.1} %",
            r.radius_um.min, r.radius_um.mean, r.radius_um.max, r.reduction_max_pct, r.reduction_mean_pct
        );
        println!(
            "  current rms {:.3} A max {:.3} A, coil power {:.3} W, damper force max {:.1} N",
            r.current_a.rms, r.current_a.max, r.coil_power_w, r.damper_force_n_max
        );
        println!("  frames: sent {} received {} rejected {}", r.frames.sent, r.frames.received, r.frames.rejected);
        let cost = &out.instructions_per_step;
        println!("  instructions per step: mean {:.0} max {} over {} steps", cost.mean, cost.max, cost.steps);
        let d = &out.firmware_design;
        println!("  firmware design {} ({})", d.fingerprint, if d.uploaded { "uploaded" } else { "built in" });
    }
    Ok(())
}

/// The repository root (the workspace holding `pil/` and `firmware/`).
pub fn repo_root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> PilArgs {
        PilArgs {
            law: LawKind::FeedbackLinearization,
            config: None,
            duration_s: 0.05,
            rpm: None,
            seed: 1,
            limit_um: None,
            settle_s: 0.5,
            window_rev: 10.0,
            timeout_s: 2.0,
            modes: None,
            design: None,
            json: true,
        }
    }

    /// Refused before any work (no firmware build, no emulator): each of these returns at once with the flag.
    #[test]
    fn bad_flags_are_refused_by_name_before_any_work() {
        let bad = [0.0, -1.0, f64::NAN, f64::INFINITY, 1e300];
        let mut lines: Vec<(PilArgs, &str)> = Vec::new();
        for v in bad.into_iter().chain([3600.5]) {
            lines.push((PilArgs { timeout_s: v, ..args() }, "`--timeout-s`"));
        }
        for v in bad.into_iter().chain([0.5]) {
            lines.push((PilArgs { rpm: Some(v), ..args() }, "`--rpm`"));
        }
        for v in bad {
            lines.push((PilArgs { duration_s: v, ..args() }, "`--duration-s`"));
            lines.push((PilArgs { window_rev: v, ..args() }, "`--window-rev`"));
            lines.push((PilArgs { limit_um: Some(v), ..args() }, "`--limit-um`"));
        }
        for v in [-1.0, f64::NAN, 1e300] {
            lines.push((PilArgs { settle_s: v, ..args() }, "`--settle-s`"));
        }
        lines.push((PilArgs { design: Some("/nonexistent-design".into()), ..args() }, "`--design`"));
        for (a, flag) in lines {
            let e = run(&a).expect_err("refused").to_string();
            assert!(e.contains(flag), "{flag}: {e}");
        }
    }
}
