//! Pseudo-modal reduction of the full rotor, state layout, ZOH discretisation and observer design.
//!
//! # Why pseudo-modal (real undamped modes) and not complex modes
//! The basis is the lowest real undamped planar modes of `(M, K)`; the full damping (bearings plus the damper's
//! linearisation) and the gyroscopic matrix at the design speed are *projected* into that basis as full (coupled)
//! `r x r` matrices, as ROSS does. Reasons:
//! - The basis is real and independent of speed and of the damper viscosity, so the damper force enters through
//!   the real columns `Phi^T B_f` and the state stays real: the core runs plain f32 arithmetic.
//! - Damping here is light and concentrated (damper c0 ~ 18 N s/m, bearings at stiff supports); non-proportional
//!   effects are kept exactly inside the retained subspace because the projected `Phi^T C Phi` is not diagonalised.
//! - Complex modes of the damped gyroscopic system would be exact for one speed and one viscosity only, need a
//!   left/right eigenvector pair, and come out as complex-conjugate pairs that must be turned back into real
//!   coordinates anyway; their gain over the projected real basis is second order in the (small) damping.
//!
//! # Static (residual-flexibility) correction
//! Truncated modes still contribute their static flexibility `K^-1 - Phi Lambda^-1 Phi^T` at the force DOFs. The
//! core's model has no feed-through term (`y = C x`), so the correction is made as a Ritz enrichment: the residual
//! static shapes for unit forces at the chosen DOFs are appended to the retained modes plane by plane and the
//! reduced eigenproblem is solved again (modal truncation augmentation). Each shape costs two states; whether it is
//! worth them is decided by the fidelity figures (see the crate README table). [`ResidualCorrection`] selects it.
//!
//! # State layout and scaling (for f32)
//! `x = [z_1..z_r, v_1..v_r, F_ux, F_uy]`, `r` Ritz vectors (modes first, in ascending frequency):
//! - `eta_i = s_i z_i`, `s_i = state_scale_m / max|phi_i at the four probe DOFs|`: one unit of `z_i` moves the
//!   probe where mode `i` is largest by `state_scale_m` (1 um by default), so a typical orbit is O(1..100).
//! - `eta'_i = s_i omega_i v_i`: velocity states carry the same units as the displacement states, so each modal
//!   block of `A` is `[[0, omega], [-omega, -2 zeta omega]]`, balanced.
//! - `F_u` in N (fixed frame, at the disc), `F_u' = Omega J F_u`, `J = [[0, -1], [1, 0]]`.
//!
//! Outputs stay in SI (m, m/s, m/s^2).
//!
//! # Damper force input
//! `A` already contains the damper's linear damping `c0` at the field-off viscosity `mu_f`. The input `f` of `B` is
//! therefore the damper force *in excess of* that linear part: `f = f_sfd(mu, x, v) + c0 v_damper`. With the field
//! off and a small orbit, `f ~ 0` and the model alone predicts the uncontrolled rotor.

use crate::kalman::{steady_state_filter, KalmanDesign, KalmanError};
use crate::modes::{planar_modes, undamped_modes, Modes, ModesError};
use crate::zoh::zoh;
use nalgebra::{Complex, DMatrix, DVector};
use rotor::analysis::LinearRotor;

