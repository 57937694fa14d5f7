//! The plant's step (increment form, banded twisted LU, Newton on the few nonlinear DOFs through precomputed rows of
//! `K_eff^-1`) against the textbook Newmark step written out independently: dense matrices, the total form
//! `K_eff u1 = M (a0 u0 + a2 v0 + acc0) + D (a1 u0 + v0) + f(t1, u1, v1)` with the previous acceleration, and a
//! Newton iteration on every DOF with a dense LU of the whole Jacobian, iterated to round-off. Both start each step
//! from the plant's own state, so the comparison is per step and does not depend on how errors would grow over a long
//! run. The two agree to a few 1e-10 of the largest displacement and velocity, which is what two LU solves of
//! `K_eff` differ by (its conditioning times the round-off, measured 3.3e-10 .. 8.7e-10). The bound, 1e-8, leaves a
//! margin of ten over that round-off for other CPUs and libm versions and is still far below any modelling
//! difference (a wrong sign or a missing term moves the step by 1e-3 or more).

use nalgebra::DVector;

/// Largest difference of displacement and velocity per step, relative to their largest values.
const TOLERANCE: f64 = 1e-8;
use rotor::fe::{dof, Dof};
use rotor::integrate::{Plant, PlantOptions, SpeedProfile};
use rotor::spec::RotorSpec;

const DT_S: f64 = 1e-4;

/// One reference step from the plant's present state at viscosity `mu`; returns `(u1, v1)`.
fn dense_newton_step(p: &Plant, mu: f64) -> (DVector<f64>, DVector<f64>) {
    let fe = p.model();
    let n = fe.ndof;
    let d = fe.dense();
    let (a0, a1, a2) = (4.0 / (DT_S * DT_S), 2.0 / DT_S, 4.0 / DT_S);
    let t1 = p.time_s() + DT_S;
    let prof = p.profile();
    let omega1 = prof.speed_rad_s(t1);
    let damping = &d.c + &d.g * omega1;
    let keff = &d.k + &d.m * a0 + &damping * a1;
    let u0 = DVector::from_column_slice(p.displacements_m());
    let v0 = DVector::from_column_slice(p.velocities_m_s());
    let acc0 = DVector::from_iterator(n, (0..n).map(|i| p.acceleration(i).unwrap()));
    let forces = p.forces();
    let mut known = &d.m * (&u0 * a0 + &v0 * a2 + &acc0) + &damping * (&u0 * a1 + &v0);
    let fu = forces.unbalance.force_n(prof.angle_rad(t1), omega1, prof.accel_rad_s2(t1));
    let ub = [dof(forces.unbalance.node, Dof::Ux), dof(forces.unbalance.node, Dof::Uy)];
    known[ub[0]] += fu[0];
    known[ub[1]] += fu[1];
    // Newton on the increment `du = u1 - u0`, its right-hand side `known - K_eff u0` formed once: iterating on u1
    // itself would lose the digits of the small increment to `K_eff u1 - known`, two large nearly equal vectors.
    let known_inc = &known - &keff * &u0;
    let mut du = &v0 * DT_S;
    for _ in 0..60 {
        let u1 = &u0 + &du;
        let v1 = &du * a1 - &v0;
        // residual and Jacobian of K_eff du - known_inc - f_nl(u1, v1); the damper's position derivative is left
        // out of the Jacobian (the fixed point, iterated to round-off, does not depend on it)
        let mut r = &keff * &du - &known_inc;
        let mut jac = keff.clone();
        for f in &forces.foundations {
            let xy = [dof(f.node, Dof::Ux), dof(f.node, Dof::Uy)];
            let q = [u1[xy[0]], u1[xy[1]]];
            let (force, stiff) = (f.force_n(q), f.stiffness_n_m(q));
            for k in 0..2 {
                r[xy[k]] -= force[k];
                jac[(xy[k], xy[k])] -= stiff[k];
            }
        }
        if let Some(dm) = &forces.damper {
            let xy = [dof(dm.node, Dof::Ux), dof(dm.node, Dof::Uy)];
            let ev = dm.eval(mu, [u1[xy[0]], u1[xy[1]]], [v1[xy[0]], v1[xy[1]]]).unwrap();
            for i in 0..2 {
                r[xy[i]] -= ev.force_n[i];
                for j in 0..2 {
                    jac[(xy[i], xy[j])] -= a1 * ev.dforce_dvel_ns_m[i][j];
                }
            }
        }
        let step = jac.lu().solve(&(-r)).expect("nonsingular Jacobian");
        du += &step;
        if step.amax() <= 1e-15 * du.amax() {
            break;
        }
    }
    (&u0 + &du, &du * a1 - &v0)
}

