//! Full-state reference laws: the paper's feedback-linearization, sliding-mode and fuzzy laws evaluated on the full
//! FE model's true state in f64 (host only, no observer, no reduction, no quantisation).
//!
//! They answer "what does the law do with perfect information?", so the gap to the same law in `controller-core`
//! (reduced model + observer + f32 + sensors) is what the embedded implementation costs.
//!
//! The disc accelerations are the rows of the full model `M q'' = f - (C + Omega G) q' - K q` at the disc DOFs,
//! `a_disc = W^T (f - (C + Omega G) v - K q)` with `W = M^-1 [e_dx, e_dy]`, precomputed once so each period costs a
//! few dot products. `P` uses the acceleration without damper force (with the unbalance, which the plant's true state
//! carries; the core's reduced model estimates the same term as disturbance states); `Q` is the disc acceleration per
//! unit viscosity, from the damper force per viscosity at the damper node through `W^T` restricted to the damper DOFs.
//!
//! Output definitions with the errata (sections 5-6) applied: `rho = x^2 + y^2`, `rho' = 2 (x.v)`,
//! `rho'' = 2 (|v|^2 + x.a)`; `r = sqrt(rho)`, `r' = x.v / r`, `r'' = (|v|^2 + x.a) / r - (x.v)^2 / r^3`.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::run::{Commander, Measurement, SilPlant};
use super::SilError;
use controller_core::damper::{Kinematics, SfdGeometry as CoreGeometry};
use controller_core::fuzzy::TsModel;
use controller_core::law::{LawGains, LawKind};
use rotor::fe::{dof, Dof, FeModel};
use rotor::forces::{xy_dofs, RotorForces};
use rotor::sfd::{pi_film_force_n, SfdGeometry};

/// Precomputed disc-acceleration rows of the full model.
#[derive(Debug, Clone)]
pub struct DiscRows {
    /// Columns of `M^-1` at the disc x and y DOFs (M is symmetric, so these are also its rows).
    w: [Vec<f64>; 2],
    /// `K w`, `C w`, `G^T w`: `w . (K q) = (K w) . q` for symmetric K and C; G is skew so `G^T w = -G w`.
    kw: [Vec<f64>; 2],
    cw: [Vec<f64>; 2],
    gtw: [Vec<f64>; 2],
    /// Disc acceleration per unit damper force: `acc_per_force[i][j]` = disc axis i per damper-force axis j.
    acc_per_force: [[f64; 2]; 2],
}

impl DiscRows {
    /// From dense system matrices. `disc` and `damper` are the (x, y) DOF indices (0-based).
    ///
    /// `modes`: `None` uses the exact `M^-1` (every mode of the FE model); `Some(m)` keeps only the `m` lowest
    /// undamped modes of `K phi = lambda M phi` (mass-normalised, `M^-1 = sum phi phi^T` truncated), the
    /// low-frequency authority a reduced model of the rotor has. With the exact `M^-1` a force at the damper node
    /// reaches the disc's acceleration only through the consistent-mass coupling of the elements in between, which
    /// is tiny and of alternating sign with distance; the truncated expansion keeps the path through the shaft's
    /// flexible modes instead.
    pub fn from_dense(
        m: &DMatrix<f64>,
        k: &DMatrix<f64>,
        c: &DMatrix<f64>,
        g: &DMatrix<f64>,
        disc: [usize; 2],
        damper: [usize; 2],
        modes: Option<usize>,
    ) -> Result<Self, SilError> {
        let n = m.nrows();
        let chol =
            m.clone().cholesky().ok_or_else(|| SilError::Plant("mass matrix is not positive definite".into()))?;
        let w = match modes {
            None => {
                let col = |dof: usize| {
                    let mut e = DVector::zeros(n);
                    e[dof] = 1.0;
                    chol.solve(&e)
                };
                [col(disc[0]), col(disc[1])]
            }
            Some(count) => {
                if count == 0 || count > n {
                    return Err(SilError::invalid("full_modes", count, &format!("1 ..= {n}")));
                }
                // L^-1 K L^-T y = lambda y, phi = L^-T y is mass-normalised.
                let l = chol.l();
                let linv = l.clone().try_inverse().ok_or_else(|| SilError::Plant("singular mass factor".into()))?;
                let a = &linv * k * linv.transpose();
                let a = (&a + a.transpose()) * 0.5;
                let eig = a.symmetric_eigen();
                let mut order: Vec<usize> = (0..n).collect();
                order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
                let phi = linv.transpose() * &eig.eigenvectors;
                let mut w = [DVector::zeros(n), DVector::zeros(n)];
                for &i in order.iter().take(count) {
                    let col = phi.column(i);
                    for (wd, &d) in w.iter_mut().zip(&disc) {
                        *wd += col * col[d];
                    }
                }
                w
            }
        };
        let kw = [k.transpose() * &w[0], k.transpose() * &w[1]];
        let cw = [c.transpose() * &w[0], c.transpose() * &w[1]];
        let gtw = [g.transpose() * &w[0], g.transpose() * &w[1]];
        let acc_per_force = [[w[0][damper[0]], w[0][damper[1]]], [w[1][damper[0]], w[1][damper[1]]]];
        let v = |x: DVector<f64>| x.as_slice().to_vec();
        let [w0, w1] = w;
        let [k0, k1] = kw;
        let [c0, c1] = cw;
        let [g0, g1] = gtw;
        Ok(DiscRows { w: [v(w0), v(w1)], kw: [v(k0), v(k1)], cw: [v(c0), v(c1)], gtw: [v(g0), v(g1)], acc_per_force })
    }

