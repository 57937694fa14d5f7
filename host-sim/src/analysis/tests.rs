//! Tests of the linear analyses against closed forms and physical balances.

use super::*;
use crate::fe::{BeamElement, BearingElement, DiscElement};
use crate::spec::rpm_to_rad_s;

fn default_rotor(mu: Option<f64>) -> LinearRotor {
    LinearRotor::new(&RotorSpec::default(), mu).unwrap()
}

/// Thick pinned-pinned spinning shaft (penalty supports) with rotary inertia and gyroscopics.
fn spinning_pinned_beam(c_mid_ns_m: f64) -> (LinearRotor, f64, f64, f64) {
    let (d, l, n, rho, e) = (0.05, 0.3, 40usize, 7800.0, 2.0e11);
    let els: Vec<BeamElement> = (1..=n)
        .map(|node| BeamElement {
            node,
            length_m: l / n as f64,
            diameter_m: d,
            density_kg_m3: rho,
            youngs_modulus_pa: e,
            rotary_inertia: true,
            gyroscopic: true,
        })
        .collect();
    let pen = 1.0e14;
    let b = |node| BearingElement { node, kx_n_m: pen, ky_n_m: pen, cx_ns_m: 0.0, cy_ns_m: 0.0 };
    let model = FeModel::from_elements(els, Vec::<DiscElement>::new(), vec![b(1), b(n + 1)]).unwrap();
    let rotor = LinearRotor::from_model(model, n / 2 + 1, c_mid_ns_m, n / 2 + 1, (n / 2 + 1, 0.0, 0.0)).unwrap();
    let a = std::f64::consts::PI * d * d / 4.0;
    let i = std::f64::consts::PI * d.powi(4) / 64.0;
    (rotor, rho * a, rho * i, e * i)
}

#[test]
fn spinning_rayleigh_beam_forward_and_backward_match_closed_form() {
    // (rho A + rho I k^2) w^2 -/+ 2 rho I k^2 Omega w - EI k^4 = 0 (forward: minus)
    let (rotor, ra, ri, ei) = spinning_pinned_beam(0.0);
    let omega = rpm_to_rad_s(30_000.0);
    let res = rotor.damped_modes(omega, 4).unwrap();
    let k = std::f64::consts::PI / 0.3;
    let (m, g, s) = (ra + ri * k * k, ri * k * k * omega, ei * k.powi(4));
    let wf = (g + (g * g + m * s).sqrt()) / m;
    let wb = (-g + (g * g + m * s).sqrt()) / m;
    let (b, f) = (&res.modes[0], &res.modes[1]);
    assert_eq!(b.whirl, Whirl::Backward);
    assert_eq!(f.whirl, Whirl::Forward);
    assert!(b.kappa < -0.999 && f.kappa > 0.999);
    let tw = 2.0 * std::f64::consts::PI;
    assert!((b.freq_hz * tw - wb).abs() < 2e-5 * wb, "backward {} vs {}", b.freq_hz * tw, wb);
    assert!((f.freq_hz * tw - wf).abs() < 2e-5 * wf, "forward {} vs {}", f.freq_hz * tw, wf);
    // the split is far above the discretisation error, so the test sees the gyroscopic matrix
    assert!((wf - wb) / wb > 1e-2);
    assert!(b.damping_ratio.abs() < 1e-9 && f.damping_ratio.abs() < 1e-9);
}

#[test]
fn light_point_damper_matches_first_order_perturbation() {
    // zeta_k = c phi_k(node)^2 / (2 w_k) for a mass-normalised undamped mode (non-degenerate planes: x and y
    // modes are degenerate but the damper is isotropic, so each plane's mode gets the same damping)
    let c = 5.0;
    let (rotor, ..) = spinning_pinned_beam(c);
    let res = rotor.damped_modes(0.0, 2).unwrap();
    let mid = dof(21, Dof::Ux);
    let phi_mid = rotor.phi.column(0)[mid].powi(2) + rotor.phi.column(0)[dof(21, Dof::Uy)].powi(2);
    let w = rotor.omega_rad_s[0];
    let want = c * phi_mid / (2.0 * w);
    for m in &res.modes {
        assert!((m.damping_ratio - want).abs() < 1e-3 * want, "{} vs {want}", m.damping_ratio);
    }
}

