//! The rotor's nonlinear and external forces, each written once: cubic foundation, unbalance, MRSFD.
//!
//! All of them act on the translational DOFs `[u_x, u_y]` of a single node, which is what lets the integrator solve
//! them on a handful of DOFs per step. Sign conventions follow the errata: the foundation is restoring
//! (`-knb u^3`), the unbalance rotates with the spin (+z, x -> y), and the damper force is the pi-film force of
//! [`crate::sfd`] on the journal.

use crate::fe::{dof, Dof};
use crate::sfd::{pi_film_eval, pi_film_position_jacobian, PiFilmEval, SfdError, SfdGeometry};
use crate::spec::{RotorSpec, SpecError};

/// Cubic (hardening, restoring) foundation spring in parallel with a linear bearing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicFoundation {
    /// 1-based node.
    pub node: usize,
    pub knb_x_n_m3: f64,
    pub knb_y_n_m3: f64,
}

impl CubicFoundation {
    /// `[-knb_x u_x^3, -knb_y u_y^3]` (N).
    pub fn force_n(&self, u_m: [f64; 2]) -> [f64; 2] {
        [-self.knb_x_n_m3 * u_m[0].powi(3), -self.knb_y_n_m3 * u_m[1].powi(3)]
    }

    /// Diagonal of `dF/du` (N/m); the two directions are uncoupled.
    pub fn stiffness_n_m(&self, u_m: [f64; 2]) -> [f64; 2] {
        [-3.0 * self.knb_x_n_m3 * u_m[0] * u_m[0], -3.0 * self.knb_y_n_m3 * u_m[1] * u_m[1]]
    }
}

/// Rotating unbalance at a node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unbalance {
    /// 1-based node.
    pub node: usize,
    pub mass_radius_kg_m: f64,
    pub phase_rad: f64,
}

impl Unbalance {
    /// Force of the unbalance mass on the shaft, `m r (Omega^2 [cos phi, sin phi] + Omega' [-sin phi, cos phi])` with
    /// `phi = spin angle + phase`. The angular-acceleration term is the tangential inertia of the unbalance mass
    /// during a run-up; it vanishes at constant speed, where the force is the usual `m r Omega^2 [cos, sin]`.
    pub fn force_n(&self, spin_angle_rad: f64, speed_rad_s: f64, accel_rad_s2: f64) -> [f64; 2] {
        let (s, c) = (spin_angle_rad + self.phase_rad).sin_cos();
        let (w2, al) = (speed_rad_s * speed_rad_s, accel_rad_s2);
        [self.mass_radius_kg_m * (w2 * c - al * s), self.mass_radius_kg_m * (w2 * s + al * c)]
    }
}

/// The MRSFD at its node: the short-bearing pi-film force with the viscosity as an input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Damper {
    /// 1-based node.
    pub node: usize,
    pub geometry: SfdGeometry,
}

impl Damper {
    /// Force and exact velocity Jacobian at journal position and velocity (fixed frame).
    pub fn eval(&self, mu_pa_s: f64, pos_m: [f64; 2], vel_m_s: [f64; 2]) -> Result<PiFilmEval, SfdError> {
        pi_film_eval(&self.geometry, mu_pa_s, pos_m, vel_m_s)
    }

    /// Position Jacobian `dF/dx` (N/m) at the state `ev` was evaluated at (with velocity `vel_m_s`); `None` at the
    /// centre.
    pub fn position_jacobian(&self, mu_pa_s: f64, vel_m_s: [f64; 2], ev: &PiFilmEval) -> Option<[[f64; 2]; 2]> {
        pi_film_position_jacobian(&self.geometry, mu_pa_s, vel_m_s, ev)
    }

    /// Eccentricity ratio `e / c` at a journal position.
    pub fn eccentricity(&self, pos_m: [f64; 2]) -> f64 {
        pos_m[0].hypot(pos_m[1]) / self.geometry.clearance_m
    }
}