    /// From the assembled FE model, for 1-based disc and damper nodes (see [`Self::from_dense`] for `modes`).
    pub fn from_fe(fe: &FeModel, disc_node: usize, damper_node: usize, modes: Option<usize>) -> Result<Self, SilError> {
        let d = fe.dense();
        let xy = |node: usize| [dof(node, Dof::Ux), dof(node, Dof::Uy)];
        Self::from_dense(&d.m, &d.k, &d.c, &d.g, xy(disc_node), xy(damper_node), modes)
    }

    /// Disc acceleration without the damper force, for displacements `q`, velocities `v`, spin `speed_rad_s` and
    /// the external forces (other than the damper) given as `(dof, force_n)` pairs.
    pub fn free_acc(&self, q: &[f64], v: &[f64], speed_rad_s: f64, forces: &[(usize, f64)]) -> [f64; 2] {
        // The six dot products in one pass, each summed in index order as a plain running sum would: six
        // independent chains of additions instead of one after the other (the period's largest cost after the
        // plant step), with bit-identical sums.
        let n = q.len().min(v.len()).min(self.kw[0].len());
        fn rows(r: &[Vec<f64>; 2], n: usize) -> [&[f64]; 2] {
            [&r[0][..n], &r[1][..n]]
        }
        let (kw, cw, gw) = (rows(&self.kw, n), rows(&self.cw, n), rows(&self.gtw, n));
        let mut s = [[-0.0f64; 3]; 2];
        for j in 0..n {
            let (qj, vj) = (q[j], v[j]);
            for (i, si) in s.iter_mut().enumerate() {
                si[0] += kw[i][j] * qj;
                si[1] += cw[i][j] * vj;
                si[2] += gw[i][j] * vj;
            }
        }
        let mut out = [0.0; 2];
        for (i, o) in out.iter_mut().enumerate() {
            let f: f64 = forces.iter().map(|&(dof, fv)| self.w[i][dof] * fv).sum();
            *o = f - s[i][0] - s[i][1] - speed_rad_s * s[i][2];
        }
        out
    }

    /// Disc acceleration caused by a damper force `[fx, fy]` (N).
    pub fn acc_from_damper_force(&self, f_n: [f64; 2]) -> [f64; 2] {
        let a = &self.acc_per_force;
        [a[0][0] * f_n[0] + a[0][1] * f_n[1], a[1][0] * f_n[0] + a[1][1] * f_n[1]]
    }

    pub fn acc_per_force(&self) -> [[f64; 2]; 2] {
        self.acc_per_force
    }
}

/// Disc kinematics the laws need: position, velocity, acceleration with zero damper force (`a0`), and acceleration
/// per unit viscosity (`b`), so that `a = a0 + b mu`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscKinematics {
    pub pos_m: [f64; 2],
    pub vel_m_s: [f64; 2],
    pub acc0_m_s2: [f64; 2],
    pub acc_per_mu: [f64; 2],
}

