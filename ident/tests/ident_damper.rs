//! The damper identification end to end: targets against the closed-form corrected Eqs. 5-6, the seeded split,
//! the issue's accuracy targets, the JSON shape, and the staleness check of the generated files.

use controller_core::damper::SfdGeometry;
use controller_core::fuzzy::{TsModel, TsModelData};
use ident::codegen::{self, BLOB_FILE, MOD_LINE, RUST_FILE};
use ident::data::{sample_damper, split};
use ident::identify::{identify, IdentConfig, Identification, RULES};
use ident::report::Report;
use ident::IdentError;
use std::sync::OnceLock;

fn default_identification() -> &'static Identification {
    static ID: OnceLock<Identification> = OnceLock::new();
    ID.get_or_init(|| identify(&IdentConfig::default()).expect("default identification runs"))
}

#[test]
fn targets_are_the_corrected_closed_forms_per_unit_whirl() {
    let g = SfdGeometry::PAPER;
    let s = sample_damper(&g, 0.8, 161).unwrap();
    let (r, l, c) = (g.radius_m as f64, g.length_m as f64, g.clearance_m as f64);
    let k = r * l.powi(3) / (c * c);
    for ((&e, &br), &bt) in s.eps.iter().zip(&s.br).zip(&s.bt) {
        let d = 1.0 - e * e;
        // errata section 2: F_r = -2 mu omega R l^3 eps^2 / (c^2 (1-eps^2)^2), F_t = -pi mu omega R l^3 eps / (2 c^2 (1-eps^2)^1.5)
        let br_true = -2.0 * k * e * e / (d * d);
        let bt_true = -std::f64::consts::PI * k * e / (2.0 * d.powf(1.5));
        assert!((br - br_true).abs() <= 2e-6 * br_true.abs().max(1e-3), "eps {e}: B_r {br} vs {br_true}");
        assert!((bt - bt_true).abs() <= 2e-6 * bt_true.abs().max(1e-3), "eps {e}: B_t {bt} vs {bt_true}");
    }
    assert_eq!((s.eps[0], s.br[0], s.bt[0]), (0.0, 0.0, 0.0));
    assert!((s.eps[160] - 0.8).abs() < 1e-7);
    let e = sample_damper(&g, 0.99, 100).unwrap_err();
    assert!(matches!(e, IdentError::OutOfRange { field: "sampling.eps_max", .. }), "{e}");
    let bad = SfdGeometry { clearance_m: 0.0, ..g };
    let e = sample_damper(&bad, 0.8, 100).unwrap_err();
    assert!(matches!(e, IdentError::Invalid { field: "clearance_m", .. }), "{e}");
}

#[test]
fn split_is_seeded_disjoint_and_seventy_thirty() {
    let a = split(1000, 0.7, 0.2, 2026).unwrap();
    assert_eq!(a, split(1000, 0.7, 0.2, 2026).unwrap());
    assert_ne!(a, split(1000, 0.7, 0.2, 2027).unwrap());
    assert_eq!((a.train().len(), a.test.len(), a.validation.len()), (700, 300, 140));
    let mut all: Vec<usize> = a.train().into_iter().chain(a.test.iter().copied()).collect();
    all.sort_unstable();
    assert_eq!(all, (0..1000).collect::<Vec<_>>());
    // the test set is spread over the whole eps range, not a block of it
    assert!(a.test[0] < 20 && *a.test.last().unwrap() > 980);
}

