//! `host-sim faults [--rpm R] [--law L] [--duration-s T] [--classes a,b] [--json] [--out DIR]`: the fault campaign
//! (see `host_sim::faults`): the closed loop with one fault class injected at a time, next to the no-fault run.

use std::path::PathBuf;

use anyhow::Context;
use controller_core::law::LawKind;
use host_sim::faults::{run_campaign, CampaignSettings, FaultClass};
use rotor::spec::run_limits::{DURATION_S, RUN_RPM};

use super::prepare_out_dir;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Shaft speed (rpm).
    #[arg(long, default_value_t = 1000.0, allow_hyphen_values = true)]
    pub rpm: f64,
    /// The law under test.
    #[arg(long, value_parser = super::parse_law, default_value = "fl")]
    pub law: LawKind,
    /// Rig file overriding the built-in rig; the campaign runs that rig's design.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Run this design (a directory written by `reduced-model design`) instead of deriving the rig's own; refused
    /// unless its fingerprint is the rig's.
    #[arg(long, value_name = "DIR")]
    pub design: Option<PathBuf>,
    /// Closed-loop time per class (s).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub duration_s: f64,
    /// Only these classes (comma separated); default: all, the no-fault reference first.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub classes: Option<Vec<FaultClass>>,
    /// Seed of the sensor noise and of the injected faults.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: u64,
    /// JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the JSON result (rows and episodes) into this directory as faults.json.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also write the sampled link traffic as fuzz seed corpora into DIR/<target>/ (e.g. controller-core/fuzz/corpus).
    #[arg(long, value_name = "DIR")]
    pub seed_corpus: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    RUN_RPM.check(a.rpm)?;
    DURATION_S.check(a.duration_s)?;
    if let Some(dir) = &a.out {
        prepare_out_dir("--out", dir)?;
    }
    if let Some(dir) = &a.seed_corpus {
        prepare_out_dir("--seed-corpus", dir)?;
    }
    let rig = super::load_spec(&a.config)?;
    let design = a.design.as_ref().map(|dir| host_sim::sil::design_in(dir, &rig)).transpose()?;
    let mut s = CampaignSettings {
        speed_rpm: a.rpm,
        law: a.law,
        rig,
        design,
        duration_s: a.duration_s,
        seed: a.seed,
        ..Default::default()
    };
    if let Some(c) = a.classes {
        if !c.contains(&FaultClass::None) {
            s.classes = std::iter::once(FaultClass::None).chain(c).collect();
        } else {
            s.classes = c;
        }
    }
    let res = run_campaign(&s)?;
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join("faults.json");
        std::fs::write(&path, serde_json::to_string_pretty(&res)?)
            .with_context(|| format!("writing {}", path.display()))?;
        res.write_outputs(dir).with_context(|| format!("writing the campaign's files to {}", dir.display()))?;
    }
    if let Some(dir) = &a.seed_corpus {
        let (files, bytes) = host_sim::faults::corpus::write_seed_corpus(&res, dir)
            .with_context(|| format!("writing the seed corpus to {}", dir.display()))?;
        eprintln!("seed corpus: {files} inputs, {bytes} bytes under {}", dir.display());
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "speed_rpm": res.settings.speed_rpm,
                "law": res.settings.law,
                "duration_s": res.settings.duration_s,
                "safe_current_a": res.safe_current_a,
                "recovery_frames": res.recovery_frames,
                "command_timeout_periods": res.command_timeout_periods,
                "rows": res.rows,
                "design": res.design.design_object(),
            }))?
        );
    } else {
        print!("{}", res.table());
    }
    Ok(())
}
