//! Fidelity targets of the exported reduced model on the default rotor (issue targets: retained-frequency error
//! <= 0.5 %, FRF error <= 5 % over 0-50 Hz, unbalance-orbit error <= 2 %, <= 16 states, stable observer).

use reduced_model::fidelity::{candidates, evaluate, MAX_STATES};
use reduced_model::reduce::{design, DesignOptions};
use reduced_model::Pipeline;
use rotor::spec::RotorSpec;
use std::sync::OnceLock;

fn pipeline() -> &'static Pipeline {
    static P: OnceLock<Pipeline> = OnceLock::new();
    P.get_or_init(|| reduced_model::run(&RotorSpec::default(), None).unwrap())
}

#[test]
fn exported_model_meets_every_target() {
    let r = &pipeline().report;
    assert_eq!(r.speeds_rpm, vec![0.0, 1000.0, 2000.0]);
    for (rpm, e) in r.speeds_rpm.iter().zip(&r.freq_error_max_pct) {
        assert!(*e <= 0.5, "frequency error {e} % at {rpm} rpm");
    }
    assert!(r.frf_error_max_pct <= 5.0, "FRF error {} %", r.frf_error_max_pct);
    assert!(r.orbit_error_pct <= 2.0, "orbit error {} %", r.orbit_error_pct);
    assert!(r.states <= 16 && r.states == 2 * pipeline().design.dofs() + 2);
    // Design speed is where the frozen gyroscopics are exact: far better there than away from it.
    assert!(r.freq_error_max_pct[1] < 0.05 && r.freq_error_max_pct[0] > r.freq_error_max_pct[1]);
}

#[test]
fn retained_frequencies_are_the_first_bending_pair() {
    let r = &pipeline().report;
    // First forward/backward whirl near 21.4 Hz (first critical ~1290 rpm per rotor-default.md).
    for f in &r.reduced_freqs_hz {
        assert!((21.0..22.0).contains(f), "{f}");
    }
    let o = &r.full_freqs_hz[1];
    assert!(o[1] > o[0], "forward above backward at 1000 rpm");
}

/// The choice is the cheapest: every candidate with fewer states fails at least one target.
#[test]
fn chosen_model_is_the_cheapest_that_passes() {
    let p = pipeline();
    let base = reduced_model::options_for(&RotorSpec::default());
    for (modes, residual) in candidates(MAX_STATES, p.rotor.ndof()) {
        let d = design(&p.rotor, &DesignOptions { modes, residual, ..base.clone() }).unwrap();
        if d.states() >= p.design.states() {
            break;
        }
        assert!(!evaluate(&p.rotor, &d, &p.full).meets_targets(), "{modes} modes {residual:?} also passes");
    }
}

/// Observer margin, also with the f32-rounded matrices the core holds.
#[test]
fn observer_is_stable_with_margin_in_f32() {
    let d = &pipeline().design;
    assert!(d.observer_spectral_radius < 0.999, "rho {}", d.observer_spectral_radius);
    let r = reduced_model::fidelity::f32_rounded;
    let closed = (nalgebra::DMatrix::identity(d.states(), d.states()) - r(&d.kalman.l) * r(&d.c_meas)) * r(&d.a_d);
    let rho = reduced_model::dense::spectral_radius(&closed);
    assert!((rho - d.observer_spectral_radius).abs() < 1e-4 && rho < 0.999, "f32 rho {rho}");
    assert!(reduced_model::kalman::dare_residual(&d.a_d, &d.c_meas, &d.q, &d.r, &d.kalman.p) < 1e-8);
}

#[test]
fn cli_json_has_exactly_the_contract_keys() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_reduced-model"))
        .args(["fidelity", "--json", "--modes", "2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    let mut expect = vec![
        "modes_retained",
        "states",
        "freq_error_max_pct",
        "speeds_rpm",
        "frf_error_max_pct",
        "frf_band_hz",
        "orbit_error_pct",
    ];
    expect.sort();
    let mut got = keys.clone();
    got.sort();
    assert_eq!(got, expect);
    assert_eq!(v["modes_retained"], 2);
    assert_eq!(v["frf_band_hz"], serde_json::json!([0, 50]));
    assert_eq!(v["speeds_rpm"], serde_json::json!([0, 1000, 2000]));
}