#[test]
fn identification_meets_the_issue_targets() {
    let id = default_identification();
    for f in [&id.br, &id.bt] {
        assert!(f.test.rmse_rel <= 0.005, "{}: test rmse_rel {}", f.name, f.test.rmse_rel);
        assert!(f.train.rmse_rel <= 0.005, "{}: training rmse_rel {}", f.name, f.train.rmse_rel);
        for r in [f.regression, f.regression_test] {
            assert!((r.slope - 1.0).abs() <= 0.01, "{}: regression slope {}", f.name, r.slope);
        }
        assert!(f.test.err_min <= 0.0 && f.test.err_max >= 0.0);
        // ANFIS improved on the FCM start (the paper's primary fuzzy system)
        let fx = ident::data::pick(&id.samples.eps, &id.split.fit);
        let target = if f.name == "br" { &id.samples.br } else { &id.samples.bt };
        let fy = ident::data::pick(target, &id.split.fit);
        let start = ident::anfis::rmse(&f.initial, &fx, &fy);
        let end = ident::anfis::rmse(&f.training.model, &fx, &fy);
        assert!(end < 0.5 * start, "{}: ANFIS {end} vs FCM start {start}", f.name);
    }
}

#[test]
fn exported_f32_model_agrees_with_the_f64_model() {
    let id = default_identification();
    let model = TsModel::from_data(&id.data).unwrap();
    for &e in id.samples.eps.iter().step_by(7) {
        let (br, bt) = model.per_whirl(e as f32);
        let (br64, bt64) = (id.br.training.model.eval(e), id.bt.training.model.eval(e));
        assert!((br as f64 - br64).abs() < 1e-5 && (bt as f64 - bt64).abs() < 1e-5, "eps {e}");
    }
}

#[test]
fn json_report_has_exactly_the_issue_shape() {
    let id = default_identification();
    let v: serde_json::Value = serde_json::from_str(&Report::new(id).to_json()).unwrap();
    let keys = |v: &serde_json::Value| -> Vec<String> {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(keys(&v), ["br", "bt", "rules"]);
    assert_eq!(v["rules"], RULES);
    for out in ["br", "bt"] {
        assert_eq!(keys(&v[out]), ["regression", "test", "train"]);
        assert_eq!(keys(&v[out]["regression"]), ["intercept", "slope"]);
        for set in ["train", "test"] {
            assert_eq!(keys(&v[out][set]), ["err_max", "err_min", "rmse", "rmse_rel"]);
        }
    }
    // serde_json's default number parser may land one ulp off the shortest round-trip text its writer produced
    let rmse = v["bt"]["test"]["rmse"].as_f64().unwrap();
    assert!(
        (rmse - id.bt.test.rmse).abs() <= 4.0 * f64::EPSILON * id.bt.test.rmse.abs(),
        "{rmse} vs {}",
        id.bt.test.rmse
    );
}

/// Staleness check: the committed generated files are exactly what the identification produces now.
#[test]
fn generated_files_are_up_to_date() {
    let id = default_identification();
    let dir = std::path::Path::new(controller_core::generated::DIR);
    let hint = format!("stale: regenerate with `{}`", codegen::COMMAND);
    let committed = std::fs::read_to_string(dir.join(RUST_FILE)).expect("ts_default.rs exists");
    assert!(committed == codegen::rust_text(id), "{RUST_FILE} is {hint}");
    let blob = std::fs::read(dir.join(BLOB_FILE)).expect("ts_default.postcard exists");
    assert!(blob == codegen::blob(&id.data).unwrap(), "{BLOB_FILE} is {hint}");
    let mod_rs = std::fs::read_to_string(dir.join("mod.rs")).unwrap();
    assert!(mod_rs.lines().any(|l| l.trim() == MOD_LINE), "mod.rs lacks `{MOD_LINE}`");
    // What the core compiled in is the same data, and its blob loads back to it.
    assert_eq!(controller_core::generated::ts_default::DEFAULT_TS, id.data);
    assert_eq!(TsModelData::<RULES>::from_blob(&blob).unwrap(), id.data);
}

#[test]
fn mod_line_is_added_once() {
    let base = "//! doc\npub mod rotor_default;\n";
    let once = codegen::with_mod_line(base);
    assert_eq!(once, format!("{base}{MOD_LINE}\n"));
    assert_eq!(codegen::with_mod_line(&once), once);
}
