//! Linear analyses of the FE rotor on its bearings: damped modes, Campbell diagram, critical speeds and the
//! unbalance response, each returning a result object that writes itself as JSON, CSV and PNG (ROSS style).
//!
//! The linear model is `M q'' + (C + Omega G) q' + K q = f`, the assembled [`FeModel`] with the linear bearings.
//! The MRSFD is nonlinear; it enters a linear analysis only on request, as its small-motion damping
//! `pi mu R L^3 / (2 c^3)` in x and y at the damper node ([`LinearRotor::new`] with a viscosity).
//!
//! Eigenvalues come from the dense `2 ndof` state-space matrix (faer's non-symmetric eigen-decomposition), but not
//! in physical coordinates: `[[0, I], [-M^-1 K, -M^-1 D]]` has entries up to ~1e13 s^-2 and is far from normal,
//! and two dense solvers returned eigenvalues with positive real parts for this passive rotor. The state is
//! therefore written in the complete set of undamped mass-normalised modes `q = Phi eta` (`Phi^T M Phi = I`,
//! `Phi^T K Phi = W^2`, all `ndof` modes kept, so nothing is truncated) with `z = [W eta, eta']`:
//! `z' = [[0, W], [-W, -(C_m + Omega G_m)]] z`. Without damping and gyroscopics that matrix is skew-symmetric
//! (normal, perfectly conditioned), so the eigenvalues are accurate to ~eps * max(W). The eigenvectors of the few
//! modes of interest come from inverse iteration on the banded quadratic pencil `T(s) = s^2 M + s D + K` in
//! physical coordinates at those eigenvalues, and each pair is then polished by Newton on `T(s) x = 0`.

pub mod api684;
pub mod campbell;
pub mod cband;
pub mod modal;
pub mod unbalance;

#[cfg(test)]
mod tests;

pub use campbell::{CampbellResult, CriticalSpeed, CriticalSpeeds};
pub use cband::C64;
pub use modal::{ModalResult, Mode, Whirl};
pub use unbalance::{unbalance_response, UnbalanceSweep};

use crate::band::BandMatrix;
use crate::fe::{add_damper_damping, dof, DenseMatrices, Dof, FeModel};
use crate::spec::{RotorSpec, SpecError};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn, SymmetricEigen};
use plots::PlotError;

