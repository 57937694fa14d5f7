//! Cross-check: the controller core's f32 circular-orbit film force (`controller_core::damper`) against the host's
//! general f64 short-bearing pi-film force (`rotor::sfd`), which must agree for circular centred whirl.

use controller_core::damper::{self as core_sfd, SfdGeometry as CoreGeom};
use rotor::sfd::{self as host_sfd, SfdGeometry as HostGeom};

const R: f64 = 0.0455;
const L: f64 = 0.016;
const C: f64 = 0.001;

fn geoms() -> (CoreGeom, HostGeom) {
    (CoreGeom { radius_m: R as f32, length_m: L as f32, clearance_m: C as f32 }, HostGeom::new(R, L, C).unwrap())
}

#[test]
fn circular_whirl_force_matches_the_general_pi_film() {
    let (cg, hg) = geoms();
    let mut worst = 0.0f64;
    for &eps in &[0.01f64, 0.05, 0.1, 0.25, 0.5, 0.7, 0.85, 0.93] {
        for k in 0..16 {
            let phi = -3.0 + 0.4 * k as f64;
            for &omega in &[104.72f64, 20.0, -60.0, -104.72] {
                let e = eps * C;
                let pos = [e * phi.cos(), e * phi.sin()];
                let vel = [-e * omega * phi.sin(), e * omega * phi.cos()];
                let host = host_sfd::pi_film_force_n(&hg, 1.0, pos, vel).unwrap();
                let core = core_sfd::force_per_viscosity_xy(
                    &cg,
                    [pos[0] as f32, pos[1] as f32],
                    [vel[0] as f32, vel[1] as f32],
                );
                let scale = host[0].hypot(host[1]);
                let err = (core[0] as f64 - host[0]).hypot(core[1] as f64 - host[1]) / scale;
                worst = worst.max(err);
                assert!(err < 2e-5, "eps {eps} phi {phi} omega {omega}: core {core:?} host {host:?}");
            }
        }
    }
    println!("worst relative difference core (f32) vs host (f64): {worst:.2e}");
}

#[test]
fn signed_components_match_the_host_circular_form() {
    let (cg, hg) = geoms();
    for &eps in &[0.02f64, 0.3, 0.6, 0.9] {
        for &omega in &[104.72f64, -104.72] {
            let (hr, ht) = host_sfd::circular_force_rt_n(&hg, 1.0, eps, omega).unwrap();
            let (cr, ct) = core_sfd::radial_tangential_per_viscosity(&cg, eps as f32, omega as f32);
            assert!(((cr as f64) - hr).abs() <= 2e-4 * hr.abs().max(ht.abs()), "eps {eps} w {omega}: {cr} vs {hr}");
            assert!(((ct as f64) - ht).abs() <= 2e-4 * ht.abs(), "eps {eps} w {omega}: {ct} vs {ht}");
        }
    }
    // small-motion damping coefficient
    let c0_core = 0.061 * cg.c0_per_viscosity_m() as f64;
    assert!((c0_core - hg.centred_damping_ns_m(0.061)).abs() < 1e-4 * c0_core);
}
