//! Time-integration checks against independent truth: exact discrete energy conservation and balance of Newmark
//! average acceleration, the frequency-domain linear steady state, the nonlinear steady orbit, run-up bookkeeping.

use rotor::analysis::LinearRotor;
use rotor::fe::FeModel;
use rotor::forces::RotorForces;
use rotor::integrate::{DamperMode, Plant, PlantError, PlantOptions, SpeedProfile};
use rotor::spec::{rpm_to_rad_s, RotorSpec};

const DT: f64 = 1e-4;

fn radius(p: [f64; 2]) -> f64 {
    p[0].hypot(p[1])
}

/// A smooth, non-modal initial deflection and velocity of every DOF.
fn initial_shape(n: usize, amp: f64) -> (Vec<f64>, Vec<f64>) {
    let u = (0..n).map(|i| amp * ((i as f64) * 0.013).sin() * if i % 4 < 2 { 1.0 } else { 10.0 }).collect();
    let v =
        (0..n).map(|i| amp * 300.0 * ((i as f64) * 0.021 + 0.4).cos() * if i % 4 < 2 { 1.0 } else { 10.0 }).collect();
    (u, v)
}

fn opts(damper: DamperMode, foundation: bool, unbalance: bool) -> PlantOptions {
    PlantOptions { damper, foundation, unbalance, ..PlantOptions::default() }
}

#[test]
fn undamped_free_vibration_conserves_energy_with_gyroscopics() {
    // Bearings' damping off, no nonlinear or external forces; spin 1000 rpm so the gyroscopic terms are active.
    let spec = RotorSpec::from_toml_overrides("[bearings]\ncx_ns_m = 0.0\ncy_ns_m = 0.0\n").unwrap();
    let prof = SpeedProfile::constant_rpm(1000.0).unwrap();
    let mut p = Plant::with_options(&spec, prof, opts(DamperMode::Off, false, false)).unwrap();
    let (u, v) = initial_shape(p.model().ndof, 1e-5);
    p.set_state(&u, &v, 0.0).unwrap();
    let e0 = p.conservative_energy_j();
    let mut worst: f64 = 0.0;
    for _ in 0..5000 {
        p.advance(DT, 0.0).unwrap();
        worst = worst.max((p.conservative_energy_j() - e0).abs() / e0);
    }
    eprintln!("undamped energy drift over 5000 steps: {worst:e} relative");
    assert!(worst < 1e-9, "energy drift {worst:e}");
    // The motion is not trivial: the disc moved.
    assert!(radius(p.disc_xy_m()) > 1e-7);
}

#[test]
fn damped_nonlinear_free_vibration_obeys_the_discrete_energy_balance() {
    // Newmark average acceleration: E1 - E0 = dt/4 (v0 + v1)' (f0 + f1 - C (v0 + v1)) exactly, for any forces f.
    // Here f is the pi-film damper force, so this checks that the converged force is the one at the new state.
    let spec = RotorSpec::default();
    let prof = SpeedProfile::constant_rpm(1000.0).unwrap();
    let mut p = Plant::with_options(&spec, prof, opts(DamperMode::PiFilm, false, false)).unwrap();
    let n = p.model().ndof;
    let (u, v) = initial_shape(n, 3e-5);
    let mu = 0.3;
    p.set_state(&u, &v, mu).unwrap();
    let c = p.model().c.clone();
    let damper_dofs = [4 * 39, 4 * 39 + 1];
    let work = |p: &Plant| {
        let v = p.velocities_m_s().to_vec();
        let mut cv = vec![0.0; n];
        c.mul_add(1.0, &v, &mut cv);
        (v, cv, p.sfd_force_n())
    };
    let (mut worst, mut total_drop) = (0.0f64, 0.0);
    let e_start = p.conservative_energy_j();
    for _ in 0..3000 {
        let e0 = p.conservative_energy_j();
        let (v0, cv0, f0) = work(&p);
        p.advance(DT, mu).unwrap();
        let (v1, cv1, f1) = work(&p);
        let mut pred = 0.0;
        for i in 0..n {
            pred -= (v0[i] + v1[i]) * (cv0[i] + cv1[i]);
        }
        for k in 0..2 {
            pred += (v0[damper_dofs[k]] + v1[damper_dofs[k]]) * (f0[k] + f1[k]);
        }
        pred *= DT / 4.0;
        let de = p.conservative_energy_j() - e0;
        worst = worst.max((de - pred).abs() / e_start);
        total_drop += pred;
    }
    eprintln!(
        "discrete energy balance error per step (relative to E0): {worst:e}; energy dissipated {:.1} %",
        -100.0 * total_drop / e_start
    );
    assert!(worst < 1e-10, "energy balance error {worst:e}");
    assert!(total_drop < -0.01 * e_start, "damping must dissipate");
}

