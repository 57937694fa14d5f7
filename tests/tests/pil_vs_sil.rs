//! Processor-in-the-loop reproduces software-in-the-loop: the same closed loop (nominal rotor, settled open loop on
//! the host, then each of fl, smc and fuzzy for a short run with the same noise seed) once with the controller in
//! process and once with the controller in the firmware under QEMU, both through host-sim's byte transport. The
//! firmware's replies are byte-identical to the host controller's (tests/tests/pil_link.rs), so the orbits must be
//! the same; the test allows 1 % on the disc radius min/mean/max and requires every frame answered on both sides.
//!
//! The firmware's time base: a second PIL run of fl starts the sender's `seq` and `time_us` just below their wrap
//! points, so both wrap inside the run; a wrap is no event, so its commands equal the plain SIL run's.
//!
//! Needs `qemu-system-arm` and the `thumbv7em-none-eabihf` rustup target (as pil_link.rs).

use pil::qemu;
use pil::transport;

use controller_core::law::LawKind;
use host_sim::sil::cases::{Case, LawSpec};
use host_sim::sil::stats::MinMeanMax;
use host_sim::sil::table::{row_of, SteadyWindow};
use rotor::spec::RotorSpec;
use std::path::Path;
use std::time::Duration;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 0.01 * b.abs().max(1e-9)
}

#[test]
fn pil_orbit_matches_sil_for_every_law() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repo root").to_path_buf();
    assert!(
        std::process::Command::new("qemu-system-arm").arg("--version").output().is_ok(),
        "qemu-system-arm is missing: `apt-get install qemu-system-arm` (cargo xtask test does this)"
    );
    let elf = qemu::build_firmware(&root, "qemu-an386", &[], None).expect("firmware build");
    let spec = RotorSpec::default();
    let rpm = spec.operation.speed_rpm;
    let scn = transport::compare_scenario(spec, rpm, 0.03, 3, 0.2).expect("scenario");
    let prep = scn.prepare().expect("settled plant");
    let start = prep.plant.time_s();
    let end = start + scn.settings.duration_s;
    // The whole closed-loop run (shorter than the 10 revolutions of compare's window).
    let window = SteadyWindow::last_revolutions(end, scn.profile.speed_rad_s(end), 10.0);
    let r_ohm = scn.settings.actuator.coil_resistance_ohm;
    // every law of the registry, so a new law is in PIL the moment it exists
    for (label, kind) in LawKind::ALL.map(|k| (k.name(), k)) {
        let sil = scn.run_case(&prep, &Case::new(label, LawSpec::Core(kind))).expect("SIL run");
        let log = std::env::temp_dir().join(format!("pil-vs-sil-{}-{label}.defmt", std::process::id()));
        let link = qemu::QemuLink::spawn(&elf, &log).expect("QEMU starts");
        let transport::PilRun { run: pil, cost, design } =
            transport::run_pil(&scn, &prep, kind, link, Duration::from_secs(5)).expect("PIL run");
        assert!(!design.uploaded, "the built-in rig runs the firmware's built-in design");
        let s = row_of(label, &sil, &window, r_ohm).expect("SIL row");
        let p = row_of(label, &pil, &window, r_ohm).expect("PIL row");
        eprintln!(
            "{label}: SIL radius {:?} um, PIL radius {:?} um, current rms {:.4} / {:.4} A, {:.0} (max {}) instructions/step",
            s.radius_um, p.radius_um, s.current_a.rms, p.current_a.rms, cost.mean, cost.max
        );
        let pairs = |m: &MinMeanMax| [m.min, m.mean, m.max];
        for (i, (a, b)) in pairs(&p.radius_um).into_iter().zip(pairs(&s.radius_um)).enumerate() {
            assert!(close(a, b), "{label}: radius stat {i} (min/mean/max): PIL {a} um vs SIL {b} um");
        }
        assert!(close(p.current_a.rms, s.current_a.rms), "{label}: current rms {:?} vs {:?}", p.current_a, s.current_a);
        assert_eq!(p.frames, s.frames, "{label}: frame counters");
        // Byte-identical replies: the very same command sequence, hence the same orbit.
        assert_eq!(pil.trace.command_a, sil.trace.command_a, "{label}: commanded currents");
        assert_eq!(p.frames.rejected, 0, "{label}: rejected frames");
        assert_eq!(cost.steps, pil.periods, "{label}: one cost record per period");
        assert!(cost.mean > 0.0 && cost.max > 0, "{label}: the firmware reports its step cost");
        if kind == LawKind::FeedbackLinearization {
            // seq wraps 100 periods into the run, time_us (the plant's clock, 100 us per period) 150 periods in
            let start_us = (start * 1e6).round() as u64;
            let counters = (u32::MAX - 99, 0u64.wrapping_sub(start_us + 150 * 100));
            let log = std::env::temp_dir().join(format!("pil-vs-sil-{}-wrap.defmt", std::process::id()));
            let link = qemu::QemuLink::spawn(&elf, &log).expect("QEMU starts");
            let wrap = transport::run_pil_from(&scn, &prep, kind, link, Duration::from_secs(5), counters, None)
                .expect("PIL run across the wraps")
                .run;
            assert!(wrap.periods > 200, "the run crosses both wraps");
            assert_eq!(wrap.trace.command_a, sil.trace.command_a, "commands across the seq and time wraps");
            assert_eq!(row_of(label, &wrap, &window, r_ohm).expect("row").frames, s.frames, "frames across the wraps");
        }
    }
}

/// A rig that is not the built-in one (12 mm span, disc at node 44: a 6-state design): its design is uploaded to the
/// firmware over the link, the firmware reports the rig's fingerprint, and the PIL commands equal SIL's.
#[test]
fn pil_with_an_uploaded_design_matches_sil_on_another_rig() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repo root").to_path_buf();
    let elf = qemu::build_firmware(&root, "qemu-an386", &[], None).expect("firmware build");
    let spec = RotorSpec::from_override_file(&root.join("tests/rigs/span12-disc44.toml")).expect("test rig");
    let rpm = spec.operation.speed_rpm;
    let scn = transport::compare_scenario(spec, rpm, 0.02, 5, 0.2).expect("scenario");
    assert!(!scn.design.summary.built_in);
    let prep = scn.prepare().expect("settled plant");
    let kind = LawKind::FeedbackLinearization;
    let sil = scn.run_case(&prep, &Case::new("fl", LawSpec::Core(kind))).expect("SIL run");
    let log = std::env::temp_dir().join(format!("pil-upload-{}.defmt", std::process::id()));
    let link = qemu::QemuLink::spawn(&elf, &log).expect("QEMU starts");
    let transport::PilRun { run: pil, cost, design } =
        transport::run_pil(&scn, &prep, kind, link, Duration::from_secs(5)).expect("PIL run");
    assert!(design.uploaded);
    assert_eq!(design.fingerprint, scn.design.fingerprint.hex(), "the firmware reports the rig's design");
    assert_ne!(design.fingerprint, reduced_model::builtin::fingerprint().hex());
    eprintln!(
        "uploaded design {} ({} states): {:.0} (max {}) instructions/step",
        design.fingerprint, scn.design.summary.states, cost.mean, cost.max
    );
    assert_eq!(pil.trace.command_a, sil.trace.command_a, "commanded currents with the uploaded design");
    assert_eq!(pil.periods, cost.steps);
}
