//! The speed-scheduled laws in the SIL loop on the default rotor, against independent truth: the schedule the
//! design step computed from the full FE model must give, in the closed loop with sensors and actuator lags, a
//! steady orbit just under the design's limit at the power of the fixed-current frontier (the SIL's own fine
//! constant-current sweep), at every speed tried; with the limit as trim it holds the setpoint itself.

use host_sim::sil::cases::Scenario;
use host_sim::sil::experiments::{self, CompareResult};
use host_sim::sil::table::CompareRow;
use rotor::spec::RotorSpec;

fn compare(rpm: f64, laws: &[&str]) -> CompareResult {
    let spec = RotorSpec::default();
    let scn = Scenario::constant_speed(spec, rpm, 2.0, 5, 0.5).unwrap();
    let laws: Vec<String> = laws.iter().map(|s| s.to_string()).collect();
    experiments::compare(&scn, 10.0, Some(&laws), false).unwrap()
}

fn row<'a>(res: &'a CompareResult, law: &str) -> &'a CompareRow {
    res.rows.iter().find(|r| r.law == law).unwrap()
}

#[test]
fn the_schedule_keeps_the_orbit_just_under_the_limit_at_the_frontier_power() {
    let spec = RotorSpec::default();
    let r_set_um = spec.controller.gains.limit_r_set_m as f64 * 1e6;
    let design = host_sim::sil::design_for(&spec).unwrap();
    let sched = &design.summary.schedule;
    assert_eq!(sched.r_set_um.round(), r_set_um.round());
    // speeds between the table's knots as well as on them; all below the speed where I_max stops reaching it
    for rpm in [950.0, 1000.0, 1090.0, 1180.0] {
        let res = compare(rpm, &["schedule", "schedule-limit"]);
        let r = row(&res, "schedule");
        let fixed = r.vs_fixed_current.expect("a fixed current reaches the schedule's radius");
        assert!(r.radius_um.max <= r_set_um, "{rpm} rpm: {} um above the limit {r_set_um}", r.radius_um.max);
        assert!(
            r.radius_um.max >= 0.93 * r_set_um,
            "{rpm} rpm: {} um, far under the limit (current wasted)",
            r.radius_um.max
        );
        assert!(r.coil_power_w <= 1.03 * fixed.power_w, "{rpm} rpm: {} W vs fixed {} W", r.coil_power_w, fixed.power_w);
        // the trim takes the schedule's margin back: the setpoint within 3 um, at the frontier
        let t = row(&res, "schedule-limit");
        let tf = t.vs_fixed_current.unwrap();
        assert!((t.radius_um.max - r_set_um).abs() <= 3.0, "{rpm} rpm: schedule-limit {} um", t.radius_um.max);
        assert!(t.coil_power_w <= 1.03 * tf.power_w, "{rpm} rpm: {} W vs {} W", t.coil_power_w, tf.power_w);
        assert!(t.coil_power_w <= r.coil_power_w * 1.001, "the trim must not cost more than the schedule alone");
    }
}