/// Disc displacement of the linear frequency-domain steady state at the plant's current spin angle.
fn steady_disc(p: &Plant, amp: &[nalgebra::Complex<f64>]) -> [f64; 2] {
    let rot = nalgebra::Complex::from_polar(1.0, p.spin_angle_rad());
    let d = 4 * 47;
    [(amp[d] * rot).re, (amp[d + 1] * rot).re]
}

#[test]
fn linear_unbalance_run_from_rest_reaches_the_frequency_domain_steady_state() {
    // Damper linearised to its centred damping, cubic foundation off: the time history must settle onto the
    // frequency-domain solution. Started from rest, the free transient decays with the bearing + damper damping.
    let spec = RotorSpec::default();
    let prof = SpeedProfile::constant_rpm(1000.0).unwrap();
    let mu = 0.061;
    let mut p = Plant::with_options(&spec, prof, opts(DamperMode::Linearised, false, true)).unwrap();
    // the truth: the linear analyses' rotor, assembled from the spec on its own, with the damper's c0
    let amp: Vec<_> = LinearRotor::new(&spec, Some(mu))
        .unwrap()
        .unbalance_response(rpm_to_rad_s(1000.0))
        .unwrap()
        .iter()
        .copied()
        .collect();
    let plant_amp = p.linear_unbalance_response(rpm_to_rad_s(1000.0), mu).unwrap();
    let diff = amp.iter().zip(&plant_amp).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    let peak = amp[4 * 47].norm().max(amp[4 * 47 + 1].norm());
    assert!(diff <= 1e-9 * peak, "plant's linear start state vs the analyses: {diff:e}");
    let mut worst_last: f64 = 0.0;
    let revs = 40;
    for rev in 0..revs {
        let mut worst: f64 = 0.0;
        for _ in 0..600 {
            p.advance(DT, mu).unwrap();
            let s = steady_disc(&p, &amp);
            let d = p.disc_xy_m();
            worst = worst.max((d[0] - s[0]).hypot(d[1] - s[1]) / peak);
        }
        if rev % 10 == 9 {
            eprintln!("rev {rev}: max |u - u_ss| / |U| = {worst:e}");
        }
        worst_last = worst;
    }
    eprintln!(
        "linear steady state: disc |U| = {:.4} um, time-domain error over the last rev {:.3e}",
        peak * 1e6,
        worst_last
    );
    assert!(worst_last < 5e-3, "time-domain vs frequency-domain: {worst_last:e}");
}

#[test]
fn linear_steady_state_is_preserved_by_the_integrator() {
    // Started on the frequency-domain solution, Newmark stays on it up to its small period error.
    let spec = RotorSpec::default();
    let prof = SpeedProfile::constant_rpm(1000.0).unwrap();
    let mu = 0.2;
    let mut p = Plant::with_options(&spec, prof, opts(DamperMode::Linearised, false, true)).unwrap();
    p.start_from_linear_steady_state(mu).unwrap();
    let amp = p.linear_unbalance_response(rpm_to_rad_s(1000.0), mu).unwrap();
    let peak = amp[4 * 47].norm().max(amp[4 * 47 + 1].norm());
    let mut worst: f64 = 0.0;
    for _ in 0..3000 {
        p.advance(DT, mu).unwrap();
        let s = steady_disc(&p, &amp);
        let d = p.disc_xy_m();
        worst = worst.max((d[0] - s[0]).hypot(d[1] - s[1]) / peak);
    }
    eprintln!("steady state preserved to {worst:e} of the amplitude over 5 rev");
    assert!(worst < 1e-3, "{worst:e}");
}