/// Error of the reduction or the observer design.
#[derive(Debug, thiserror::Error)]
pub enum ReduceError {
    #[error(transparent)]
    Modes(#[from] ModesError),
    #[error(transparent)]
    Kalman(#[from] KalmanError),
    #[error("field `{field}` = {value}: expected {expected}")]
    Option { field: &'static str, value: f64, expected: &'static str },
    #[error("stiffness matrix is singular (no static solution for the residual shapes)")]
    SingularStiffness,
}

/// Where static residual-flexibility shapes are added.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResidualCorrection {
    None,
    /// Unit forces at the damper's x and y DOFs (the control input).
    Damper,
    /// Unit forces at the damper and at the disc (control input and unbalance).
    DamperAndDisc,
}

impl ResidualCorrection {
    /// Static residual shapes it adds to the Ritz basis.
    pub fn shapes(self) -> usize {
        match self {
            ResidualCorrection::None => 0,
            ResidualCorrection::Damper => 2,
            ResidualCorrection::DamperAndDisc => 4,
        }
    }
}

/// States of a reduced model with `modes` real modes and the residual shapes of `residual`: a displacement and a
/// velocity per Ritz DOF, plus the two unbalance states ([`ReducedDesign::states`] of the model it gives).
pub fn state_count(modes: usize, residual: ResidualCorrection) -> usize {
    2 * (modes + residual.shapes()) + 2
}

/// The most real modes a model of at most `states` states holds with the residual shapes of `residual` (the
/// inverse of [`state_count`]; 0 when not even one fits).
pub fn most_modes(states: usize, residual: ResidualCorrection) -> usize {
    (states.saturating_sub(2) / 2).saturating_sub(residual.shapes())
}

/// Measurement and process noise of the observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseModel {
    /// White probe noise, m RMS.
    pub probe_noise_m_rms: f64,
    /// ADC resolution, bits.
    pub adc_bits: u32,
    /// ADC full span, V (20 for +-10 V).
    pub adc_span_v: f64,
    /// Probe sensitivity, V/m.
    pub probe_sensitivity_v_m: f64,
    /// Unmodelled damper force (linearisation error, viscosity lag), white over each period, N RMS.
    pub damper_force_n_rms: f64,
    /// Random-walk increment of each unbalance force component per control period, N RMS.
    pub unbalance_walk_n_rms: f64,
}

impl Default for NoiseModel {
    /// The default rig's measurement chain with the default process noise.
    fn default() -> Self {
        NoiseModel::for_sensors(&::rotor::rig::SensorSettings::default())
    }
}

impl NoiseModel {
    /// The measurement noise of a rig's chain, with the default process noise (unmodelled damper force 0.05 N,
    /// unbalance random walk 2 mN per period, both RMS).
    pub fn for_sensors(s: &::rotor::rig::SensorSettings) -> Self {
        NoiseModel {
            probe_noise_m_rms: s.probe_noise_rms_m,
            adc_bits: s.adc_bits,
            adc_span_v: 2.0 * s.adc_range_v,
            probe_sensitivity_v_m: s.probe_sensitivity_v_per_m,
            damper_force_n_rms: 0.05,
            unbalance_walk_n_rms: 2e-3,
        }
    }

    /// ADC quantisation as displacement, m RMS (`LSB / sqrt(12)`).
    pub fn quantisation_m_rms(&self) -> f64 {
        self.adc_span_v / 2f64.powi(self.adc_bits as i32) / self.probe_sensitivity_v_m / 12f64.sqrt()
    }
    /// Total measurement variance per probe, m^2 (probe noise and quantisation independent).
    pub fn measurement_variance_m2(&self) -> f64 {
        self.probe_noise_m_rms.powi(2) + self.quantisation_m_rms().powi(2)
    }
}

/// Reduction and design options.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignOptions {
    /// Real undamped modes retained (both planes together, lowest first).
    pub modes: usize,
    pub residual: ResidualCorrection,
    /// Spin speed at which `Omega G` is projected and the unbalance rotation is discretised, rad/s.
    pub design_speed_rad_s: f64,
    /// Control period, s.
    pub period_s: f64,
    /// Probe displacement of one unit of a modal state, m.
    pub state_scale_m: f64,
    pub noise: NoiseModel,
}

impl Default for DesignOptions {
    fn default() -> Self {
        DesignOptions {
            modes: 4,
            residual: ResidualCorrection::None,
            design_speed_rad_s: 1000.0 * std::f64::consts::PI / 30.0,
            period_s: 1e-4,
            state_scale_m: 1e-6,
            noise: NoiseModel::default(),
        }
    }
}