#[test]
fn default_rotor_frequencies_whirl_and_passivity() {
    let rotor = default_rotor(None);
    let rest = rotor.damped_modes_rpm(0.0, 12).unwrap();
    assert_eq!(rest.modes.len(), 12);
    assert!(rest.modes.windows(2).all(|w| w[0].freq_hz <= w[1].freq_hz));
    assert!(rest.modes.iter().all(|m| m.whirl == Whirl::Planar), "no gyroscopic coupling at rest");
    // first bending pair near the 1290 rpm critical of the rotor notes
    assert!((20.5..22.0).contains(&rest.modes[0].freq_hz), "{}", rest.modes[0].freq_hz);
    let run = rotor.damped_modes_rpm(1000.0, 12).unwrap();
    let (b, f) = (&run.modes[0], &run.modes[1]);
    assert_eq!((b.whirl, f.whirl), (Whirl::Backward, Whirl::Forward));
    let split = (f.freq_hz - b.freq_hz) / b.freq_hz;
    assert!((0.002..0.004).contains(&split), "gyroscopic split {split}");
    // the disc (node 48) region whirls most in the first pair; the whirl is read near midspan
    assert!((35..=50).contains(&b.ref_node));
    // passive rotor without internal damping: no mode may be unstable, at any speed
    for rpm in [0.0, 1000.0, 6000.0] {
        let r = rotor.damped_modes_rpm(rpm, 24).unwrap();
        for m in &r.modes {
            assert!(m.damping_ratio > -1e-9, "{rpm} rpm mode {}: {}", m.index, m.damping_ratio);
            assert!(m.residual < 1e-8, "{rpm} rpm mode {}: residual {}", m.index, m.residual);
        }
    }
}

#[test]
fn damped_modes_without_damping_equal_undamped_frequencies() {
    let spec = RotorSpec::from_toml_overrides("[bearings]\ncx_ns_m = 0.0\ncy_ns_m = 0.0\n").unwrap();
    let rotor = LinearRotor::new(&spec, None).unwrap();
    let r = rotor.damped_modes(0.0, 10).unwrap();
    for (m, w) in r.modes.iter().zip(rotor.omega_rad_s.iter()) {
        let f = w / (2.0 * std::f64::consts::PI);
        // the dense symmetric eigen-solve of the transformed K (condition ~1e9) limits the agreement
        assert!((m.freq_hz - f).abs() < 1e-7 * f, "{} vs {f}", m.freq_hz);
        assert!(m.damping_ratio.abs() < 1e-10);
    }
}

#[test]
fn critical_speeds_are_roots_of_the_1x_condition() {
    let rotor = default_rotor(None);
    let c = rotor.critical_speeds(2000.0, 5).unwrap();
    assert_eq!(c.critical_speeds_rpm.len(), 2, "{c:?}");
    let first = c.first_forward().unwrap();
    assert!((1250.0..1330.0).contains(&first.rpm), "{}", first.rpm);
    assert_eq!(c.critical_speeds_rpm[0].whirl, Whirl::Backward);
    for cs in &c.critical_speeds_rpm {
        assert!((cs.freq_hz * 60.0 - cs.rpm).abs() < 1e-6 * cs.rpm);
        let m = rotor.damped_modes_rpm(cs.rpm, 2).unwrap();
        let f = m.modes[cs.mode - 1].freq_hz;
        assert!((f * 60.0 - cs.rpm).abs() < 1e-6 * cs.rpm, "mode {} at {} rpm: {} Hz", cs.mode, cs.rpm, f);
        assert_eq!(m.modes[cs.mode - 1].whirl, cs.whirl);
    }
    // a finer grid finds the same roots
    let fine = rotor.critical_speeds(2000.0, 9).unwrap();
    for (a, b) in c.critical_speeds_rpm.iter().zip(&fine.critical_speeds_rpm) {
        assert!((a.rpm - b.rpm).abs() < 1e-6 * a.rpm);
    }
}

