//! The full linear rotor (dense M, K, C, G at one set of DOF indices) and its exact analyses.
//!
//! `M q'' + (C + Omega G) q' + K q = B_f f_damper + B_u f_unbalance`, where `C` already holds the bearing damping
//! and the damper's small-motion linearisation `c0 = pi mu_f R L^3 / (2 c^3)` at the damper's x and y DOFs (errata
//! section 4 at eps = 0). Everything here is the reference the reduction is judged against, so nothing is truncated:
//! frequency responses are banded complex solves of the dynamic stiffness, eigenvalues come from the full
//! first-order state matrix.

use crate::dense::{half_bandwidth, BandLu, BandLuError};
use ::rotor::fe::{dof, Dof, FeModel};
use ::rotor::spec::RotorSpec;
use nalgebra::{Complex, DMatrix, DVector};

/// Error of building or analysing a linear rotor.
#[derive(Debug, thiserror::Error)]
pub enum RotorError {
    #[error("matrix `{0}` is not {1}x{1}")]
    Shape(&'static str, usize),
    #[error("DOF index {0} outside 0..{1}")]
    Dof(usize, usize),
    #[error(transparent)]
    Solve(#[from] BandLuError),
    #[error("invalid spec: {0}")]
    Spec(String),
}

/// Full linear rotor model and the DOFs the controller sees.
#[derive(Debug, Clone)]
pub struct LinearRotor {
    pub m: DMatrix<f64>,
    pub k: DMatrix<f64>,
    /// Bearing damping plus the damper linearisation.
    pub c: DMatrix<f64>,
    /// Gyroscopic matrix per unit spin (rad/s), skew-symmetric.
    pub g: DMatrix<f64>,
    /// `[u_x, u_y]` DOF indices of the disc probes (what the laws call the disc).
    pub disc: [usize; 2],
    /// `[u_x, u_y]` DOF indices where the unbalance force acts.
    pub unbalance: [usize; 2],
    /// `[u_x, u_y]` DOF indices of the damper journal (probe and control-force node).
    pub damper: [usize; 2],
    /// DOFs of the two bending planes, `[x-plane (u_x, theta_y), y-plane (u_y, theta_x)]`.
    pub planes: [Vec<usize>; 2],
    /// Unbalance `m_u r_u`, kg m, and its phase, rad.
    pub unbalance_kg_m: f64,
    pub unbalance_phase_rad: f64,
    /// Damper linear damping coefficient included in `c`, N s/m.
    pub damper_c0_ns_m: f64,
    /// Half-bandwidth of `M + K + C + G`.
    pub bandwidth: usize,
}

impl LinearRotor {
    /// Checks shapes and indices and records the bandwidth.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        m: DMatrix<f64>,
        k: DMatrix<f64>,
        c: DMatrix<f64>,
        g: DMatrix<f64>,
        disc: [usize; 2],
        unbalance: [usize; 2],
        damper: [usize; 2],
        planes: [Vec<usize>; 2],
        unbalance_kg_m: f64,
        unbalance_phase_rad: f64,
        damper_c0_ns_m: f64,
    ) -> Result<Self, RotorError> {
        let n = m.nrows();
        for (name, a) in [("M", &m), ("K", &k), ("C", &c), ("G", &g)] {
            if a.shape() != (n, n) {
                return Err(RotorError::Shape(name, n));
            }
        }
        for &d in disc.iter().chain(unbalance.iter()).chain(damper.iter()).chain(planes.iter().flatten()) {
            if d >= n {
                return Err(RotorError::Dof(d, n));
            }
        }
        let bandwidth = [&m, &k, &c, &g].iter().map(|a| half_bandwidth(a)).max().unwrap_or(0);
        Ok(LinearRotor {
            m,
            k,
            c,
            g,
            disc,
            unbalance,
            damper,
            planes,
            unbalance_kg_m,
            unbalance_phase_rad,
            damper_c0_ns_m,
            bandwidth,
        })
    }

    /// The default-rotor linearisation of a spec: FE matrices of host-sim plus the damper's small-motion damping
    /// at the field-off viscosity `mu_f` on the damper node's `u_x`, `u_y`. The cubic foundation contributes no
    /// linear stiffness (its tangent is zero at the centred position).
    pub fn from_spec(spec: &RotorSpec) -> Result<Self, RotorError> {
        let fe = FeModel::assemble(spec).map_err(|e| RotorError::Spec(e.to_string()))?;
        let d = fe.dense();
        let pair = |node| [dof(node, Dof::Ux), dof(node, Dof::Uy)];
        let (disc, unbalance) = (pair(spec.disc_probe_node()), pair(spec.unbalance.node));
        let damper = pair(spec.sfd.node);
        let c0 = spec.sfd.small_motion_damping_ns_m(spec.sfd.mu_f_pa_s);
        let mut c = d.c;
        c[(damper[0], damper[0])] += c0;
        c[(damper[1], damper[1])] += c0;
        let nodes = 1..=fe.n_nodes;
        let x_plane = nodes.clone().flat_map(|n| [dof(n, Dof::Ux), dof(n, Dof::Ty)]).collect();
        let y_plane = nodes.flat_map(|n| [dof(n, Dof::Uy), dof(n, Dof::Tx)]).collect();
        Self::new(
            d.m,
            d.k,
            c,
            d.g,
            disc,
            unbalance,
            damper,
            [x_plane, y_plane],
            spec.unbalance.mass_radius_kg_m,
            spec.unbalance.phase_rad,
            c0,
        )
    }

    pub fn ndof(&self) -> usize {
        self.m.nrows()
    }

    /// The four probe DOFs in the core's order `[disc x, disc y, damper x, damper y]`.
    pub fn probe_dofs(&self) -> [usize; 4] {
        [self.disc[0], self.disc[1], self.damper[0], self.damper[1]]
    }

    /// Factorised dynamic stiffness `K - w^2 M + i w (C + spin G)`.
    fn dynamic_stiffness(&self, w_rad_s: f64, spin_rad_s: f64) -> Result<BandLu<Complex<f64>>, RotorError> {
        let n = self.ndof();
        let z = DMatrix::from_fn(n, n, |i, j| {
            Complex::new(
                self.k[(i, j)] - w_rad_s * w_rad_s * self.m[(i, j)],
                w_rad_s * (self.c[(i, j)] + spin_rad_s * self.g[(i, j)]),
            )
        });
        Ok(BandLu::new(z, self.bandwidth, self.bandwidth)?)
    }

    /// Receptance `H[o][i]` (m/N) from a unit harmonic force at DOF `inputs[i]` to the displacement of DOF
    /// `outputs[o]`, at excitation `w_rad_s` and spin `spin_rad_s`.
    pub fn receptance(
        &self,
        w_rad_s: f64,
        spin_rad_s: f64,
        inputs: &[usize],
        outputs: &[usize],
    ) -> Result<DMatrix<Complex<f64>>, RotorError> {
        let lu = self.dynamic_stiffness(w_rad_s, spin_rad_s)?;
        let mut h = DMatrix::zeros(outputs.len(), inputs.len());
        for (ci, &dof) in inputs.iter().enumerate() {
            let mut x = DVector::zeros(self.ndof());
            x[dof] = Complex::new(1.0, 0.0);
            lu.solve_mut(&mut x);
            for (ro, &o) in outputs.iter().enumerate() {
                h[(ro, ci)] = x[o];
            }
        }
        Ok(h)
    }

    /// Complex amplitude of the unbalance force `m_u r_u Omega^2 [cos(Omega t + phi), sin(Omega t + phi)]`,
    /// `f(t) = Re(F e^{i Omega t})`.
    pub fn unbalance_force(&self, spin_rad_s: f64) -> [Complex<f64>; 2] {
        let f = self.unbalance_kg_m * spin_rad_s * spin_rad_s;
        let e = Complex::from_polar(f, self.unbalance_phase_rad);
        [e, e * Complex::new(0.0, -1.0)]
    }

    /// Steady synchronous unbalance response (complex amplitudes) of the given DOFs.
    pub fn unbalance_response(&self, spin_rad_s: f64, outputs: &[usize]) -> Result<Vec<Complex<f64>>, RotorError> {
        let lu = self.dynamic_stiffness(spin_rad_s, spin_rad_s)?;
        let mut x = DVector::zeros(self.ndof());
        let f = self.unbalance_force(spin_rad_s);
        x[self.unbalance[0]] = f[0];
        x[self.unbalance[1]] = f[1];
        lu.solve_mut(&mut x);
        Ok(outputs.iter().map(|&o| x[o]).collect())
    }

    /// Damped natural frequencies (Hz, imaginary parts of the eigenvalues with Im > 0), ascending.
    ///
    /// Computed in the complete (all-mode, hence exact) undamped modal basis with velocity coordinates scaled by
    /// `1/omega_i`: `A = [[0, W], [-W, -W^-1 D W]]`, `D = Phi^T (C + spin G) Phi`. The textbook state matrix
    /// `[[0, I], [-M^-1 K, ..]]` of the FE model has a norm of ~1e12 (its top modes are at ~1e5 Hz) and the Schur
    /// iteration then loses several percent on the 20 Hz mode; the balanced form has a norm of ~1e6.
    pub fn damped_frequencies_hz(&self, spin_rad_s: f64) -> Result<Vec<f64>, crate::modes::ModesError> {
        let modes = crate::modes::planar_modes(&self.m, &self.k, &self.planes)?;
        let n = self.ndof();
        let phi = &modes.phi;
        let d = phi.transpose() * (&self.c + &self.g * spin_rad_s) * phi;
        let w = &modes.omega_rad_s;
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = w[i];
            a[(n + i, i)] = -w[i];
            for j in 0..n {
                a[(n + i, n + j)] = -d[(i, j)] * w[j] / w[i];
            }
        }
        Ok(damped_frequencies_hz(&a))
    }
}