impl DesignOptions {
    fn validate(&self, ndof: usize) -> Result<(), ReduceError> {
        let bad = |field, value: f64, expected| Err(ReduceError::Option { field, value, expected });
        if self.modes == 0 || self.modes > ndof {
            return bad("modes", self.modes as f64, "1 ..= number of DOFs");
        }
        if !(self.period_s > 0.0 && self.period_s <= 0.01) {
            return bad("period_s", self.period_s, "0 < period <= 0.01 s");
        }
        if !(self.design_speed_rad_s.is_finite() && self.design_speed_rad_s >= 0.0) {
            return bad("design_speed_rad_s", self.design_speed_rad_s, "finite and >= 0");
        }
        if !(self.state_scale_m > 0.0 && self.state_scale_m.is_finite()) {
            return bad("state_scale_m", self.state_scale_m, "> 0");
        }
        let n = &self.noise;
        if !(n.probe_noise_m_rms >= 0.0 && n.adc_span_v > 0.0 && n.probe_sensitivity_v_m > 0.0) {
            return bad(
                "noise.probe_noise_m_rms",
                n.probe_noise_m_rms,
                ">= 0 with a positive ADC span and sensitivity",
            );
        }
        if !(1..=32).contains(&n.adc_bits) {
            return bad("noise.adc_bits", n.adc_bits as f64, "1 ..= 32");
        }
        if !(n.damper_force_n_rms >= 0.0 && n.unbalance_walk_n_rms > 0.0) {
            return bad("noise.unbalance_walk_n_rms", n.unbalance_walk_n_rms, "> 0 (and damper force noise >= 0)");
        }
        Ok(())
    }
}

/// The reduced model (f64) with everything the core and the fidelity report need.
#[derive(Debug, Clone)]
pub struct ReducedDesign {
    pub options: DesignOptions,
    /// Ritz frequencies of the basis vectors, rad/s (modes first, then residual shapes).
    pub omega_rad_s: Vec<f64>,
    /// Plane (0 = x, 1 = y) of each basis vector.
    pub plane: Vec<usize>,
    /// Whether each basis vector is a retained mode (false: a residual static shape).
    pub is_mode: Vec<bool>,
    /// Mass-normalised basis, `ndof x r`.
    pub basis: DMatrix<f64>,
    /// State scale `s_i`.
    pub scale: Vec<f64>,
    /// Continuous model, `N x N` and `N x 2`.
    pub a_c: DMatrix<f64>,
    pub b_c: DMatrix<f64>,
    /// Discrete (ZOH) model at `period_s`.
    pub a_d: DMatrix<f64>,
    pub b_d: DMatrix<f64>,
    pub c_meas: DMatrix<f64>,
    pub disc_pos: DMatrix<f64>,
    pub disc_vel: DMatrix<f64>,
    pub disc_acc: DMatrix<f64>,
    pub disc_acc_per_force: DMatrix<f64>,
    pub damper_pos: DMatrix<f64>,
    pub damper_vel: DMatrix<f64>,
    /// Process and measurement covariances used for the gain.
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub kalman: KalmanDesign,
    /// Spectral radius of the filter error dynamics `(I - L C) A_d`.
    pub observer_spectral_radius: f64,
}