/// The fidelity CSV carries the report's own numbers, one tidy row per metric and speed, and judges each against
/// its target: a metric pushed over its target reads `false`.
#[test]
fn fidelity_csv_rows_are_the_report_and_its_targets() {
    use reduced_model::design::FidelitySummary;
    let r = &pipeline().report;
    let mut f = FidelitySummary::of(r);
    let parse = |csv: &str| -> Vec<Vec<String>> {
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some(FidelitySummary::CSV_HEADER));
        lines.map(|l| l.split(',').map(str::to_string).collect()).collect()
    };
    let rows = parse(&f.csv());
    let freq: Vec<&Vec<String>> = rows.iter().filter(|r| r[0] == "freq_error_max").collect();
    assert_eq!(freq.len(), r.speeds_rpm.len());
    for (row, (rpm, e)) in freq.iter().zip(r.speeds_rpm.iter().zip(&r.freq_error_max_pct)) {
        assert_eq!(row[1].parse::<f64>().unwrap(), *rpm);
        assert_eq!(row[2].parse::<f64>().unwrap(), *e, "values round-trip exactly");
        assert_eq!(row[3], "%");
    }
    let value = |rows: &[Vec<String>], m: &str| rows.iter().find(|r| r[0] == m).map(|r| r[2].parse::<f64>().unwrap());
    assert_eq!(value(&rows, "frf_error_max"), Some(r.frf_error_max_pct));
    assert_eq!(value(&rows, "orbit_error"), Some(r.orbit_error_pct));
    assert_eq!(value(&rows, "observer_spectral_radius"), Some(r.observer_spectral_radius));
    assert!(rows.iter().all(|row| row.len() == 6 && row[5] == "true"), "the default design meets every target");
    f.frf_error_max_pct = 7.5;
    let bad = parse(&f.csv());
    let frf = bad.iter().find(|r| r[0] == "frf_error_max").unwrap();
    assert_eq!((frf[2].as_str(), frf[5].as_str()), ("7.5", "false"));
}

/// A rig whose every candidate misses the targets (the built-in rotor run at 9000 rpm, far above its criticals):
/// the choice says so, and the table of candidates, which is what to read then, is still made from the reference.
#[test]
fn a_rig_with_no_passing_candidate_still_gets_its_table() {
    let spec = RotorSpec::from_toml_overrides("[operation]\nspeed_rpm = 9000.0\n").unwrap();
    let e = reduced_model::run(&spec, None).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(e.contains("no reduced model") && e.contains("reduced-model table"), "{e}");
    let (rotor, full) = reduced_model::reference(&spec).unwrap();
    let rows = reduced_model::fidelity::sweep(&rotor, &reduced_model::options_for(&spec), &full, MAX_STATES).unwrap();
    assert_eq!(rows.len(), candidates(MAX_STATES, rotor.ndof()).len());
    assert!(rows.iter().all(|r| !r.passes));
}

/// The orbit error is relative and the linear response proportional to the unbalance: the same for any unbalance
/// of the rig, and a balanced rig (measured with a reference unbalance, not 0 / 0) is designed as the others.
#[test]
fn orbit_error_does_not_depend_on_the_size_of_the_unbalance() {
    let p = pipeline();
    for mass_radius_kg_m in [0.0, 7.3e-4] {
        let spec =
            RotorSpec::from_toml_overrides(&format!("[unbalance]\nmass_radius_kg_m = {mass_radius_kg_m:e}\n")).unwrap();
        let q = reduced_model::run(&spec, None).unwrap();
        assert_eq!(q.design.states(), p.design.states(), "m_u r_u {mass_radius_kg_m}");
        let (a, b) = (q.report.orbit_error_pct, p.report.orbit_error_pct);
        assert!(a.is_finite() && (a - b).abs() <= 1e-6 * b, "m_u r_u {mass_radius_kg_m}: {a} % against {b} %");
    }
}
