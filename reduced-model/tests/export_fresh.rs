//! The committed generated model must equal a fresh export of the current FE model: a changed rotor, FE assembly or
//! reduction cannot leave a stale model in the firmware silently. Regenerate with
//! `cargo xtask regen`.

use controller_core::generated::rotor_default::{DEFAULT_MODEL, STATES};
use controller_core::model::{ReducedModel, ReducedModelData};
use reduced_model::builtin::REGEN_COMMAND;

fn generated_dir() -> &'static std::path::Path {
    std::path::Path::new(controller_core::generated::DIR)
}
use reduced_model::export::{export, to_data, HEADER};
use rotor::spec::RotorSpec;

#[test]
fn committed_model_matches_a_fresh_export() {
    let p = reduced_model::run(&RotorSpec::default(), None).unwrap();
    let fresh = export(&p.design, &p.report).unwrap();
    let dir = generated_dir();
    let rs = std::fs::read_to_string(dir.join("rotor_default.rs")).unwrap();
    let blob = std::fs::read(dir.join("rotor_default.postcard")).unwrap();
    let hint = format!("stale generated model: run `{REGEN_COMMAND}` and commit");
    assert!(rs.starts_with(HEADER));
    assert!(rs == fresh.rust, "{hint} (rotor_default.rs differs)");
    assert!(blob == fresh.blob, "{hint} (rotor_default.postcard differs)");
    assert!(std::fs::read_to_string(dir.join("mod.rs")).unwrap().contains("pub mod rotor_default;"));

    // The compiled-in constant, the blob and the fresh design are the same numbers.
    assert_eq!(STATES, p.design.states());
    let fresh_data: ReducedModelData<STATES> = to_data(&p.design).unwrap();
    assert_eq!(DEFAULT_MODEL, fresh_data);
    assert_eq!(ReducedModelData::<STATES>::from_blob(&blob).unwrap(), DEFAULT_MODEL);
    assert!(ReducedModel::from_data(&DEFAULT_MODEL).is_ok());
}

#[test]
fn export_is_deterministic() {
    let a = reduced_model::run(&RotorSpec::default(), None).unwrap();
    let b = reduced_model::run(&RotorSpec::default(), None).unwrap();
    assert_eq!(export(&a.design, &a.report).unwrap(), export(&b.design, &b.report).unwrap());
}

/// The built-in design's identity (fingerprint and summary) is that of a fresh design of the built-in rig, and a
/// changed rig or setting changes the fingerprint.
#[test]
fn committed_design_identity_matches_a_fresh_design() {
    use reduced_model::design::{design, fingerprint, DesignSettings};
    let spec = RotorSpec::default();
    let d = design(&spec, &DesignSettings::default()).unwrap();
    let committed = std::fs::read_to_string(generated_dir().join("design_default.rs")).unwrap();
    let hint = format!("stale built-in design identity: run `{REGEN_COMMAND}` and commit");
    assert!(committed == reduced_model::builtin::design_rust(&d.design), "{hint} (design_default.rs differs)");
    assert_eq!(d.design.fingerprint, reduced_model::builtin::fingerprint(), "{hint}");
    // the built-in design is what a design of the built-in rig produces, blob for blob
    let b = reduced_model::builtin::design_if(&spec, d.design.fingerprint).unwrap().expect("built-in");
    assert_eq!(b.model_blob, d.design.model_blob);
    assert_eq!(b.ts_blob, d.design.ts_blob);
    assert_eq!(b.config, d.design.config);

    let base = fingerprint(&spec, &DesignSettings::default());
    let mut other = spec.clone();
    other.sensors.probe_noise_rms_m *= 1.0 + 1e-12;
    assert_ne!(fingerprint(&other, &DesignSettings::default()), base, "any rig value changes the fingerprint");
    let settings = DesignSettings { ident_seed: 1, ..DesignSettings::default() };
    assert_ne!(fingerprint(&spec, &settings), base, "the design settings are part of the fingerprint");
    // the same rig spelled differently (a complete file, comments gone) has the same fingerprint
    let respelled = RotorSpec::from_toml_full(&spec.to_toml()).unwrap();
    assert_eq!(fingerprint(&respelled, &DesignSettings::default()), base);
}