/// Reduces `rotor` and designs the observer.
pub fn design(rotor: &LinearRotor, opts: &DesignOptions) -> Result<ReducedDesign, ReduceError> {
    opts.validate(rotor.ndof())?;
    let all = planar_modes(&rotor.dense.m, &rotor.dense.k, &rotor.planes())?;
    let (basis, omega, plane, is_mode) = ritz_basis(rotor, &all, opts.modes, opts.residual)?;
    let r = basis.ncols();
    let nst = 2 * r + 2;
    let (iz, iv, iu) = (0, r, 2 * r);

    let probe_dofs = rotor.probe_dofs();
    let scale: Vec<f64> = (0..r)
        .map(|i| {
            let amp = probe_dofs.iter().map(|&d| basis[(d, i)].abs()).fold(0.0, f64::max);
            // A shape invisible at every probe still gets a finite, mass-normalised scale.
            if amp > 0.0 {
                opts.state_scale_m / amp
            } else {
                1.0
            }
        })
        .collect();
    let s = DMatrix::from_diagonal(&DVector::from_vec(scale.clone()));
    let w = DMatrix::from_diagonal(&DVector::from_vec(omega.clone()));
    let sw_inv = DMatrix::from_diagonal(&DVector::from_iterator(r, (0..r).map(|i| 1.0 / (scale[i] * omega[i]))));

    let dm = &rotor.dense;
    let kr = basis.transpose() * &dm.k * &basis;
    let dr = basis.transpose() * (&dm.c + &dm.g * opts.design_speed_rad_s) * &basis;
    let col = |dofs: [usize; 2]| {
        let mut b = DMatrix::zeros(rotor.ndof(), 2);
        b[(dofs[0], 0)] = 1.0;
        b[(dofs[1], 1)] = 1.0;
        b
    };
    let bf = basis.transpose() * col(rotor.damper_dofs());
    let bu = basis.transpose() * col(rotor.unbalance_dofs());

    let mut a_c = DMatrix::zeros(nst, nst);
    a_c.view_mut((iz, iv), (r, r)).copy_from(&w);
    a_c.view_mut((iv, iz), (r, r)).copy_from(&(-(&sw_inv * &kr * &s)));
    a_c.view_mut((iv, iv), (r, r)).copy_from(&(-(&sw_inv * &dr * &s * &w)));
    a_c.view_mut((iv, iu), (r, 2)).copy_from(&(&sw_inv * &bu));
    a_c[(iu, iu + 1)] = -opts.design_speed_rad_s;
    a_c[(iu + 1, iu)] = opts.design_speed_rad_s;
    let mut b_c = DMatrix::zeros(nst, 2);
    b_c.view_mut((iv, 0), (r, 2)).copy_from(&(&sw_inv * &bf));

    let rows = |dofs: &[usize]| DMatrix::from_fn(dofs.len(), r, |o, i| basis[(dofs[o], i)]);
    let pos = |dofs: &[usize]| {
        let mut c = DMatrix::zeros(dofs.len(), nst);
        c.view_mut((0, iz), (dofs.len(), r)).copy_from(&(rows(dofs) * &s));
        c
    };
    let vel = |dofs: &[usize]| {
        let mut c = DMatrix::zeros(dofs.len(), nst);
        c.view_mut((0, iv), (dofs.len(), r)).copy_from(&(rows(dofs) * &s * &w));
        c
    };
    let c_meas = pos(&probe_dofs);
    let (disc, damper) = (rotor.disc_probe_dofs(), rotor.damper_dofs());
    let disc_pos = pos(&disc);
    let damper_pos = pos(&damper);
    let disc_vel = vel(&disc);
    let damper_vel = vel(&damper);
    // q'' at the disc = Phi eta'' = Phi S W v'; v' with zero damper force is the v-row block of A.
    let disc_acc = rows(&disc) * &s * &w * a_c.view((iv, 0), (r, nst));
    let disc_acc_per_force = rows(&disc) * &bf;

    let (a_d, b_d) = zoh(&a_c, &b_c, opts.period_s);

    let nz = &opts.noise;
    let mut q = &b_d * b_d.transpose() * nz.damper_force_n_rms.powi(2);
    q[(iu, iu)] += nz.unbalance_walk_n_rms.powi(2);
    q[(iu + 1, iu + 1)] += nz.unbalance_walk_n_rms.powi(2);
    let rm = DMatrix::identity(4, 4) * nz.measurement_variance_m2();
    let kalman = steady_state_filter(&a_d, &c_meas, &q, &rm)?;
    let observer_spectral_radius = crate::dense::spectral_radius(&kalman.closed);

    Ok(ReducedDesign {
        options: opts.clone(),
        omega_rad_s: omega,
        plane,
        is_mode,
        basis,
        scale,
        a_c,
        b_c,
        a_d,
        b_d,
        c_meas,
        disc_pos,
        disc_vel,
        disc_acc,
        disc_acc_per_force,
        damper_pos,
        damper_vel,
        q,
        r: rm,
        kalman,
        observer_spectral_radius,
    })
}