/// Ascending positive imaginary parts of the eigenvalues of `a`, in Hz (oscillatory modes only).
pub fn damped_frequencies_hz(a: &DMatrix<f64>) -> Vec<f64> {
    let mut f: Vec<f64> = a
        .clone()
        .complex_eigenvalues()
        .iter()
        .filter(|z| z.im > 1e-9 * z.norm().max(1.0))
        .map(|z| z.im / (2.0 * std::f64::consts::PI))
        .collect();
    f.sort_by(|a, b| a.total_cmp(b));
    f
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A chain of `n` masses per plane (x: DOFs 0..n, y: n..2n) on springs, damped at one mass, with an artificial
    /// skew-symmetric cross-plane "gyroscopic" coupling at the disc. Small enough to reduce with all modes retained.
    pub fn chain_rotor(n: usize) -> LinearRotor {
        let nd = 2 * n;
        let mut m = DMatrix::zeros(nd, nd);
        let mut k = DMatrix::zeros(nd, nd);
        let mut c = DMatrix::zeros(nd, nd);
        let mut g = DMatrix::zeros(nd, nd);
        for p in 0..2 {
            let ks = if p == 0 { 1.0e5 } else { 1.2e5 };
            for i in 0..n {
                let d = p * n + i;
                m[(d, d)] = 0.5 + 0.1 * i as f64;
                k[(d, d)] += ks;
                if i + 1 < n {
                    k[(d, d)] += ks;
                    k[(d + 1, d + 1)] += ks;
                    k[(d, d + 1)] -= ks;
                    k[(d + 1, d)] -= ks;
                }
            }
        }
        let (disc, damper) = (n / 2, n / 2 - 1);
        c[(damper, damper)] = 20.0;
        c[(n + damper, n + damper)] = 20.0;
        g[(disc, n + disc)] = 1e-3;
        g[(n + disc, disc)] = -1e-3;
        LinearRotor::new(
            m,
            k,
            c,
            g,
            [disc, n + disc],
            [disc, n + disc],
            [damper, n + damper],
            [(0..n).collect(), (n..nd).collect()],
            1e-4,
            0.3,
            20.0,
        )
        .unwrap()
    }

    /// Jeffcott rotor: unbalance response |X| = m_u r Omega^2 / |k - M Omega^2 + i c Omega|, circular forward orbit.
    #[test]
    fn jeffcott_unbalance_closed_form() {
        let (mass, kk, cc, mu) = (2.0, 8.0e4, 15.0, 2e-4);
        let id = DMatrix::<f64>::identity(2, 2);
        let r = LinearRotor::new(
            &id * mass,
            &id * kk,
            &id * cc,
            DMatrix::zeros(2, 2),
            [0, 1],
            [0, 1],
            [0, 1],
            [vec![0], vec![1]],
            mu,
            0.0,
            cc,
        )
        .unwrap();
        let w = 150.0;
        let x = r.unbalance_response(w, &[0, 1]).unwrap();
        let exact = mu * w * w / Complex::new(kk - mass * w * w, cc * w);
        assert!((x[0] - exact).norm() < 1e-12 * exact.norm());
        assert!((x[1] - exact * Complex::new(0.0, -1.0)).norm() < 1e-12 * exact.norm());
        let f = r.damped_frequencies_hz(0.0).unwrap();
        let wn = (kk / mass).sqrt();
        let zeta = cc / (2.0 * (kk * mass).sqrt());
        let fd = wn * (1.0 - zeta * zeta).sqrt() / (2.0 * std::f64::consts::PI);
        assert_eq!(f.len(), 2);
        assert!((f[0] - fd).abs() < 1e-9 * fd && (f[1] - fd).abs() < 1e-9 * fd);
    }

    /// Receptance reciprocity of a symmetric non-spinning system, and solve against a dense inverse.
    #[test]
    fn receptance_is_reciprocal_and_exact() {
        let r = chain_rotor(6);
        let w = 200.0;
        let h = r.receptance(w, 0.0, &[1, 3], &[1, 3]).unwrap();
        assert!((h[(0, 1)] - h[(1, 0)]).norm() < 1e-12 * h[(0, 1)].norm());
        let n = r.ndof();
        let z = DMatrix::from_fn(n, n, |i, j| Complex::new(r.k[(i, j)] - w * w * r.m[(i, j)], w * r.c[(i, j)]));
        let zi = z.try_inverse().unwrap();
        assert!((h[(0, 1)] - zi[(1, 3)]).norm() < 1e-12 * zi[(1, 3)].norm());
    }
}
