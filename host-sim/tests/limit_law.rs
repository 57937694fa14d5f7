//! The limit law in the SIL loop on the default rotor: it holds its setpoint at the fixed-current frontier, and at
//! setpoints it cannot or need not reach it parks at a current bound and says so.

use controller_core::law::LawGains;
use host_sim::sil::cases::Scenario;
use host_sim::sil::experiments::{self, CompareResult};
use host_sim::sil::table::CompareRow;
use rotor::spec::RotorSpec;

fn compare(rpm: f64, limit_um: f64) -> CompareResult {
    let spec = RotorSpec::default();
    let gains = LawGains { limit_r_set_m: (limit_um * 1e-6) as f32, ..LawGains::default() };
    let scn = Scenario { gains, ..Scenario::constant_speed(spec, rpm, 2.0, 3, 0.5).unwrap() };
    experiments::compare(&scn, 10.0, Some(&["limit".to_string()]), false).unwrap()
}

fn row<'a>(res: &'a CompareResult, law: &str) -> &'a CompareRow {
    res.rows.iter().find(|r| r.law == law).unwrap()
}

#[test]
fn holds_the_setpoint_at_the_power_of_the_fixed_current_of_the_same_radius() {
    let res = compare(1000.0, 85.0);
    let r = row(&res, "limit");
    let fixed = r.vs_fixed_current.expect("a fixed current reaches 85 um");
    let bounds = r.current_at_bounds_pct.unwrap();
    assert!((r.radius_um.max - 85.0).abs() <= 3.0, "{:?}", r.radius_um);
    assert!(r.coil_power_w <= 1.03 * fixed.power_w, "{} W vs fixed {} W", r.coil_power_w, fixed.power_w);
    assert!(bounds.zero < 1.0 && bounds.max < 1.0, "{bounds:?}");
    // the frontier itself is the sweep: the fixed current lies between the sweep points that bracket 85 um
    let s = &res.fixed_current_sweep;
    let k = s.iter().position(|p| p.radius_max_um <= 85.0).unwrap();
    assert!(s[k - 1].current_a <= fixed.current_a && fixed.current_a <= s[k].current_a, "{fixed:?} vs {s:?}");
    assert!(s.windows(2).all(|w| w[1].current_a - w[0].current_a <= 0.1 + 1e-9), "sweep coarser than 0.1 A");
    // the power is R I^2 of a nearly constant current: RMS and max within 2 %
    assert!(r.current_a.max <= 1.02 * r.current_a.rms, "{:?}", r.current_a);
    assert!(r.force_n.total_max > r.force_n.bearing_max && r.force_n.damper_max > 0.0, "{:?}", r.force_n);
}

#[test]
fn unreachable_setpoints_park_at_a_current_bound_and_the_table_says_so() {
    // below what I_max gives (passive-max 50 um at 1000 rpm): saturated, the orbit of I_max
    let res = compare(1000.0, 35.0);
    let (r, max) = (row(&res, "limit"), row(&res, "passive-max"));
    assert!(r.current_at_bounds_pct.unwrap().max > 99.0, "{:?}", r.current_at_bounds_pct);
    assert!((r.radius_um.max - max.radius_um.max).abs() < 0.5);
    assert!(res.table().contains("below what I_max reaches"), "{}", res.table());
    // above the uncontrolled orbit (124 um): no current, the 0 A orbit
    let res = compare(1000.0, 200.0);
    let (r, none) = (row(&res, "limit"), row(&res, "none"));
    assert!(r.current_at_bounds_pct.unwrap().zero > 99.0, "{:?}", r.current_at_bounds_pct);
    assert!((r.radius_um.max - none.radius_um.max).abs() < 0.5);
    assert!(r.coil_power_w < 1e-3);
    assert!(res.table().contains("above the 0 A orbit"), "{}", res.table());
}
