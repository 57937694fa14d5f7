//! `reduced-model` command line: `design` (one rig -> its fingerprinted design), `regen` (the built-in design in
//! controller-core), `export` (the reduced model alone), `fidelity` (report against the full FE model) and `table`
//! (what each extra mode or residual shape buys).

use anyhow::{bail, Result};
use clap::{Parser, Subcommand, ValueEnum};
use reduced_model::builtin::REGEN_COMMAND;
use reduced_model::design::{design, DesignSettings};
use reduced_model::fidelity::{sweep, FidelityReport, MAX_STATES};
use reduced_model::reduce::ResidualCorrection;
use rotor::spec::RotorSpec;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "reduced-model", about = "Modal reduction of the MRSFD rotor, observer design and export")]
struct Cli {
    /// Rig file overriding the built-in rig (any subset of rotor/rotor-default.toml).
    #[arg(long = "config", visible_alias = "spec", global = true, value_name = "FILE")]
    spec: Option<PathBuf>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum Residual {
    None,
    Damper,
    DamperDisc,
}

impl From<Residual> for ResidualCorrection {
    fn from(r: Residual) -> Self {
        match r {
            Residual::None => ResidualCorrection::None,
            Residual::Damper => ResidualCorrection::Damper,
            Residual::DamperDisc => ResidualCorrection::DamperAndDisc,
        }
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Design the rig: reduced model + observer, TS damper model, controller configuration, fingerprinted.
    /// Writes model.postcard, ts.postcard, design.json and rig.toml into `--out`.
    Design {
        /// Directory for the design files (created).
        #[arg(long)]
        out: PathBuf,
        /// Real modes retained (both planes); default: the cheapest reduction that meets the fidelity targets.
        #[arg(long, allow_hyphen_values = true)]
        modes: Option<usize>,
        /// Residual static correction with `--modes`.
        #[arg(long, value_enum, default_value = "damper")]
        residual: Residual,
        /// Print design.json on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Regenerate the built-in design in controller-core/src/generated from the built-in rig (the only command
    /// that writes there); `--check` only compares and fails when the committed files are stale.
    Regen {
        #[arg(long)]
        check: bool,
    },
    /// Choose the reduction by the fidelity targets and write rotor_default.{rs,postcard} into `--out`.
    Export {
        /// Directory for the generated files (created; a `mod.rs` there gets the module line).
        #[arg(long)]
        out: PathBuf,
    },
    /// Fidelity of the exported model (or of `--modes R`) against the full FE model.
    Fidelity {
        /// Print the JSON contract only.
        #[arg(long)]
        json: bool,
        /// Real modes retained (both planes); default: the exported model's choice.
        #[arg(long, allow_hyphen_values = true)]
        modes: Option<usize>,
        /// Residual static correction with `--modes` (default: damper).
        #[arg(long, value_enum, default_value = "damper")]
        residual: Residual,
        /// Write PNG figures (FRF overlays, frequency-error bars, time response) into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Markdown table of every candidate reduction up to the state budget.
    Table,
}

fn load_spec(path: &Option<PathBuf>) -> Result<RotorSpec> {
    match path {
        None => Ok(RotorSpec::default()),
        Some(p) => RotorSpec::from_override_file(p).map_err(|e| anyhow::anyhow!("`--spec`: {e}")),
    }
}

fn residual_name(r: ResidualCorrection) -> &'static str {
    match r {
        ResidualCorrection::None => "none",
        ResidualCorrection::Damper => "damper",
        ResidualCorrection::DamperAndDisc => "damper+disc",
    }
}

fn summary(r: &FidelityReport) -> String {
    let mut s = format!("modes {} (residual: {}), states {}\n", r.modes_retained, residual_name(r.residual), r.states);
    for (i, f) in r.reduced_freqs_hz.iter().enumerate() {
        let full: Vec<String> = r.full_freqs_hz.iter().map(|v| format!("{:.4}", v[i])).collect();
        s +=
            &format!("  mode {}: reduced {f:.4} Hz; full at {:?} rpm: [{}] Hz\n", i + 1, r.speeds_rpm, full.join(", "));
    }
    s += &format!(
        "  frequency error (exported, frozen gyroscopics) {:?} %\n  frequency error (basis, gyroscopics re-projected) {:?} %\n",
        r.freq_error_max_pct, r.freq_error_reprojected_pct
    );
    s += &format!(
        "  FRF error {:.4} % over {:?} Hz (worst: {} at {:.2} Hz)\n",
        r.frf_error_max_pct, r.frf_band_hz, r.frf_worst.0, r.frf_worst.1
    );
    s += &format!(
        "  orbit error {:.4} % (full {:.3} um, reduced f32 {:.3} um)\n  observer spectral radius {:.6}\n",
        r.orbit_error_pct,
        r.orbit_full_m * 1e6,
        r.orbit_reduced_m * 1e6,
        r.observer_spectral_radius
    );
    s
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    let spec = load_spec(&cli.spec)?;
    match cli.cmd {
        Cmd::Design { out, modes, residual, json } => {
            let settings = match modes {
                None => DesignSettings::default(),
                Some(m) => DesignSettings::with_reduction(m, residual.into()),
            };
            // the output directory is checked before the design work starts
            std::fs::create_dir_all(&out)
                .map_err(|e| anyhow::anyhow!("`--out` {}: cannot create: {e}", out.display()))?;
            let t0 = std::time::Instant::now();
            let d = design(&spec, &settings)?;
            let files = d.design.write(&spec, &out)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&d.design.summary)?);
            } else {
                let s = &d.design.summary;
                println!(
                    "design {} ({} states, {} TS rules, design speed {:.1} rpm, period {} us) in {:.1} s",
                    s.fingerprint,
                    s.states,
                    s.rules,
                    s.design_speed_rpm,
                    s.period_s * 1e6,
                    t0.elapsed().as_secs_f64()
                );
                print!("{}", summary(&d.report));
                for f in files {
                    println!("wrote {}", f.display());
                }
            }
        }
        Cmd::Regen { check } => {
            if cli.spec.is_some() {
                bail!("`regen` designs the built-in rig only; `--config` is for `design`");
            }
            let dir = std::path::Path::new(controller_core::generated::DIR);
            if check {
                let tmp = std::env::temp_dir().join(format!("mrsfd-regen-check-{}", std::process::id()));
                std::fs::create_dir_all(&tmp)?;
                std::fs::write(tmp.join("mod.rs"), std::fs::read(dir.join("mod.rs"))?)?;
                let files = reduced_model::builtin::regenerate(&tmp)?;
                let mut stale = Vec::new();
                for f in &files {
                    let name = f.file_name().unwrap_or_default();
                    if std::fs::read(f)? != std::fs::read(dir.join(name)).unwrap_or_default() {
                        stale.push(name.to_string_lossy().into_owned());
                    }
                }
                let _ = std::fs::remove_dir_all(&tmp);
                if !stale.is_empty() {
                    bail!("stale in {}: {}; run `{REGEN_COMMAND}`", dir.display(), stale.join(", "));
                }
                println!("the built-in design in {} is up to date", dir.display());
            } else {
                for f in reduced_model::builtin::regenerate(dir)? {
                    println!("wrote {}", f.display());
                }
            }
        }
        Cmd::Export { out } => {
            let p = reduced_model::run(&spec, None)?;
            let e = reduced_model::export::export(&p.design, &p.report)?;
            std::fs::create_dir_all(&out)
                .map_err(|e| anyhow::anyhow!("`--out` {}: cannot create: {e}", out.display()))?;
            let m = out.join("mod.rs");
            if !m.exists() {
                std::fs::write(&m, "")?;
            }
            reduced_model::export::write_default(&e, &out)?;
            println!(
                "wrote {}/rotor_default.{{rs,postcard}} ({} states, {} blob bytes)",
                out.display(),
                e.states,
                e.blob.len()
            );
            print!("{}", summary(&p.report));
        }
        Cmd::Fidelity { json, modes, residual, out } => {
            let p = reduced_model::run(&spec, modes.map(|m| (m, residual.into())))?;
            if json {
                println!("{}", p.report.to_json());
            } else {
                print!("{}", summary(&p.report));
            }
            if let Some(dir) = out {
                let files = reduced_model::plots::write_all(&dir, &p.rotor, &p.design, &p.report, &p.full)?;
                if !json {
                    println!("figures in {}: {}", dir.display(), files.join(", "));
                }
            }
        }
        Cmd::Table => {
            // the reference only, not a chosen reduction: the table is what to read when none meets the targets
            let (rotor, full) = reduced_model::reference(&spec)?;
            let rows = sweep(&rotor, &reduced_model::options_for(&spec), &full, MAX_STATES)?;
            print!("{}", reduced_model::fidelity::markdown_table(&rows));
        }
    }
    Ok(())
}
