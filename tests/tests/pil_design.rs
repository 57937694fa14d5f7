//! `cargo xtask pil --config RIG --design DIR` runs a design the user made (here with its own `--modes`, the way
//! forward for a rig whose automatic reduction fails the fidelity targets): the firmware reports that design's
//! fingerprint after the upload, and its closed loop is the SIL's on the same design (the firmware's replies are
//! the host controller's, tests/tests/pil_link.rs, so the orbits agree to 1 %). For any other rig the design is
//! refused, naming `--design` and both fingerprints, before the firmware is built.
//!
//! Needs `qemu-system-arm` and the `thumbv7em-none-eabihf` rustup target (as pil_link.rs).

use controller_core::law::LawKind;
use host_sim::sil::cases::{Case, LawSpec};
use host_sim::sil::scenario::Scenario;
use host_sim::sil::table::{row_of, SteadyWindow};
use pil::PilArgs;
use reduced_model::design::{design, DesignSettings};
use reduced_model::reduce::ResidualCorrection;
use rotor::spec::RotorSpec;
use std::path::Path;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 0.01 * b.abs().max(1e-9)
}

#[test]
fn pil_runs_the_users_design_of_its_rig_and_refuses_it_for_another() {
    let rig = Path::new(env!("CARGO_MANIFEST_DIR")).join("rigs/soft-bearings.toml");
    let spec = RotorSpec::from_override_file(&rig).expect("rig");
    let dir = std::env::temp_dir().join(format!("pil-design-{}", std::process::id()));
    let made = design(&spec, &DesignSettings::with_reduction(2, ResidualCorrection::Damper)).expect("design").design;
    made.write(&spec, &dir).expect("design written");
    let fp = made.fingerprint.hex();

    let args = PilArgs {
        law: LawKind::Fuzzy,
        config: Some(rig.clone()),
        duration_s: 0.03,
        rpm: None,
        seed: 3,
        limit_um: None,
        settle_s: 0.2,
        window_rev: 10.0,
        timeout_s: 5.0,
        modes: None,
        design: Some(dir.clone()),
        json: true,
    };
    let (out, _log) = pil::run(&args).expect("PIL run on the user's design");
    assert!(out.firmware_design.uploaded, "the user's design is uploaded");
    assert_eq!(out.firmware_design.fingerprint, fp, "the firmware runs the design in {}", dir.display());
    assert_eq!(out.design["fingerprint"], fp);
    let f = &out.row.frames;
    assert!(f.sent > 0 && f.received == f.sent && f.rejected == 0, "frames {f:?}");

    // the SIL on the same design, scenario and window
    let design = host_sim::sil::design_in(&dir, &spec).expect("design loads for its rig");
    let rpm = spec.operation.speed_rpm;
    let scn =
        Scenario::constant_speed_with(spec, rpm, args.duration_s, args.seed, args.settle_s, design).expect("scenario");
    let prep = scn.prepare().expect("settled plant");
    let end = prep.plant.time_s() + scn.settings.duration_s;
    let window = SteadyWindow::last_revolutions(end, scn.profile.speed_rad_s(end), args.window_rev);
    let sil = scn.run_case(&prep, &Case::new("fuzzy", LawSpec::Core(LawKind::Fuzzy))).expect("SIL run");
    let s = row_of("fuzzy", &sil, &window, scn.settings.actuator.coil_resistance_ohm).expect("SIL row");
    let (p, s) = (out.row.radius_um, s.radius_um);
    for (a, b) in [(p.min, s.min), (p.mean, s.mean), (p.max, s.max)] {
        assert!(close(a, b), "PIL radius {a} um vs SIL {b} um");
    }

    // the built-in rig with this design: refused by name before any build
    let e = pil::run(&PilArgs { config: None, ..args }).expect_err("another rig's design").to_string();
    let builtin = reduced_model::builtin::fingerprint().hex();
    assert!(e.contains("`--design`") && e.contains(&fp) && e.contains(&builtin), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