impl DiscKinematics {
    fn dots(&self) -> (f64, f64, f64, f64) {
        let [x, y] = self.pos_m;
        let [vx, vy] = self.vel_m_s;
        let xv = x * vx + y * vy;
        let vv = vx * vx + vy * vy;
        let xa = x * self.acc0_m_s2[0] + y * self.acc0_m_s2[1];
        let xb = x * self.acc_per_mu[0] + y * self.acc_per_mu[1];
        (xv, vv, xa, xb)
    }

    /// `rho'' = P + Q mu` for `rho = x^2 + y^2` (errata section 5: with the factor 2).
    pub fn rho_p_q(&self) -> (f64, f64, f64, f64) {
        let (xv, vv, xa, xb) = self.dots();
        let rho = self.pos_m[0].powi(2) + self.pos_m[1].powi(2);
        (rho, 2.0 * xv, 2.0 * (vv + xa), 2.0 * xb)
    }

    /// `r'' = P + Q mu` for `r = sqrt(rho)` (errata section 6). `None` at the centre, where `r` is not differentiable.
    pub fn radius_p_q(&self) -> Option<(f64, f64, f64, f64)> {
        let (xv, vv, xa, xb) = self.dots();
        let r = self.pos_m[0].hypot(self.pos_m[1]);
        if r.is_nan() || r <= 0.0 {
            return None;
        }
        Some((r, xv / r, (vv + xa) / r - xv * xv / (r * r * r), xb / r))
    }
}

/// Which full-state law, with the paper's gains (Tables 3-5) as defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum ReferenceLaw {
    /// Feedback linearization on `rho` with PD auxiliary control `v1 = k1 e + k2 e'`, `e = r_c^2 - rho`.
    FeedbackLinearization { k1: f64, k2: f64, r_c_m: f64 },
    /// Sliding mode on `r`: `s = e + k e'`, `mu = (k e' - P + eta sgn_phi(s)) / Q`, `e = r_c - r`; `boundary`
    /// replaces `sgn` by `sat(s / boundary)` when > 0.
    SlidingMode { k: f64, eta: f64, r_c_m: f64, boundary: f64 },
    /// The fuzzy law (Eq. 35): `mu = (k e' - P) / Q_hat`, with `Q_hat` from the Takagi-Sugeno damper model.
    Fuzzy { k: f64, r_c_m: f64 },
}

impl ReferenceLaw {
    pub fn fl_default() -> Self {
        ReferenceLaw::FeedbackLinearization { k1: 500.0, k2: 1000.0, r_c_m: 0.0 }
    }
    pub fn smc_default() -> Self {
        ReferenceLaw::SlidingMode { k: 100.0, eta: 2.41, r_c_m: 0.0, boundary: 0.0 }
    }
    pub fn fuzzy_default() -> Self {
        ReferenceLaw::Fuzzy { k: 10.0, r_c_m: 0.0 }
    }

    /// The full-state twin of a core law with the core's gains, and the core's authority threshold `q_min` for it;
    /// `None` for every other law: only the paper's three have a full-state form, so a new core law needs no edit
    /// here.
    pub fn from_core(kind: LawKind, g: &LawGains) -> Option<(Self, f64)> {
        let f = |v: f32| v as f64;
        match kind {
            LawKind::FeedbackLinearization => Some((
                ReferenceLaw::FeedbackLinearization { k1: f(g.fl_k1), k2: f(g.fl_k2), r_c_m: f(g.fl_r_c_m) },
                f(g.fl_q_min),
            )),
            LawKind::SlidingMode => Some((
                ReferenceLaw::SlidingMode {
                    k: f(g.smc_k),
                    eta: f(g.smc_eta),
                    r_c_m: f(g.smc_r_c_m),
                    boundary: f(g.smc_boundary_m),
                },
                f(g.y_q_min),
            )),
            LawKind::Fuzzy => Some((ReferenceLaw::Fuzzy { k: f(g.fuzzy_k), r_c_m: f(g.fuzzy_r_c_m) }, f(g.y_q_min))),
            _ => None,
        }
    }