/// Largest difference over `steps` steps, relative to the largest displacement and velocity.
fn worst_step_error(mut p: Plant, mu: f64, steps: usize) -> f64 {
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        let (u_ref, v_ref) = dense_newton_step(&p, mu);
        p.advance(DT_S, mu).unwrap();
        let rel = |got: &[f64], want: &DVector<f64>| {
            let scale = want.amax();
            assert!(scale > 0.0);
            got.iter().zip(want.iter()).map(|(g, w)| (g - w).abs()).fold(0.0, f64::max) / scale
        };
        worst = worst.max(rel(p.displacements_m(), &u_ref)).max(rel(p.velocities_m_s(), &v_ref));
    }
    worst
}

fn settled_plant(spec: &RotorSpec, profile: SpeedProfile, opts: PlantOptions, mu: f64) -> Plant {
    let mut p = Plant::with_options(spec, profile, opts).unwrap();
    p.start_from_linear_steady_state(mu).unwrap();
    // off the linear state, onto the nonlinear orbit: the damper force and the foundations matter in every step
    for _ in 0..300 {
        p.advance(DT_S, mu).unwrap();
    }
    p
}

#[test]
fn default_rig_step_equals_the_dense_newton_step() {
    let spec = RotorSpec::default();
    let mu = 0.061;
    let p = settled_plant(&spec, SpeedProfile::constant_rpm(1000.0).unwrap(), PlantOptions::default(), mu);
    assert!(p.sfd_force_n()[0].hypot(p.sfd_force_n()[1]) > 0.01, "the damper acts");
    let worst = worst_step_error(p, mu, 25);
    eprintln!("default rig, 1000 rpm: worst step difference {worst:e}");
    assert!(worst < TOLERANCE, "{worst:e}");
}

#[test]
fn two_disc_rig_on_soft_bearings_step_equals_the_dense_newton_step() {
    // element lists: two discs, two bearings of their own stiffness, a larger unbalance, at 1500 rpm and a high
    // viscosity, so the damper runs at a larger eccentricity than on the default rig
    let disc = |node: usize, d: f64| {
        format!("[[discs]]\nnode = {node}\nouter_diameter_m = {d}\nthickness_m = 0.015\ndensity_kg_m3 = 7800.0\n")
    };
    let bearing = |node: usize, k: f64| {
        format!(
            "[[bearings]]\nnode = {node}\nkx_n_m = {k:e}\nky_n_m = {:e}\ncx_ns_m = 300.0\ncy_ns_m = 400.0\n",
            1.3 * k
        )
    };
    let text = format!(
        "{}{}{}{}[unbalance]\nnode = 30\nmass_radius_kg_m = 4.0e-4\n",
        disc(30, 0.12),
        disc(60, 0.09),
        bearing(6, 8.0e6),
        bearing(72, 1.2e7)
    );
    let spec = RotorSpec::from_toml_overrides(&text).unwrap();
    assert_eq!(spec.discs.len(), 2);
    let mu = 0.4;
    let p = settled_plant(&spec, SpeedProfile::constant_rpm(1500.0).unwrap(), PlantOptions::default(), mu);
    assert!(p.damper_eccentricity() > 0.05, "eccentricity {}", p.damper_eccentricity());
    let worst = worst_step_error(p, mu, 25);
    eprintln!("two-disc rig, 1500 rpm: worst step difference {worst:e}");
    assert!(worst < TOLERANCE, "{worst:e}");
}

#[test]
fn run_up_step_equals_the_dense_newton_step() {
    // a fast ramp refactorised on every step: the gyroscopic matrix of each step is the one at its end, and the
    // unbalance carries its tangential inertia term
    let spec = RotorSpec::default();
    let mu = 0.2;
    let opts = PlantOptions { refactor_tol_rad_s: 0.0, ..PlantOptions::default() };
    let p = settled_plant(&spec, SpeedProfile::ramp_rpm(900.0, 1500.0, 0.5).unwrap(), opts, mu);
    let worst = worst_step_error(p, mu, 25);
    eprintln!("run-up 900 -> 1500 rpm in 0.5 s: worst step difference {worst:e}");
    assert!(worst < TOLERANCE, "{worst:e}");
}