/// Why a linear analysis failed.
#[derive(Debug, thiserror::Error)]
pub enum LinearError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("invalid {name} = {value}: expected {expected}")]
    Argument { name: &'static str, value: String, expected: String },
    #[error("eigen-decomposition failed: {0}")]
    Eigen(String),
    #[error("mass matrix is not positive definite")]
    MassNotDefinite,
    #[error("dynamic stiffness singular at {speed_rpm} rpm (undamped resonance exactly on the speed)")]
    Singular { speed_rpm: f64 },
    #[error(transparent)]
    Output(#[from] PlotError),
}

pub(crate) fn arg_err(name: &'static str, value: impl std::fmt::Display, expected: impl Into<String>) -> LinearError {
    LinearError::Argument { name, value: value.to_string(), expected: expected.into() }
}

/// The linear rotor used by every analysis: FE matrices plus the optional linearised damper.
#[derive(Debug, Clone)]
pub struct LinearRotor {
    pub model: FeModel,
    /// Bearing damping plus, when requested, the damper's small-motion damping.
    pub c: BandMatrix,
    /// Damper small-motion damping added in x and y at `damper_node` (0 when the damper is left out).
    pub damper_c_ns_m: f64,
    pub damper_node: usize,
    pub disc_node: usize,
    /// Node of the disc probe pair the controller reads (`sensors.disc_probe_node`, else the first disc's node).
    pub disc_probe_node: usize,
    /// `(node, m_u r_u in kg m, phase in rad)` of the spec's unbalance.
    pub unbalance: (usize, f64, f64),
    /// Undamped mass-normalised modes (columns), ascending frequency: `Phi^T M Phi = I`, `Phi^T K Phi = W^2`.
    pub phi: DMatrix<f64>,
    /// Undamped natural frequencies `W` (rad/s), ascending (0 for rigid-body modes of an unsupported shaft).
    pub omega_rad_s: DVector<f64>,
    /// Dense copies of `M`, `K`, `C` (with the damper) and `G`, for the design step's projections.
    pub dense: DenseMatrices,
    /// `Phi^T C Phi` and `Phi^T G Phi`.
    c_modal: DMatrix<f64>,
    g_modal: DMatrix<f64>,
    /// The rotor's stations for charts (from the spec; `None` for a bare model).
    pub layout: Option<crate::drawing::RotorLayout>,
}

impl LinearRotor {
    /// Assemble the linear rotor of `spec`. With `damper_viscosity_pa_s = Some(mu)` the MRSFD adds
    /// `pi mu R L^3 / (2 c^3)` in x and y at `sfd.node`; with `None` it is left out.
    pub fn new(spec: &RotorSpec, damper_viscosity_pa_s: Option<f64>) -> Result<Self, LinearError> {
        let model = FeModel::assemble(spec)?;
        let damper_c_ns_m = match damper_viscosity_pa_s {
            None => 0.0,
            Some(mu) if mu.is_finite() && (0.0..=1.0e3).contains(&mu) => spec.sfd.small_motion_damping_ns_m(mu),
            Some(mu) => return Err(arg_err("damper viscosity (Pa s)", mu, "a viscosity in [0, 1000] Pa s")),
        };
        let u = &spec.unbalance;
        let mut lr = Self::from_model(
            model,
            spec.sfd.node,
            damper_c_ns_m,
            spec.first_disc().map_or(spec.disc_probe_node(), |d| d.node),
            (u.node, u.mass_radius_kg_m, u.phase_rad),
        )?;
        lr.layout = Some(crate::drawing::RotorLayout::of(spec));
        lr.disc_probe_node = spec.disc_probe_node();
        Ok(lr)
    }

    /// Wrap an assembled model, adding `damper_c_ns_m` in x and y at `damper_node` (1-based).
    pub fn from_model(
        model: FeModel,
        damper_node: usize,
        damper_c_ns_m: f64,
        disc_node: usize,
        unbalance: (usize, f64, f64),
    ) -> Result<Self, LinearError> {
        for (name, node) in [("damper node", damper_node), ("disc node", disc_node), ("unbalance node", unbalance.0)] {
            if !(1..=model.n_nodes).contains(&node) {
                return Err(arg_err(name, node, format!("a node in 1..={}", model.n_nodes)));
            }
        }
        let mut c = model.c.clone();
        add_damper_damping(&mut c, damper_node, damper_c_ns_m)
            .map_err(|e| arg_err("damper node", e, "a node of the model"))?;
        let dense =
            DenseMatrices { m: model.m.to_dense(), k: model.k.to_dense(), c: c.to_dense(), g: model.g.to_dense() };
        let chol = Cholesky::<f64, Dyn>::new(dense.m.clone()).ok_or(LinearError::MassNotDefinite)?;
        let l = chol.l();
        let n = model.ndof;
        let linv = l.solve_lower_triangular(&DMatrix::identity(n, n)).ok_or(LinearError::MassNotDefinite)?;
        let kt = &linv * &dense.k * linv.transpose();
        let kt = (&kt + kt.transpose()) * 0.5;
        let eig = SymmetricEigen::new(kt);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let v = DMatrix::from_fn(n, n, |i, j| eig.eigenvectors[(i, order[j])]);
        let omega_rad_s = DVector::from_fn(n, |j, _| eig.eigenvalues[order[j]].max(0.0).sqrt());
        let phi = linv.transpose() * v;
        let c_modal = phi.transpose() * &dense.c * &phi;
        let g_modal = phi.transpose() * &dense.g * &phi;
        Ok(LinearRotor {
            model,
            c,
            damper_c_ns_m,
            damper_node,
            disc_node,
            disc_probe_node: disc_node,
            unbalance,
            phi,
            omega_rad_s,
            dense,
            c_modal,
            g_modal,
            layout: None,
        })
    }

    pub fn ndof(&self) -> usize {
        self.model.ndof
    }

    /// `[u_x, u_y]` DOF indices of the damper journal (probe and control-force node).
    pub fn damper_dofs(&self) -> [usize; 2] {
        xy_dofs(self.damper_node)
    }

    /// `[u_x, u_y]` DOF indices of the disc probe pair (what the laws call the disc).
    pub fn disc_probe_dofs(&self) -> [usize; 2] {
        xy_dofs(self.disc_probe_node)
    }

    /// `[u_x, u_y]` DOF indices where the unbalance force acts.
    pub fn unbalance_dofs(&self) -> [usize; 2] {
        xy_dofs(self.unbalance.0)
    }

    /// The four probe DOFs in the controller's order `[disc x, disc y, damper x, damper y]`.
    pub fn probe_dofs(&self) -> [usize; 4] {
        let ([dx, dy], [jx, jy]) = (self.disc_probe_dofs(), self.damper_dofs());
        [dx, dy, jx, jy]
    }

    /// DOFs of the two bending planes, `[x-plane (u_x, theta_y), y-plane (u_y, theta_x)]`: `M` and `K` couple no
    /// DOF of one plane with one of the other (only `G` and cross-coupled supports would).
    pub fn planes(&self) -> [Vec<usize>; 2] {
        let nodes = 1..=self.model.n_nodes;
        [
            nodes.clone().flat_map(|n| [dof(n, Dof::Ux), dof(n, Dof::Ty)]).collect(),
            nodes.flat_map(|n| [dof(n, Dof::Uy), dof(n, Dof::Tx)]).collect(),
        ]
    }

    /// Complex amplitudes `[F_x, F_y]` of the spec's unbalance force at spin `speed_rad_s`.
    pub fn unbalance_force_xy(&self, speed_rad_s: f64) -> [C64; 2] {
        unbalance::unbalance_force_xy(self.unbalance.1, self.unbalance.2, speed_rad_s)
    }

    /// Receptance `H[o][i]` (m/N) from a unit harmonic force at DOF `inputs[i]` to the displacement of DOF
    /// `outputs[o]`, at excitation `w_rad_s` and spin `spin_rad_s`: one banded solve per input, nothing truncated.
    pub fn receptance(
        &self,
        w_rad_s: f64,
        spin_rad_s: f64,
        inputs: &[usize],
        outputs: &[usize],
    ) -> Result<DMatrix<C64>, LinearError> {
        let n = self.ndof();
        for &d in inputs.iter().chain(outputs) {
            if d >= n {
                return Err(arg_err("receptance DOF", d, format!("a DOF index in 0..{n}")));
            }
        }
        let m = &self.model;
        let lu = unbalance::dynamic_stiffness(&m.m, &self.c, &m.k, &m.g, w_rad_s, spin_rad_s)?;
        let mut h = DMatrix::from_element(outputs.len(), inputs.len(), C64::new(0.0, 0.0));
        for (ci, &d) in inputs.iter().enumerate() {
            let mut x = DVector::from_element(n, C64::new(0.0, 0.0));
            x[d] = C64::new(1.0, 0.0);
            lu.solve_in_place(&mut x);
            for (ro, &o) in outputs.iter().enumerate() {
                h[(ro, ci)] = x[o];
            }
        }
        Ok(h)
    }

    /// First-order state matrix in the modal state `z = [W eta, eta']`, `q = Phi eta`, at spin `speed_rad_s`:
    /// `[[0, W], [-W, -(C_m + Omega G_m)]]` (same eigenvalues as the physical `[[0, I], [-M^-1 K, -M^-1 D]]`).
    pub fn modal_state_matrix(&self, speed_rad_s: f64) -> DMatrix<f64> {
        let n = self.ndof();
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = self.omega_rad_s[i];
            a[(n + i, i)] = -self.omega_rad_s[i];
        }
        for j in 0..n {
            for i in 0..n {
                a[(n + i, n + j)] = -(self.c_modal[(i, j)] + speed_rad_s * self.g_modal[(i, j)]);
            }
        }
        a
    }

    /// Terms of the quadratic pencil `T(s) = s^2 M + s (C + Omega G) + K` for the banded solvers.
    pub(crate) fn pencil(&self, s: C64, speed_rad_s: f64) -> [(C64, &BandMatrix); 4] {
        [(s * s, &self.model.m), (s, &self.c), (s * speed_rad_s, &self.model.g), (C64::new(1.0, 0.0), &self.model.k)]
    }

    /// Derivative `T'(s) = 2 s M + C + Omega G`.
    pub(crate) fn pencil_derivative(&self, s: C64, speed_rad_s: f64) -> [(C64, &BandMatrix); 3] {
        [(2.0 * s, &self.model.m), (C64::new(1.0, 0.0), &self.c), (C64::new(speed_rad_s, 0.0), &self.model.g)]
    }
}

fn xy_dofs(node: usize) -> [usize; 2] {
    [dof(node, Dof::Ux), dof(node, Dof::Uy)]
}

/// Orbit ellipse of one node from its complex amplitudes `(a, b)` in x and y, for motion `Re([a, b] e^{i w t})`
/// with `w > 0`: `(forward radius, backward radius)`. The orbit is the sum of a forward circle (x -> y) and a
/// backward circle; semi-major axis = sum, semi-minor = |difference|.
pub fn orbit_radii(a: C64, b: C64) -> (f64, f64) {
    let i = C64::new(0.0, 1.0);
    ((a + i * b).norm() / 2.0, (a - i * b).norm() / 2.0)
}

/// Validate a speed argument given in rpm.
pub(crate) fn check_rpm(name: &'static str, rpm: f64) -> Result<(), LinearError> {
    if rpm.is_finite() && (0.0..=crate::spec::MAX_RPM).contains(&rpm) {
        Ok(())
    } else {
        Err(arg_err(name, rpm, format!("a speed in [0, {}] rpm", crate::spec::MAX_RPM)))
    }
}