    /// Unclipped viscosity demand (Pa s), or `None` where the law has no authority (`|Q|` below `q_min`, or the
    /// radius output at the centre). `kin.acc_per_mu` must hold the law's own `Q` model (the true one for FL and SMC,
    /// the fuzzy estimate for the fuzzy law).
    pub fn viscosity_demand(&self, kin: &DiscKinematics, q_min: f64) -> Option<f64> {
        let (num, q) = match *self {
            ReferenceLaw::FeedbackLinearization { k1, k2, r_c_m } => {
                let (rho, rho_d, p, q) = kin.rho_p_q();
                // r_c is a target radius; the rho output compares squares (errata section 5 on Table 3's units).
                let e = r_c_m * r_c_m - rho;
                (k1 * e - k2 * rho_d - p, q)
            }
            ReferenceLaw::SlidingMode { k, eta, r_c_m, boundary } => {
                let (r, r_d, p, q) = kin.radius_p_q()?;
                let (e, e_d) = (r_c_m - r, -r_d);
                let s = e + k * e_d;
                let sw = if boundary > 0.0 { (s / boundary).clamp(-1.0, 1.0) } else { sgn(s) };
                (k * e_d - p + eta * sw, q)
            }
            // The target radius drops out of `v2 = k e'` (it is a constant), as in the paper's Eq. 35.
            ReferenceLaw::Fuzzy { k, r_c_m: _ } => {
                let (_, r_d, p, q) = kin.radius_p_q()?;
                (k * -r_d - p, q)
            }
        };
        if q.is_nan() || q.abs() <= q_min || !num.is_finite() {
            return None;
        }
        Some(num / q)
    }
}

/// The controller's beliefs about the actuator (nominal values; the plant may differ in a robustness run).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NominalActuator {
    pub mu_f_pa_s: f64,
    pub k_mu_pa_s_per_a: f64,
    pub i_max_a: f64,
}

impl NominalActuator {
    /// Semi-active clip: a demand below `mu_f` means no current, above `mu_max` full current.
    pub fn current_for_a(&self, viscosity_pa_s: f64) -> f64 {
        let i = (viscosity_pa_s - self.mu_f_pa_s) / self.k_mu_pa_s_per_a;
        if i.is_nan() {
            0.0
        } else {
            i.clamp(0.0, self.i_max_a)
        }
    }
}

/// `Q` model of a law: the damper force per unit viscosity at the damper node as a function of the journal state.
pub trait DamperForceModel {
    fn force_per_viscosity(&self, pos_m: [f64; 2], vel_m_s: [f64; 2]) -> [f64; 2];
}

/// The true force model: the general pi-film force of the plant (per unit viscosity).
impl DamperForceModel for SfdGeometry {
    fn force_per_viscosity(&self, pos_m: [f64; 2], vel_m_s: [f64; 2]) -> [f64; 2] {
        // Outside the clearance the film force is undefined; no authority is claimed there.
        pi_film_force_n(self, 1.0, pos_m, vel_m_s).unwrap_or([0.0, 0.0])
    }
}

/// The fuzzy law's `Q` model: the core's Takagi-Sugeno coefficients (per unit viscosity and whirl rate) times the
/// journal's precession rate, rotated into the fixed frame with the core's own kinematics (f32, as on the MCU).
#[derive(Debug, Clone, Copy)]
pub struct FuzzyDamper<const R: usize> {
    pub ts: TsModel<R>,
    pub geometry: CoreGeometry,
}

impl<const R: usize> DamperForceModel for FuzzyDamper<R> {
    fn force_per_viscosity(&self, pos_m: [f64; 2], vel_m_s: [f64; 2]) -> [f64; 2] {
        let p = [pos_m[0] as f32, pos_m[1] as f32];
        let v = [vel_m_s[0] as f32, vel_m_s[1] as f32];
        let Some(kin) = Kinematics::new(&self.geometry, p, v) else {
            return [0.0, 0.0];
        };
        let (br, bt) = self.ts.per_whirl(kin.eps);
        let f = kin.to_xy(br * kin.whirl_rad_s, bt * kin.whirl_rad_s);
        if f[0].is_finite() && f[1].is_finite() {
            [f[0] as f64, f[1] as f64]
        } else {
            [0.0, 0.0]
        }
    }
}

