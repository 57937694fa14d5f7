//! One rig file, one design: two rigs that differ from the built-in one (tests/rigs/) each get their own design,
//! and the SIL runs that design, never the built-in one.
//!
//! Independent truths: the retained frequencies against the full FE model's damped modes of the same rig (damper
//! linearised at mu_f, as the design linearises it, at the design speed); the observer's disc estimate against the
//! full linear FE model's response (reduced-model's own test does it for every rig here); the closed loop against
//! the uncontrolled plant of the same rig.

use reduced_model::design::{design, fingerprint, DesignSettings};
use rotor::analysis::LinearRotor as FullRotor;
use rotor::spec::RotorSpec;

pub const RIGS: [(&str, &str); 2] = [
    ("span12-disc44", include_str!("../rigs/span12-disc44.toml")),
    ("soft-bearings", include_str!("../rigs/soft-bearings.toml")),
];

fn rig(text: &str) -> RotorSpec {
    RotorSpec::from_toml_overrides(text).unwrap()
}

#[test]
fn each_rig_gets_its_own_design_with_the_rigs_frequencies() {
    let builtin = reduced_model::builtin::fingerprint();
    let mut seen = vec![builtin];
    for (name, text) in RIGS {
        let spec = rig(text);
        let d = design(&spec, &DesignSettings::default()).unwrap().design;
        assert_eq!(d.fingerprint, fingerprint(&spec, &DesignSettings::default()), "{name}");
        assert!(!seen.contains(&d.fingerprint), "{name}: fingerprint {} not its own", d.fingerprint);
        seen.push(d.fingerprint);
        assert!(d.summary.fidelity.meets_targets, "{name}: fidelity targets {:?}", d.summary.fidelity);

        let full = FullRotor::new(&spec, Some(spec.sfd.mu_f_pa_s)).unwrap();
        let speed = d.summary.design_speed_rpm * std::f64::consts::PI / 30.0;
        let modes = full.damped_modes(speed, 2 * d.summary.retained_freq_hz.len()).unwrap();
        let mut full_hz: Vec<f64> = modes.modes.iter().map(|m| m.freq_hz).collect();
        full_hz.sort_by(f64::total_cmp);
        let mut reduced_hz = d.summary.retained_freq_hz.clone();
        reduced_hz.sort_by(f64::total_cmp);
        for (k, r) in reduced_hz.iter().enumerate() {
            let f = full_hz[k];
            assert!((r - f).abs() <= 0.005 * f, "{name}: retained {r:.4} Hz vs full {f:.4} Hz (mode {})", k + 1);
        }
        println!(
            "{name}: design {} ({} states), retained {reduced_hz:.3?} Hz, full {full_hz:.3?} Hz",
            d.fingerprint, d.summary.states
        );
    }
}

#[test]
fn a_design_is_refused_for_any_other_rig_naming_both_fingerprints() {
    let dir = std::env::temp_dir().join(format!("own-rig-design-{}", std::process::id()));
    let spec = rig(RIGS[1].1);
    let d = design(&spec, &DesignSettings::default()).unwrap().design;
    d.write(&spec, &dir).unwrap();
    let loaded = reduced_model::design::Design::load_for(&dir, &spec, &DesignSettings::default()).unwrap();
    assert_eq!(loaded.model_blob, d.model_blob);
    for other in [RotorSpec::default(), rig(RIGS[0].1), {
        let mut s = spec.clone();
        s.controller.period_us = 200.0;
        s
    }] {
        let e = reduced_model::design::Design::load_for(&dir, &other, &DesignSettings::default()).unwrap_err();
        let msg = e.to_string();
        let want = fingerprint(&other, &DesignSettings::default()).hex();
        assert!(msg.contains(&d.fingerprint.hex()) && msg.contains(&want), "{msg}");
    }
    // a damaged model file: refused when loaded, naming it, not at the first run
    for (file, at, part) in [
        ("model.postcard", 40, "reduced model"),
        ("ts.postcard", 40, "TS model"),
        ("model.postcard", usize::MAX, "reduced model"),
    ] {
        let path = dir.join(file);
        let good = std::fs::read(&path).unwrap();
        let mut bad = good.clone();
        match bad.get_mut(at) {
            Some(b) => *b ^= 0x5a,
            None => bad.truncate(good.len() / 2),
        }
        std::fs::write(&path, &bad).unwrap();
        let e = reduced_model::design::Design::load_for(&dir, &spec, &DesignSettings::default()).unwrap_err();
        assert!(e.to_string().contains(file) && e.to_string().contains(part), "{file}: {e}");
        std::fs::write(&path, &good).unwrap();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A design made with its own settings (`reduced-model design --modes M`) is this rig's all the same: it records
/// its settings, and the rig with them gives its fingerprint, so `--design` runs it; for any other rig it is
/// refused as before, and a design whose recorded settings were changed no longer matches its fingerprint.
#[test]
fn a_design_with_its_own_settings_runs_for_its_rig_only() {
    use reduced_model::reduce::ResidualCorrection;
    let dir = std::env::temp_dir().join(format!("own-settings-design-{}", std::process::id()));
    let spec = rig(RIGS[1].1);
    let settings = DesignSettings::with_reduction(3, ResidualCorrection::Damper);
    let d = design(&spec, &settings).unwrap().design;
    assert_ne!(d.fingerprint, fingerprint(&spec, &DesignSettings::default()));
    d.write(&spec, &dir).unwrap();
    let loaded = reduced_model::design::Design::load_for(&dir, &spec, &DesignSettings::default()).unwrap();
    assert_eq!((loaded.model_blob, loaded.summary.states), (d.model_blob.clone(), 12));
    let e = reduced_model::design::Design::load_for(&dir, &RotorSpec::default(), &DesignSettings::default());
    assert!(e.is_err_and(|e| e.to_string().contains(&d.fingerprint.hex())));
    // every SIL command's `--design` (host_sim::sil::design_in): the fault campaign runs it, not the rig's own
    let given = host_sim::sil::design_in(&dir, &spec).unwrap();
    let s = host_sim::faults::CampaignSettings { rig: spec.clone(), design: Some(given), ..Default::default() };
    let scn = host_sim::faults::scenario(&s).unwrap();
    assert_eq!((scn.design.fingerprint, &scn.design.model_blob), (d.fingerprint, &d.model_blob));
    assert!(host_sim::sil::design_in(&dir, &RotorSpec::default()).is_err());
    // recorded settings that are not the ones hashed: refused
    let json = dir.join("design.json");
    let text = std::fs::read_to_string(&json).unwrap().replace("\"ident_seed\": 2026", "\"ident_seed\": 7");
    assert!(text.contains("\"ident_seed\": 7"));
    std::fs::write(&json, text).unwrap();
    assert!(reduced_model::design::Design::load_for(&dir, &spec, &DesignSettings::default()).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}