type Basis = (DMatrix<f64>, Vec<f64>, Vec<usize>, Vec<bool>);

/// The lowest `n_modes` planar modes, optionally enriched by residual static shapes (Ritz step per plane).
fn ritz_basis(
    rotor: &LinearRotor,
    all: &Modes,
    n_modes: usize,
    residual: ResidualCorrection,
) -> Result<Basis, ReduceError> {
    let force_dofs: Vec<[usize; 2]> = match residual {
        ResidualCorrection::None => vec![],
        ResidualCorrection::Damper => vec![rotor.damper_dofs()],
        ResidualCorrection::DamperAndDisc => vec![rotor.damper_dofs(), rotor.disc_probe_dofs()],
    };
    let mut cols = Vec::new();
    let mut omega = Vec::new();
    let mut plane = Vec::new();
    let mut is_mode = Vec::new();
    for i in 0..n_modes {
        cols.push(all.phi.column(i).into_owned());
        omega.push(all.omega_rad_s[i]);
        plane.push(all.plane[i]);
        is_mode.push(true);
    }
    if force_dofs.is_empty() {
        return Ok((DMatrix::from_columns(&cols), omega, plane, is_mode));
    }
    let (m, k) = (&rotor.dense.m, &rotor.dense.k);
    let kchol = k.clone().cholesky().ok_or(ReduceError::SingularStiffness)?;
    for p in 0..rotor.planes().len() {
        let mut v: Vec<DVector<f64>> = (0..n_modes).filter(|&i| all.plane[i] == p).map(|i| cols[i].clone()).collect();
        let n_kept = v.len();
        for dofs in &force_dofs {
            let mut e = DVector::zeros(rotor.ndof());
            e[dofs[p]] = 1.0;
            let mut res = kchol.solve(&e);
            for phi in v.iter().take(n_kept) {
                let w2 = phi.dot(&(k * phi));
                res -= phi * (phi[dofs[p]] / w2);
            }
            v.push(res);
        }
        let vm = DMatrix::from_columns(&v);
        let ritz = undamped_modes(&(vm.transpose() * m * &vm), &(vm.transpose() * k * &vm))?;
        let shapes = &vm * &ritz.phi;
        // The first n_kept Ritz vectors are the retained modes (unchanged up to round-off); the rest are the
        // residual shapes made M- and K-orthogonal to them.
        for j in n_kept..v.len() {
            let mut c = shapes.column(j).into_owned();
            let imax = c.iamax();
            if c[imax] < 0.0 {
                c.neg_mut();
            }
            cols.push(c);
            omega.push(ritz.omega_rad_s[j]);
            plane.push(p);
            is_mode.push(false);
        }
    }
    Ok((DMatrix::from_columns(&cols), omega, plane, is_mode))
}

impl ReducedDesign {
    /// Total states (modal displacements and velocities plus the two unbalance states).
    pub fn states(&self) -> usize {
        self.a_c.nrows()
    }

    /// Number of Ritz DOFs (modes plus residual shapes).
    pub fn dofs(&self) -> usize {
        self.basis.ncols()
    }