/// Every force on the rotor that is not in the linear matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct RotorForces {
    pub foundations: Vec<CubicFoundation>,
    pub unbalance: Unbalance,
    /// `None` runs the rotor without the damper (its journal free).
    pub damper: Option<Damper>,
}

impl RotorForces {
    /// The forces of a spec (validated here).
    pub fn from_spec(spec: &RotorSpec) -> Result<Self, SpecError> {
        spec.validate()?;
        let f = &spec.foundation;
        let s = &spec.sfd;
        let geometry = SfdGeometry::new(s.radius_m, s.length_m, s.clearance_m).map_err(|e| SpecError::Invalid {
            field: "sfd".into(),
            value: e.to_string(),
            expected: "a valid land".into(),
        })?;
        Ok(RotorForces {
            foundations: f
                .nodes
                .iter()
                .map(|&node| CubicFoundation { node, knb_x_n_m3: f.knb_x_n_m3, knb_y_n_m3: f.knb_y_n_m3 })
                .collect(),
            unbalance: Unbalance {
                node: spec.unbalance.node,
                mass_radius_kg_m: spec.unbalance.mass_radius_kg_m,
                phase_rad: spec.unbalance.phase_rad,
            },
            damper: Some(Damper { node: s.node, geometry }),
        })
    }
}

/// Global `[u_x, u_y]` DOF indices of a 1-based node.
pub fn xy_dofs(node_1based: usize) -> [usize; 2] {
    [dof(node_1based, Dof::Ux), dof(node_1based, Dof::Uy)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foundation_is_restoring_and_its_stiffness_is_the_derivative() {
        let f = CubicFoundation { node: 6, knb_x_n_m3: 3e7, knb_y_n_m3: 5e7 };
        for u in [[1e-4, -2e-4], [-3e-5, 7e-6]] {
            let fo = f.force_n(u);
            assert!(fo[0] * u[0] < 0.0 && fo[1] * u[1] < 0.0);
            let k = f.stiffness_n_m(u);
            let h = 1e-9;
            for i in 0..2 {
                let mut up = u;
                let mut um = u;
                up[i] += h;
                um[i] -= h;
                let fd = (f.force_n(up)[i] - f.force_n(um)[i]) / (2.0 * h);
                assert!((fd - k[i]).abs() <= 1e-6 * k[i].abs());
            }
        }
    }

    #[test]
    fn unbalance_rotates_with_the_spin_and_includes_tangential_inertia() {
        let u = Unbalance { node: 48, mass_radius_kg_m: 1e-4, phase_rad: 0.3 };
        let w = 104.719_755_119_659_77;
        // Constant speed: magnitude m r w^2, direction spin angle + phase (x -> y).
        let f = u.force_n(0.5, w, 0.0);
        assert!((f[0].hypot(f[1]) - 1e-4 * w * w).abs() < 1e-12);
        assert!((f[1].atan2(f[0]) - 0.8).abs() < 1e-12);
        // A quarter turn later the force has turned +90 degrees (from +x toward +y).
        let g = u.force_n(0.5 + std::f64::consts::FRAC_PI_2, w, 0.0);
        assert!((g[0] + f[1]).abs() < 1e-12 && (g[1] - f[0]).abs() < 1e-12);
        // Acceleration term: m r alpha along the tangent (ahead of the radius).
        let h = u.force_n(-0.3, 0.0, 10.0);
        assert!((h[0]).abs() < 1e-15 && (h[1] - 1e-3).abs() < 1e-15);
    }

    #[test]
    fn default_spec_forces() {
        let f = RotorForces::from_spec(&RotorSpec::default()).unwrap();
        assert_eq!(f.foundations.iter().map(|c| c.node).collect::<Vec<_>>(), vec![6, 72]);
        let d = f.damper.unwrap();
        assert_eq!(d.node, 40);
        assert!((d.geometry.centred_damping_ns_m(0.061) - 17.857_516_359_758_787).abs() < 1e-9);
        assert_eq!(xy_dofs(40), [156, 157]);
    }
}