#[test]
fn nonlinear_orbit_at_1000_rpm_is_steady() {
    // The uncontrolled plant at mu_f: start on the linear steady state, let the nonlinear orbit settle, and check it
    // is periodic (same statistics in consecutive windows) and inside the clearance.
    let spec = RotorSpec::default();
    let mut p = Plant::new(&spec, SpeedProfile::constant_rpm(1000.0).unwrap()).unwrap();
    let mu = 0.061;
    p.start_from_linear_steady_state(mu).unwrap();
    let window = |p: &mut Plant| {
        let (mut rmin, mut rmax, mut rsum, mut emax) = (f64::MAX, 0.0f64, 0.0, 0.0f64);
        for _ in 0..5 * 600 {
            p.advance(DT, mu).unwrap();
            let r = radius(p.disc_xy_m());
            rmin = rmin.min(r);
            rmax = rmax.max(r);
            rsum += r;
            emax = emax.max(p.damper_eccentricity());
        }
        (rmin, rsum / 3000.0, rmax, emax)
    };
    for _ in 0..4 {
        window(&mut p);
    }
    let a = window(&mut p);
    let b = window(&mut p);
    eprintln!(
        "1000 rpm, mu 0.061: disc radius min {:.3} mean {:.3} max {:.3} um, damper eps max {:.4}",
        b.0 * 1e6,
        b.1 * 1e6,
        b.2 * 1e6,
        b.3
    );
    assert!((a.1 - b.1).abs() < 1e-4 * b.1, "not steady: {} vs {}", a.1, b.1);
    assert!(b.3 < 1.0);
    assert!(p.newton_iterations() <= 6);
}

#[test]
fn run_up_spin_angle_and_refactorisation() {
    let spec = RotorSpec::default();
    let prof = SpeedProfile::ramp_rpm(0.0, 1200.0, 0.5).unwrap();
    let mut p = Plant::new(&spec, prof.clone()).unwrap();
    let steps = 6000;
    for _ in 0..steps {
        p.advance(DT, 0.061).unwrap();
    }
    let w_end = rpm_to_rad_s(1200.0);
    // Angle: half the final speed times the ramp, then constant speed.
    let want = 0.5 * w_end * 0.5 + w_end * (p.time_s() - 0.5);
    assert!((p.spin_angle_rad() - want).abs() < 1e-9 * want);
    assert!((p.speed_rad_s() - w_end).abs() < 1e-12);
    // One factorisation per 0.1 rad/s of speed change (plus the first), none after the ramp.
    let expected = (w_end / 0.1).ceil() as u64;
    assert!(p.factorisations() >= expected / 2 && p.factorisations() <= expected + 2, "{}", p.factorisations());
    // Refactorising every step gives the same motion: the gyroscopic speed quantisation is negligible.
    let mut q =
        Plant::with_options(&spec, prof, PlantOptions { refactor_tol_rad_s: 0.0, ..PlantOptions::default() }).unwrap();
    for _ in 0..steps {
        q.advance(DT, 0.061).unwrap();
    }
    let (a, b) = (p.disc_xy_m(), q.disc_xy_m());
    let rel = (a[0] - b[0]).hypot(a[1] - b[1]) / radius(b);
    eprintln!("run-up: tol 0.1 rad/s vs every step: {rel:e} relative; {} factorisations", p.factorisations());
    assert!(rel < 1e-3, "{rel:e}");
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let spec = RotorSpec::default();
    let mut p = Plant::new(&spec, SpeedProfile::constant_rpm(1000.0).unwrap()).unwrap();
    assert!(matches!(p.advance(-1e-4, 0.1), Err(PlantError::Input { field: "dt_s", .. })));
    assert!(matches!(p.advance(1e-4, f64::NAN), Err(PlantError::Input { field: "viscosity_pa_s", .. })));
    assert!(SpeedProfile::piecewise_linear_rad_s(vec![(0.0, 1.0), (0.0, 2.0)]).is_err());
    assert!(SpeedProfile::constant_rpm(-5.0).is_err());
    let n = p.model().ndof;
    let mut u = vec![0.0; n];
    u[4 * 39] = 2e-3; // beyond the 1 mm clearance
    assert!(matches!(p.set_state(&u, &vec![0.0; n], 0.1), Err(PlantError::Damper { .. })));
    // The model and forces can be assembled separately and passed in.
    let model = FeModel::assemble(&spec).unwrap();
    let forces = RotorForces::from_spec(&spec).unwrap();
    assert!(Plant::from_model(model, forces, 999, SpeedProfile::constant_rpm(0.0).unwrap(), PlantOptions::default())
        .is_err());
}
