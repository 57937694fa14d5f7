//! `reduced-model` command line: `export` (generated model for controller-core), `fidelity` (report against the
//! full FE model) and `table` (what each extra mode or residual shape buys).

use anyhow::{bail, Result};
use clap::{Parser, Subcommand, ValueEnum};
use host_sim::spec::RotorSpec;
use reduced_model::fidelity::{sweep, FidelityReport, MAX_STATES};
use reduced_model::reduce::ResidualCorrection;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "reduced-model", about = "Modal reduction of the MRSFD rotor, observer design and export")]
struct Cli {
    /// TOML file overriding the default rotor (any subset of rotor-default.toml).
    #[arg(long, global = true)]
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
    /// Choose the reduction by the fidelity targets and write controller-core/src/generated/rotor_default.{rs,postcard}.
    Export {
        /// Write into this directory instead of controller-core/src/generated (mod.rs there must exist).
        #[arg(long)]
        dir: Option<PathBuf>,
        /// Only compare with the files on disk; exit 1 when they are stale.
        #[arg(long)]
        check: bool,
    },
    /// Fidelity of the exported model (or of `--modes R`) against the full FE model.
    Fidelity {
        /// Print the JSON contract only.
        #[arg(long)]
        json: bool,
        /// Real modes retained (both planes); default: the exported model's choice.
        #[arg(long)]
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
        Cmd::Export { dir, check } => {
            let p = reduced_model::run(&spec, None)?;
            let e = reduced_model::export::export(&p.design, &p.report)?;
            let dir = dir.unwrap_or_else(reduced_model::export::generated_dir);
            if check {
                let rs = std::fs::read_to_string(dir.join("rotor_default.rs")).unwrap_or_default();
                let pc = std::fs::read(dir.join("rotor_default.postcard")).unwrap_or_default();
                if rs != e.rust || pc != e.blob {
                    bail!("{} is stale: run `cargo run --release -p reduced-model -- export`", dir.display());
                }
                println!("generated model is up to date ({} states)", e.states);
            } else {
                reduced_model::export::write_default(&e, &dir)?;
                println!(
                    "wrote {}/rotor_default.{{rs,postcard}} ({} states, {} blob bytes)",
                    dir.display(),
                    e.states,
                    e.blob.len()
                );
                print!("{}", summary(&p.report));
            }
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
            let p = reduced_model::run(&spec, None)?;
            let rows = sweep(&p.rotor, &reduced_model::options_for(&spec), &p.full, MAX_STATES)?;
            print!("{}", reduced_model::fidelity::markdown_table(&rows));
        }
    }
    Ok(())
}