    /// Continuous receptance of the reduced model: outputs `out_dofs` (from the full DOF space through the basis),
    /// unit harmonic force at `in_dofs`, excitation `w_rad_s`. The gyroscopic term is the design speed's.
    pub fn receptance(&self, w_rad_s: f64, in_dofs: &[usize], out_dofs: &[usize]) -> DMatrix<Complex<f64>> {
        let r = self.dofs();
        let m = 2 * r;
        let a = self.a_c.view((0, 0), (m, m)).map(|x| Complex::new(-x, 0.0));
        let mut z = a;
        for i in 0..m {
            z[(i, i)] += Complex::new(0.0, w_rad_s);
        }
        let lu = z.lu();
        // Input column of a force at DOF d: v' rows get (S W)^-1 Phi^T e_d.
        let mut h = DMatrix::zeros(out_dofs.len(), in_dofs.len());
        for (ci, &d) in in_dofs.iter().enumerate() {
            let mut b = DVector::zeros(m);
            for i in 0..r {
                b[r + i] = Complex::new(self.basis[(d, i)] / (self.scale[i] * self.omega_rad_s[i]), 0.0);
            }
            let x = lu.solve(&b).expect("reduced dynamic matrix is regular off its poles");
            for (ro, &o) in out_dofs.iter().enumerate() {
                let mut y = Complex::new(0.0, 0.0);
                for i in 0..r {
                    y += x[i] * self.basis[(o, i)] * self.scale[i];
                }
                h[(ro, ci)] = y;
            }
        }
        h
    }

    /// Damped frequencies (Hz) of the modal part of the exported continuous model (design speed), ascending.
    pub fn damped_frequencies_hz(&self) -> Vec<f64> {
        let m = 2 * self.dofs();
        crate::dense::damped_frequencies_hz(&self.a_c.view((0, 0), (m, m)).into_owned())
    }

    /// Damped frequencies (Hz) of the same basis with `Omega G` re-projected at `spin_rad_s` (basis quality alone,
    /// without the frozen-gyroscopics error of the exported model).
    pub fn reprojected_frequencies_hz(&self, rotor: &LinearRotor, spin_rad_s: f64) -> Vec<f64> {
        let dm = &rotor.dense;
        let dr = self.basis.transpose() * (&dm.c + &dm.g * spin_rad_s) * &self.basis;
        let kr = self.basis.transpose() * &dm.k * &self.basis;
        let r = self.dofs();
        let mut a = DMatrix::zeros(2 * r, 2 * r);
        a.view_mut((0, r), (r, r)).fill_with_identity();
        a.view_mut((r, 0), (r, r)).copy_from(&(-kr));
        a.view_mut((r, r), (r, r)).copy_from(&(-dr));
        crate::dense::damped_frequencies_hz(&a)
    }

