//! Force transmitted to ground: what the bearing housings and the damper housing carry.
//!
//! Above the first critical speed more damping stiffens the rotor's support and can raise the force on the frame
//! while it lowers the orbit, so a law that saves orbit may cost force; this is the number that shows it.
//!
//! Per bearing node the housing carries the linear bearing `k u + c u'` plus the cubic foundation `k_nb u^3` (the
//! negative of [`crate::forces::CubicFoundation::force_n`], which is the force on the shaft); the damper housing
//! carries the negative of the film force on the journal. Their vector sum is the force on ground.

use crate::fe::BearingElement;
use crate::forces::xy_dofs;
use crate::integrate::Plant;

/// Transmitted forces at one instant (N, fixed frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TransmittedForce {
    /// Largest housing force magnitude over the bearing nodes.
    pub bearing_max_n: f64,
    /// Magnitude of the damper housing force.
    pub damper_n: f64,
    /// Magnitude of the vector sum of every housing force.
    pub total_n: f64,
}

/// The housing force vector of one bearing.
fn bearing_force_n(plant: &Plant, b: &BearingElement) -> [f64; 2] {
    let [ix, iy] = xy_dofs(b.node);
    let u = [plant.displacement(ix).unwrap_or(0.0), plant.displacement(iy).unwrap_or(0.0)];
    let v = [plant.velocity(ix).unwrap_or(0.0), plant.velocity(iy).unwrap_or(0.0)];
    let mut f = [b.kx_n_m * u[0] + b.cx_ns_m * v[0], b.ky_n_m * u[1] + b.cy_ns_m * v[1]];
    if plant.options().foundation {
        for fd in plant.forces().foundations.iter().filter(|fd| fd.node == b.node) {
            let on_shaft = fd.force_n(u);
            f[0] -= on_shaft[0];
            f[1] -= on_shaft[1];
        }
    }
    f
}

/// The housing force vector at each bearing node, in the order of the model's bearings.
pub fn bearing_forces_n(plant: &Plant) -> Vec<[f64; 2]> {
    plant.model().bearings.iter().map(|b| bearing_force_n(plant, b)).collect()
}

/// The transmitted forces of the plant's present state (called every plant step in the SIL: no allocation).
pub fn transmitted_force(plant: &Plant) -> TransmittedForce {
    // sqrt of the sum of squares rather than libm's hypot, whose overflow guards cost more than the rest of this
    // per-step bookkeeping; housing forces are many orders of magnitude inside the range where squaring is exact
    // enough
    let norm = |f: [f64; 2]| (f[0] * f[0] + f[1] * f[1]).sqrt();
    let film = plant.sfd_force_n();
    let mut total = [-film[0], -film[1]];
    let mut bearing_max_n = 0.0f64;
    for f in plant.model().bearings.iter().map(|b| bearing_force_n(plant, b)) {
        bearing_max_n = bearing_max_n.max(norm(f));
        total[0] += f[0];
        total[1] += f[1];
    }
    TransmittedForce { bearing_max_n, damper_n: norm(film), total_n: norm(total) }
}

/// Max of each transmitted force over a series of instants.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ForceMaxima {
    pub bearing_max: f64,
    pub damper_max: f64,
    pub total_max: f64,
}

impl ForceMaxima {
    pub fn include(&mut self, f: &TransmittedForce) {
        self.bearing_max = self.bearing_max.max(f.bearing_max_n);
        self.damper_max = self.damper_max.max(f.damper_n);
        self.total_max = self.total_max.max(f.total_n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::SpeedProfile;
    use crate::spec::RotorSpec;

    /// At steady synchronous whirl the ground must carry the rotating unbalance force minus the rotor's inertial
    /// force, i.e. Newton on the whole rotor: `sum(housing forces) = F_unbalance - sum(m a)`. With the rotor's
    /// momentum rate from the plant this checks the housing forces independently of how they are summed.
    #[test]
    fn housing_forces_balance_the_unbalance_and_the_rotor_inertia() {
        let spec = RotorSpec::default();
        let mut plant = Plant::new(&spec, SpeedProfile::constant_rpm(1000.0).unwrap()).unwrap();
        plant.start_from_linear_steady_state(spec.sfd.mu_f_pa_s).unwrap();
        for _ in 0..3000 {
            plant.advance(1e-4, spec.sfd.mu_f_pa_s).unwrap();
        }
        let fe = plant.model();
        let a: Vec<f64> = (0..fe.ndof).map(|i| plant.acceleration(i).unwrap()).collect();
        let mut ma = vec![0.0; fe.ndof];
        fe.m.mul_add(1.0, &a, &mut ma);
        // translational momentum rate: the x (y) rows of M a summed over every node
        let mut p_dot = [0.0f64; 2];
        for node in 1..=fe.n_nodes {
            let [ix, iy] = xy_dofs(node);
            p_dot[0] += ma[ix];
            p_dot[1] += ma[iy];
        }
        let u = plant.forces().unbalance.force_n(plant.spin_angle_rad(), plant.speed_rad_s(), 0.0);
        let film = plant.sfd_force_n();
        let mut ground = [-film[0], -film[1]];
        for f in bearing_forces_n(&plant) {
            ground[0] += f[0];
            ground[1] += f[1];
        }
        let want = [u[0] - p_dot[0], u[1] - p_dot[1]];
        let scale = u[0].hypot(u[1]);
        assert!(scale > 0.1, "{scale}");
        for k in 0..2 {
            assert!((ground[k] - want[k]).abs() < 2e-3 * scale, "{k}: ground {:?} vs {:?}", ground, want);
        }
        let t = transmitted_force(&plant);
        assert!((t.total_n - ground[0].hypot(ground[1])).abs() < 1e-12);
        assert!(t.bearing_max_n > 0.0 && t.damper_n > 0.0);
    }
}
