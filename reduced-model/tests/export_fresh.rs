//! The committed generated model must equal a fresh export of the current FE model: a changed rotor, FE assembly or
//! reduction cannot leave a stale model in the firmware silently. Regenerate with
//! `cargo run --release -p reduced-model -- export`.

use controller_core::generated::rotor_default::{DEFAULT_MODEL, STATES};
use controller_core::model::{ReducedModel, ReducedModelData};
use host_sim::spec::RotorSpec;
use reduced_model::export::{export, generated_dir, to_data, HEADER};

#[test]
fn committed_model_matches_a_fresh_export() {
    let p = reduced_model::run(&RotorSpec::default(), None).unwrap();
    let fresh = export(&p.design, &p.report).unwrap();
    let dir = generated_dir();
    let rs = std::fs::read_to_string(dir.join("rotor_default.rs")).unwrap();
    let blob = std::fs::read(dir.join("rotor_default.postcard")).unwrap();
    let hint = "stale generated model: run `cargo run --release -p reduced-model -- export` and commit";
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