#[test]
fn unbalance_response_matches_dense_solve_and_power_balance() {
    let spec = RotorSpec::default();
    let model = FeModel::assemble(&spec).unwrap();
    let w = rpm_to_rad_s(1000.0);
    let q = unbalance_response(&model, &spec, w).unwrap();
    let d = model.dense();
    let i = C64::new(0.0, 1.0);
    let z = d.k.map(|v| C64::new(v, 0.0)) - d.m.map(|v| C64::new(v * w * w, 0.0))
        + (d.c.map(|v| C64::new(v, 0.0)) + d.g.map(|v| C64::new(v * w, 0.0))) * (i * w);
    let f = unbalance::unbalance_force(model.ndof, 48, 1e-4, 0.0, w);
    assert!((&z * &q - &f).norm() < 1e-9 * f.norm());
    // mean power of the unbalance force = mean dissipation in C (G is skew and does no work)
    let v = &q * (i * w);
    let p_in = 0.5 * f.dotc(&v).re;
    let cv = d.c.map(|x| C64::new(x, 0.0)) * &v;
    let p_out = 0.5 * v.dotc(&cv).re;
    assert!(p_in > 0.0 && (p_in - p_out).abs() < 1e-6 * p_in, "{p_in} vs {p_out}");
    // below the first critical the disc orbit is forward and in phase with the unbalance
    let disc = unbalance::NodeOrbit::from_response(&q, 48);
    assert!(disc.forward && disc.x.re > 0.0);
    assert!(disc.minor_m > 0.9 * disc.major_m, "nearly circular: {disc:?}");
}

#[test]
fn unbalance_peak_sits_at_the_forward_critical_and_the_damper_lowers_it() {
    let rotor = default_rotor(None);
    let crit = rotor.critical_speeds(2000.0, 5).unwrap().first_forward().unwrap().rpm;
    let speeds: Vec<f64> = (0..=400).map(|k| crit - 2.0 + 0.01 * k as f64).collect();
    let sweep = rotor.unbalance_sweep(&speeds).unwrap();
    let kmax = (0..speeds.len()).max_by(|&a, &b| sweep.disc[a].major_m.total_cmp(&sweep.disc[b].major_m)).unwrap();
    assert!((speeds[kmax] - crit).abs() < 0.05, "peak at {} rpm, critical {crit}", speeds[kmax]);
    let damped = default_rotor(Some(0.061));
    assert!((damped.damper_c_ns_m - 17.857516359758787).abs() < 1e-9);
    let q0 = rotor.unbalance_response(rpm_to_rad_s(crit)).unwrap();
    let q1 = damped.unbalance_response(rpm_to_rad_s(crit)).unwrap();
    let (a0, a1) = (unbalance::NodeOrbit::from_response(&q0, 48), unbalance::NodeOrbit::from_response(&q1, 48));
    assert!(a1.major_m < 0.1 * a0.major_m, "{} vs {}", a1.major_m, a0.major_m);
    let m = damped.damped_modes_rpm(1000.0, 2).unwrap();
    assert!(m.modes[0].damping_ratio > 1e-3);
}

#[test]
fn results_write_their_files_and_reject_bad_arguments() {
    let rotor = default_rotor(None);
    let dir = std::env::temp_dir().join(format!("host-sim-analysis-{}", std::process::id()));
    rotor.damped_modes_rpm(1000.0, 6).unwrap().write_all(&dir).unwrap();
    let camp = rotor.campbell(&campbell::speed_grid_rpm(2000.0, 3), 4).unwrap();
    camp.write_all(&dir).unwrap();
    rotor.unbalance_sweep(&[500.0, 1000.0]).unwrap().write_all(&dir).unwrap();
    for f in ["modes.json", "modes.csv", "mode_shapes.png", "campbell.csv", "campbell.png", "unbalance.png"] {
        assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 100, "{f}");
    }
    let csv = std::fs::read_to_string(dir.join("campbell.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 4);
    assert!(matches!(rotor.damped_modes_rpm(-1.0, 4), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.damped_modes_rpm(f64::NAN, 4), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.damped_modes_rpm(100.0, 0), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.campbell(&[100.0, 50.0], 4), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.critical_speeds(0.0, 5), Err(LinearError::Argument { .. })));
    assert!(matches!(LinearRotor::new(&RotorSpec::default(), Some(-1.0)), Err(LinearError::Argument { .. })));
    assert!(rotor.unbalance_response(-3.0).is_err());
}