/// A full-state law driving the plant from its true state (host only).
pub struct ReferenceCommander<M: DamperForceModel> {
    pub law: ReferenceLaw,
    rows: DiscRows,
    /// The nominal model's unbalance and foundation (what the law believes).
    forces: RotorForces,
    damper_model: M,
    disc_dofs: [usize; 2],
    damper_dofs: [usize; 2],
    actuator: NominalActuator,
    /// `|Q|` below which the law claims no authority and commands no current.
    pub q_min: f64,
    /// External forces scratch `(dof, N)`.
    scratch: Vec<(usize, f64)>,
}

impl<M: DamperForceModel> ReferenceCommander<M> {
    /// `forces` and `rows` describe the nominal model; `disc_node`, `damper_node` are 1-based.
    pub fn new(
        law: ReferenceLaw,
        rows: DiscRows,
        forces: RotorForces,
        damper_model: M,
        disc_node: usize,
        damper_node: usize,
        actuator: NominalActuator,
    ) -> Self {
        ReferenceCommander {
            law,
            rows,
            forces,
            damper_model,
            disc_dofs: xy_dofs(disc_node),
            damper_dofs: xy_dofs(damper_node),
            actuator,
            q_min: 0.0,
            scratch: Vec::with_capacity(8),
        }
    }

    /// Disc kinematics of the plant's true state under this law's model.
    pub fn kinematics<P: SilPlant + ?Sized>(&mut self, plant: &P) -> DiscKinematics {
        let (q, v) = (plant.displacements_m(), plant.velocities_m_s());
        let speed = plant.speed_rad_s();
        self.scratch.clear();
        let fu = self.forces.unbalance.force_n(plant.spin_angle_rad(), speed, plant.spin_accel_rad_s2());
        let ud = xy_dofs(self.forces.unbalance.node);
        self.scratch.extend([(ud[0], fu[0]), (ud[1], fu[1])]);
        for fnd in &self.forces.foundations {
            let d = xy_dofs(fnd.node);
            let f = fnd.force_n([q[d[0]], q[d[1]]]);
            self.scratch.extend([(d[0], f[0]), (d[1], f[1])]);
        }
        let acc0 = self.rows.free_acc(q, v, speed, &self.scratch);
        let (dx, dy) = (self.damper_dofs[0], self.damper_dofs[1]);
        let b_force = self.damper_model.force_per_viscosity([q[dx], q[dy]], [v[dx], v[dy]]);
        let (ix, iy) = (self.disc_dofs[0], self.disc_dofs[1]);
        DiscKinematics {
            pos_m: [q[ix], q[iy]],
            vel_m_s: [v[ix], v[iy]],
            acc0_m_s2: acc0,
            acc_per_mu: self.rows.acc_from_damper_force(b_force),
        }
    }
}

impl<P: SilPlant + ?Sized, M: DamperForceModel> Commander<P> for ReferenceCommander<M> {
    fn command_a(&mut self, _: &Measurement, plant: &P) -> Result<Option<f64>, SilError> {
        let kin = self.kinematics(plant);
        let current = match self.law.viscosity_demand(&kin, self.q_min) {
            Some(mu) => self.actuator.current_for_a(mu),
            None => 0.0,
        };
        Ok(Some(current))
    }
}

