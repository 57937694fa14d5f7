//! The vibration-limit law meets its targets with the controller in the firmware (QEMU), not only in SIL: a steady
//! setpoint and an unbalance step, each judged against the least constant current with the same max radius (a
//! host-side fixed-current sweep of the same plant), and each compared command for command with the SIL run of the
//! same scenario.
//!
//! The operating points are not the listed ones (1100 rpm with 95 um; the x2 step at 1000 rpm with 110 um
//! is the listed step, at an earlier step time): the law is built for the physics, and the PIL run shows the
//! firmware does what the host does on any of them. Needs `qemu-system-arm` and the `thumbv7em-none-eabihf` target.

use controller_core::law::LawKind;
use host_sim::sil::cases::{Case, LawSpec, Prepared, Scenario};
use host_sim::sil::experiments::{fixed_current_sweep, judge_row};
use host_sim::sil::run::LoopRun;
use host_sim::sil::step::StepJudge;
use host_sim::sil::table::{row_of, SteadyWindow};
use pil::{qemu, transport};
use rotor::spec::RotorSpec;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn firmware() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repo root").to_path_buf();
    assert!(
        std::process::Command::new("qemu-system-arm").arg("--version").output().is_ok(),
        "qemu-system-arm is missing: `apt-get install qemu-system-arm` (cargo xtask test does this)"
    );
    qemu::build_firmware(&root, "qemu-an386", &[], None).expect("firmware build")
}

fn limit_scenario(rpm: f64, limit_um: f64, duration_s: f64) -> Scenario {
    let mut scn = transport::compare_scenario(RotorSpec::default(), rpm, duration_s, 7, 0.5).expect("scenario");
    scn.gains.limit_r_set_m = (limit_um * 1e-6) as f32;
    scn.gains.validate().expect("limit gains");
    scn
}

/// The limit law closed loop in the firmware and in process, from the same settled plant.
fn pil_and_sil(scn: &Scenario, prep: &Prepared, tag: &str) -> (LoopRun, LoopRun) {
    let elf = firmware();
    let log = std::env::temp_dir().join(format!("pil-targets-{}-{tag}.defmt", std::process::id()));
    let link = qemu::QemuLink::spawn(&elf, &log).expect("QEMU starts");
    let pil = transport::run_pil(scn, prep, LawKind::Limit, link, Duration::from_secs(5)).expect("PIL run").run;
    let sil = scn.run_case(prep, &Case::new("limit", LawSpec::Core(LawKind::Limit))).expect("SIL run");
    assert_eq!(pil.trace.command_a, sil.trace.command_a, "{tag}: PIL commands equal SIL's");
    (pil, sil)
}

#[test]
fn limit_law_in_the_firmware_holds_a_steady_setpoint_at_the_fixed_current_power() {
    let (rpm, r_set_um) = (1100.0, 95.0);
    let scn = limit_scenario(rpm, r_set_um, 1.5);
    let prep = scn.prepare().expect("settled plant");
    let end = prep.plant.time_s() + scn.settings.duration_s;
    let window = SteadyWindow::last_revolutions(end, scn.profile.speed_rad_s(end), 10.0);
    let (pil, _) = pil_and_sil(&scn, &prep, "steady");
    let sweep = fixed_current_sweep(&scn, &prep, &window, false).expect("fixed-current sweep");
    let mut row = row_of("limit", &pil, &window, scn.settings.actuator.coil_resistance_ohm).expect("PIL row");
    judge_row(&mut row, &pil, &window, &sweep, &scn);
    let fixed = row.vs_fixed_current.expect("a fixed current gives the same radius");
    let bounds = row.current_at_bounds_pct.expect("bounds share");
    eprintln!(
        "PIL limit at {rpm} rpm, r_set {r_set_um} um: r_max {:.2} um, {:.3} W; fixed {:.3} A {:.3} W; at 0 A {:.2} %, at I_max {:.2} %",
        row.radius_um.max, row.coil_power_w, fixed.current_a, fixed.power_w, bounds.zero, bounds.max
    );
    assert!((row.radius_um.max - r_set_um).abs() <= 3.0, "max radius {} um vs setpoint {r_set_um}", row.radius_um.max);
    assert!(
        row.coil_power_w <= 1.03 * fixed.power_w,
        "power {} W vs the fixed current's {} W",
        row.coil_power_w,
        fixed.power_w
    );
    assert!(bounds.zero < 1.0 && bounds.max < 1.0, "periods at the current bounds: {bounds:?}");
    assert_eq!(row.frames.rejected, 0);
    assert_eq!(row.law_off_pct, Some(0.0), "the law drives through the whole window");
}

#[test]
fn limit_law_in_the_firmware_rides_an_unbalance_step() {
    let (rpm, limit_um, factor, at_s) = (1000.0, 110.0, 2.0, 1.5);
    let scn = limit_scenario(rpm, limit_um, 2.5);
    let prep = scn.prepare().expect("settled plant");
    let judge = StepJudge::new(&scn, &prep, factor, at_s, 10.0, false).expect("step judge");
    let stepped = judge.stepped(&scn);
    let (pil, _) = pil_and_sil(&stepped, &prep, "step");
    let row = judge.row("limit", &pil, &stepped).expect("step row");
    let ratio =
        |r: &host_sim::sil::table::CompareRow| r.coil_power_w / r.vs_fixed_current.expect("fixed match").power_w;
    eprintln!(
        "PIL limit, unbalance x{factor} at {rpm} rpm, limit {limit_um} um: before {:.2} um ({:.3}x), peak {:.2} um, \
         after {:.2} um ({:.3}x), settling {:?} s",
        row.before.radius_um.max,
        ratio(&row.before),
        row.peak_after_um,
        row.after.radius_um.max,
        ratio(&row.after),
        row.settling_s
    );
    // the step doubles the uncontrolled orbit (to ~2 x 124 um): the law must answer within the same revolution
    assert!(row.peak_after_um <= 160.0, "peak after the step {} um", row.peak_after_um);
    assert!(row.settling_s.is_some_and(|t| t <= 0.5), "settling {:?} s", row.settling_s);
    assert!(ratio(&row.before) <= 1.05 && ratio(&row.after) <= 1.05, "power against the fixed current");
    for r in [&row.before, &row.after] {
        assert!((r.radius_um.max - limit_um).abs() <= 3.0, "steady radius {} um vs limit {limit_um}", r.radius_um.max);
    }
}