    /// Steady synchronous response of the discrete model `a_d` (e.g. the f32-rounded export) to its own unbalance
    /// states, at the observation rows `c`: complex amplitudes with `y_k = Re(Y e^{i Omega k T})`.
    pub fn discrete_unbalance_response(
        &self,
        a_d: &DMatrix<f64>,
        c: &DMatrix<f64>,
        f_u: [Complex<f64>; 2],
    ) -> Vec<Complex<f64>> {
        let m = 2 * self.dofs();
        let zk = Complex::from_polar(1.0, self.options.design_speed_rad_s * self.options.period_s);
        let mut z = a_d.view((0, 0), (m, m)).map(|x| Complex::new(-x, 0.0));
        for i in 0..m {
            z[(i, i)] += zk;
        }
        let fu = DVector::from_vec(f_u.to_vec());
        let rhs = a_d.view((0, m), (m, 2)).map(|x| Complex::new(x, 0.0)) * fu;
        let xm = z.lu().solve(&rhs).expect("synchronous frequency is not a pole of the damped model");
        let mut x = DVector::zeros(m + 2);
        x.rows_mut(0, m).copy_from(&xm);
        x[m] = f_u[0];
        x[m + 1] = f_u[1];
        (c.map(|v| Complex::new(v, 0.0)) * x).iter().copied().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::small_rotor;

    /// Keeping every mode, the pseudo-modal model is an exact change of coordinates: same FRF, same eigenvalues.
    #[test]
    fn all_modes_reproduce_the_full_model() {
        let rotor = small_rotor();
        let opts = DesignOptions { modes: rotor.ndof(), design_speed_rad_s: 300.0, ..Default::default() };
        let d = design(&rotor, &opts).unwrap();
        assert_eq!(d.states(), 2 * rotor.ndof() + 2);
        let inputs = [rotor.damper_dofs()[0], rotor.disc_probe_dofs()[1]];
        for &w in &[0.0, 50.0, 317.0, 700.0] {
            let hf = rotor.receptance(w, 300.0, &inputs, &rotor.probe_dofs()).unwrap();
            let hr = d.receptance(w, &inputs, &rotor.probe_dofs());
            assert!((&hf - &hr).norm() < 1e-9 * hf.norm(), "w={w}: {hf} vs {hr}");
        }
        let ff = rotor.damped_frequencies_hz(300.0).unwrap();
        let fr = d.damped_frequencies_hz();
        for (a, b) in ff.iter().zip(&fr) {
            assert!((a - b).abs() < 1e-9 * a);
        }
        // Unbalance steady state of the discrete model equals the full continuous solution (ZOH is exact for the
        // rotating force because the rotation generator is part of A).
        let q = rotor.unbalance_response(300.0).unwrap();
        let full = rotor.probe_dofs().map(|i| q[i]);
        let red = d.discrete_unbalance_response(&d.a_d, &d.c_meas, rotor.unbalance_force_xy(300.0));
        for (a, b) in full.iter().zip(&red) {
            assert!((a - b).norm() < 1e-8 * a.norm(), "{a} vs {b}");
        }
    }

    /// Residual shapes recover the truncated static flexibility exactly at their force DOF.
    #[test]
    fn residual_shapes_restore_static_flexibility() {
        let rotor = small_rotor();
        let inputs = [rotor.damper_dofs()[0]];
        let outs = [rotor.damper_dofs()[0], rotor.disc_probe_dofs()[0]];
        let full = rotor.receptance(0.0, 0.0, &inputs, &outs).unwrap();
        let mk = |res| {
            design(&rotor, &DesignOptions { modes: 2, residual: res, design_speed_rad_s: 0.0, ..Default::default() })
        };
        let plain = mk(ResidualCorrection::None).unwrap();
        // the count the design step checks its state budget with, before any reduction is made
        assert_eq!(plain.states(), state_count(2, ResidualCorrection::None));
        let plain = plain.receptance(0.0, &inputs, &outs);
        let corr = mk(ResidualCorrection::Damper).unwrap();
        assert_eq!(corr.dofs(), 4);
        assert_eq!(corr.states(), state_count(2, ResidualCorrection::Damper));
        let both = mk(ResidualCorrection::DamperAndDisc).unwrap();
        assert_eq!(both.states(), state_count(2, ResidualCorrection::DamperAndDisc));
        let h = corr.receptance(0.0, &inputs, &outs);
        assert!((h[(0, 0)] - full[(0, 0)]).norm() < 1e-10 * full[(0, 0)].norm());
        assert!((h[(1, 0)] - full[(1, 0)]).norm() < 1e-10 * full[(1, 0)].norm());
        assert!((plain[(0, 0)] - full[(0, 0)]).norm() > 1e-3 * full[(0, 0)].norm());
    }

    #[test]
    fn measurement_noise_combines_probe_and_quantisation() {
        let n = NoiseModel::default();
        let lsb_m = 20.0 / 65536.0 / 7870.0;
        assert!((n.quantisation_m_rms() - lsb_m / 12f64.sqrt()).abs() < 1e-20);
        assert!((n.measurement_variance_m2().sqrt() - 0.50012e-6).abs() < 1e-10);
    }

    #[test]
    fn observer_is_stable_and_options_are_checked() {
        let rotor = small_rotor();
        let d = design(&rotor, &DesignOptions { modes: 4, ..Default::default() }).unwrap();
        assert!(d.observer_spectral_radius < 1.0);
        let bad = DesignOptions { period_s: -1.0, ..Default::default() };
        let e = design(&rotor, &bad).unwrap_err().to_string();
        assert!(e.contains("period_s"), "{e}");
    }
}