fn sgn(s: f64) -> f64 {
    if s > 0.0 {
        1.0
    } else if s < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference laws are the core's formulas in f64 on the true state: fed the same kinematics, the core's FL
    /// and SMC (f32, regularised authority division) give the reference's demand to f32 precision wherever the
    /// authority is well above `q_min`, and both give nothing where it is zero.
    #[test]
    fn reference_laws_equal_the_core_laws_on_the_same_inputs() {
        use controller_core::law::{ControlLaw, FeedbackLinearization, LawInput, SlidingMode};
        use controller_core::model::Estimate;
        let g = LawGains::default();
        let mut seed = 11u64;
        let mut u = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut compared = 0;
        for _ in 0..400 {
            let (r, th, w) = (80e-6 + 80e-6 * u(), 6.3 * u(), 104.7 * (1.0 + 0.5 * u()));
            let pos = [r * th.cos(), r * th.sin()];
            let vel = [-w * pos[1] + 5e-3 * u(), w * pos[0] + 5e-3 * u()];
            let acc = [-w * w * pos[0] + 2.0 * u(), -w * w * pos[1] + 2.0 * u()];
            let gf = [[-20.0 + 4.0 * u(), 3.0 * u()], [3.0 * u(), -20.0 + 4.0 * u()]];
            let b = [-vel[0] * 200.0 * (1.0 + 0.3 * u()), -vel[1] * 200.0 * (1.0 + 0.3 * u())];
            let f32x2 = |v: [f64; 2]| [v[0] as f32, v[1] as f32];
            let input = LawInput {
                est: Estimate {
                    disc_pos_m: f32x2(pos),
                    disc_vel_m_s: f32x2(vel),
                    disc_acc_m_s2: f32x2(acc),
                    disc_acc_per_force: [f32x2(gf[0]), f32x2(gf[1])],
                    ..Estimate::default()
                },
                b_mrsfd_n_per_pa_s: f32x2(b),
                ..LawInput::default()
            };
            // the reference from the f32-rounded values, so only the arithmetic differs
            let back = |v: [f32; 2]| [f64::from(v[0]), f64::from(v[1])];
            let (gb, bb) = (input.est.disc_acc_per_force, back(input.b_mrsfd_n_per_pa_s));
            let gb = [back(gb[0]), back(gb[1])];
            let kin = DiscKinematics {
                pos_m: back(input.est.disc_pos_m),
                vel_m_s: back(input.est.disc_vel_m_s),
                acc0_m_s2: back(input.est.disc_acc_m_s2),
                acc_per_mu: [gb[0][0] * bb[0] + gb[0][1] * bb[1], gb[1][0] * bb[0] + gb[1][1] * bb[1]],
            };
            for kind in [LawKind::FeedbackLinearization, LawKind::SlidingMode] {
                let (reference, q_min) = ReferenceLaw::from_core(kind, &g).expect("a full-state twin");
                let core = match kind {
                    LawKind::FeedbackLinearization => FeedbackLinearization::new(&g).viscosity_demand(&input),
                    _ => SlidingMode::new(&g).viscosity_demand(&input),
                };
                let Some(want) = reference.viscosity_demand(&kin, q_min) else { continue };
                if f64::from(core.q).abs() < 100.0 * q_min {
                    continue;
                }
                let got = f64::from(core.viscosity_pa_s);
                assert!((got - want).abs() <= 2e-3 * want.abs().max(1e-3), "{kind:?}: core {got} vs reference {want}");
                compared += 1;
            }
        }
        assert!(compared > 500, "{compared} comparisons with authority");
        // no authority: the core fades to nothing, the reference refuses
        let none = LawInput::default();
        assert_eq!(FeedbackLinearization::new(&g).viscosity_demand(&none).viscosity_pa_s, 0.0);
        let (fl, q_min) = ReferenceLaw::from_core(LawKind::FeedbackLinearization, &g).unwrap();
        let zero = DiscKinematics { pos_m: [0.0; 2], vel_m_s: [0.0; 2], acc0_m_s2: [0.0; 2], acc_per_mu: [0.0; 2] };
        assert_eq!(fl.viscosity_demand(&zero, q_min), None);
    }

    fn spd(n: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        let mut r = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let a = DMatrix::from_fn(n, n, |_, _| r());
        &a * a.transpose() + DMatrix::identity(n, n) * n as f64
    }

    #[test]
    fn precomputed_rows_match_a_direct_solve() {
        let n = 12;
        let (m, k, c) = (spd(n, 1), spd(n, 2), spd(n, 3) * 0.01);
        let g0 = spd(n, 4) + DMatrix::from_fn(n, n, |i, j| (i as f64) - 2.0 * (j as f64));
        let g = &g0 - g0.transpose();
        let rows = DiscRows::from_dense(&m, &k, &c, &g, [4, 5], [8, 9], None).unwrap();
        // Keeping every mode reproduces the exact inverse.
        let all = DiscRows::from_dense(&m, &k, &c, &g, [4, 5], [8, 9], Some(n)).unwrap();
        for i in 0..2 {
            for (a, b) in rows.w[i].iter().zip(&all.w[i]) {
                assert!((a - b).abs() < 1e-10 * rows.w[i].iter().fold(0.0f64, |m, v| m.max(v.abs())));
            }
        }
        let q = DVector::from_fn(n, |i, _| (i as f64 * 0.37).sin() * 1e-4);
        let v = DVector::from_fn(n, |i, _| (i as f64 * 0.71).cos() * 1e-2);
        let speed = 104.7;
        let mut f = DVector::zeros(n);
        f[4] = 0.3;
        f[1] = -0.2;
        f[8] = 1.5;
        f[9] = -0.7;
        let rhs = &f - &k * &q - &c * &v - (&g * &v) * speed;
        let a = m.clone().lu().solve(&rhs).unwrap();
        let a0 = rows.free_acc(q.as_slice(), v.as_slice(), speed, &[(4, 0.3), (1, -0.2)]);
        let ad = rows.acc_from_damper_force([1.5, -0.7]);
        for i in 0..2 {
            let got = a0[i] + ad[i];
            assert!((got - a[4 + i]).abs() < 1e-12 * a[4 + i].abs().max(1.0), "{got} vs {}", a[4 + i]);
        }
    }

    /// A smooth non-circular disc path with a known `a = a0 + b mu`: the P, Q formulas must reproduce the second
    /// derivative of `rho` and of `r` taken by central differences.
    #[test]
    fn p_and_q_match_finite_differences_of_the_outputs() {
        let path = |t: f64| [1e-4 * (3.0 * t).cos() + 2e-5 * (7.0 * t).sin(), 0.8e-4 * (3.0 * t).sin() + 1e-5];
        let h = 1e-4;
        let t = 0.37;
        let d1 = |t: f64| {
            let (a, b) = (path(t + h), path(t - h));
            [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)]
        };
        let (p0, pp, pm) = (path(t), path(t + h), path(t - h));
        let acc = [(pp[0] - 2.0 * p0[0] + pm[0]) / (h * h), (pp[1] - 2.0 * p0[1] + pm[1]) / (h * h)];
        // Split the acceleration arbitrarily into a0 + b mu with mu = 0.2.
        let b = [3e-4, -1e-4];
        let mu = 0.2;
        let kin = DiscKinematics {
            pos_m: p0,
            vel_m_s: d1(t),
            acc0_m_s2: [acc[0] - b[0] * mu, acc[1] - b[1] * mu],
            acc_per_mu: b,
        };
        let rho = |t: f64| {
            let p = path(t);
            p[0] * p[0] + p[1] * p[1]
        };
        let r = |t: f64| rho(t).sqrt();
        let fd2 = |f: &dyn Fn(f64) -> f64| (f(t + h) - 2.0 * f(t) + f(t - h)) / (h * h);
        let (_, _, p, q) = kin.rho_p_q();
        let want = fd2(&rho);
        assert!((p + q * mu - want).abs() < 1e-5 * want.abs(), "rho'': {} vs {want}", p + q * mu);
        let (_, _, p, q) = kin.radius_p_q().unwrap();
        let want = fd2(&r);
        assert!((p + q * mu - want).abs() < 1e-4 * want.abs(), "r'': {} vs {want}", p + q * mu);
    }

    #[test]
    fn demands_close_the_loop_as_designed_and_refuse_without_authority() {
        let kin = DiscKinematics {
            pos_m: [1e-4, 5e-5],
            vel_m_s: [-5e-3, 1e-2],
            acc0_m_s2: [-1.0, -0.4],
            acc_per_mu: [-2.0, 0.5],
        };
        let (rho, rho_d, p, q) = kin.rho_p_q();
        let mu = ReferenceLaw::fl_default().viscosity_demand(&kin, 0.0).unwrap();
        assert!((p + q * mu - (500.0 * -rho - 1000.0 * rho_d)).abs() < 1e-9 * p.abs());
        let (r, r_d, p, q) = kin.radius_p_q().unwrap();
        let mu = ReferenceLaw::smc_default().viscosity_demand(&kin, 0.0).unwrap();
        let s = -r + 100.0 * -r_d;
        assert!((p + q * mu - (100.0 * -r_d + 2.41 * s.signum())).abs() < 1e-9 * p.abs());
        assert!(ReferenceLaw::fuzzy_default().viscosity_demand(&kin, 1e6).is_none());
        let centre = DiscKinematics { pos_m: [0.0, 0.0], ..kin };
        assert!(ReferenceLaw::smc_default().viscosity_demand(&centre, 0.0).is_none());
    }
}
