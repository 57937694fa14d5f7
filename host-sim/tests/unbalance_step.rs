//! The limit law through an unbalance step in the SIL loop on the default rotor: the peak after the step stays
//! bounded, the envelope settles within half a second, and before and after the step the law spends no more than
//! the fixed current of the same radius (the SIL's own constant-current frontiers of the plant before and after).

use controller_core::law::LawGains;
use host_sim::sil::cases::Scenario;
use rotor::spec::RotorSpec;

fn step_case(rpm: f64, limit_um: f64, factor: f64) -> host_sim::sil::step::StepRow {
    let spec = RotorSpec::default();
    let gains = LawGains { limit_r_set_m: (limit_um * 1e-6) as f32, ..spec.controller.gains };
    let scn = Scenario { gains, full_modes: None, ..Scenario::constant_speed(spec, rpm, 5.0, 7, 0.5).unwrap() };
    let res = host_sim::sil::step::step(&scn, factor, 2.5, 10.0, Some(&["limit".to_string()]), false).unwrap();
    res.rows.into_iter().find(|r| r.law == "limit").unwrap()
}

#[test]
fn the_limit_law_rides_an_unbalance_step_at_the_frontier_power() {
    for (rpm, limit_um, factor, peak_max_um) in [(1000.0, 110.0, 2.0, 160.0), (1180.0, 130.0, 1.5, 1.25 * 130.0)] {
        let r = step_case(rpm, limit_um, factor);
        let case = format!("{rpm} rpm, x{factor}, limit {limit_um} um");
        for (when, row) in [("before", &r.before), ("after", &r.after)] {
            assert!((row.radius_um.max - limit_um).abs() <= 3.0, "{case}: {when} {} um", row.radius_um.max);
            let fixed = row.vs_fixed_current.expect("a fixed current reaches the radius");
            assert!(
                row.coil_power_w <= 1.05 * fixed.power_w + 1e-3,
                "{case}: {when} {} W vs {} W",
                row.coil_power_w,
                fixed.power_w
            );
        }
        assert!(r.peak_after_um <= peak_max_um, "{case}: peak {} um", r.peak_after_um);
        assert!(r.settling_s.is_some_and(|s| s <= 0.5), "{case}: settling {:?} s", r.settling_s);
        eprintln!("{case}: peak {:.2} um, settling {:?} s", r.peak_after_um, r.settling_s);
    }
}
