//! Test-only reference model: a Jeffcott rotor (one disc mass on a massless elastic shaft) whose disc runs in the
//! MRSFD, small enough to solve by hand, discretised exactly (ZOH by series of the augmented matrix exponential) and
//! given a steady-state filter-form Kalman gain by Riccati iteration, all in f64.
//!
//! States `[x, y, vx, vy, F_ux, F_uy]`; the disc and the damper journal are the same point, so the four probes read
//! `[x, y, x, y]`. As the exported models do, the model's `A` contains the linear film damping `c0` at `mu_f`
//! (the plant does not: it gets the full nonlinear film force), so the model input is the film force in excess
//! of `c0 v`.

use nalgebra::SMatrix;

use crate::damper::{self, SfdGeometry};
use crate::fuzzy::TsModelData;
use crate::model::ReducedModelData;

pub const N: usize = 6;

type M6 = SMatrix<f64, 6, 6>;
type B6 = SMatrix<f64, 6, 2>;

#[derive(Debug, Clone, Copy)]
pub struct Jeffcott {
    pub mass_kg: f64,
    pub stiffness_n_m: f64,
    pub damping_ns_m: f64,
    pub speed_rad_s: f32,
    pub unbalance_kg_m: f64,
    pub period_s: f32,
    pub geom: SfdGeometry,
}

impl Default for Jeffcott {
    fn default() -> Self {
        Jeffcott {
            mass_kg: 1.0,
            stiffness_n_m: 2.0e4,
            damping_ns_m: 5.0,
            speed_rad_s: 104.719_76,
            unbalance_kg_m: 1.0e-4,
            period_s: 1.0e-4,
            geom: SfdGeometry::PAPER,
        }
    }
}

fn to_f32<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> [[f32; C]; R] {
    let mut out = [[0.0f32; C]; R];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = m[(i, j)] as f32;
        }
    }
    out
}

impl Jeffcott {
    /// Linear film damping at `mu_f = 0.061 Pa s`, N s/m, contained in the model's `A`.
    pub fn film_c0_ns_m(&self) -> f64 {
        0.061 * self.geom.c0_per_viscosity_m() as f64
    }

    /// The model's continuous matrices (structural damping plus `c0`).
    pub fn continuous(&self) -> (M6, B6) {
        self.continuous_with_damping(self.damping_ns_m + self.film_c0_ns_m())
    }

    fn continuous_with_damping(&self, damping_ns_m: f64) -> (M6, B6) {
        let w = self.speed_rad_s as f64;
        let (k, c, m) = (self.stiffness_n_m / self.mass_kg, damping_ns_m / self.mass_kg, 1.0 / self.mass_kg);
        let mut a = M6::zeros();
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        a[(2, 0)] = -k;
        a[(3, 1)] = -k;
        a[(2, 2)] = -c;
        a[(3, 3)] = -c;
        a[(2, 4)] = m;
        a[(3, 5)] = m;
        // unbalance force rotates with the spin: d/dt [Fx, Fy] = Omega [-Fy, Fx]
        a[(4, 5)] = -w;
        a[(5, 4)] = w;
        let mut b = B6::zeros();
        b[(2, 0)] = m;
        b[(3, 1)] = m;
        (a, b)
    }

    /// Exact ZOH discretisation of the model.
    pub fn discrete(&self) -> (M6, B6) {
        Self::zoh(self.continuous(), self.period_s)
    }

    fn zoh((a, b): (M6, B6), period_s: f32) -> (M6, B6) {
        let mut aug = SMatrix::<f64, 8, 8>::zeros();
        aug.fixed_view_mut::<6, 6>(0, 0).copy_from(&a);
        aug.fixed_view_mut::<6, 2>(0, 6).copy_from(&b);
        let aug = aug * period_s as f64;
        let mut term = SMatrix::<f64, 8, 8>::identity();
        let mut e = SMatrix::<f64, 8, 8>::identity();
        for n in 1..30 {
            term = term * aug / n as f64;
            e += term;
        }
        (e.fixed_view::<6, 6>(0, 0).into_owned(), e.fixed_view::<6, 2>(0, 6).into_owned())
    }

    pub fn c_meas(&self) -> SMatrix<f64, 4, 6> {
        let mut c = SMatrix::<f64, 4, 6>::zeros();
        c[(0, 0)] = 1.0;
        c[(1, 1)] = 1.0;
        c[(2, 0)] = 1.0;
        c[(3, 1)] = 1.0;
        c
    }

    /// Filter-form steady-state Kalman gain by iterating the Riccati recursion.
    pub fn kalman_gain(&self) -> SMatrix<f64, 6, 4> {
        let (a, _) = self.discrete();
        let c = self.c_meas();
        let mut q = M6::zeros();
        q[(2, 2)] = 1e-6;
        q[(3, 3)] = 1e-6;
        q[(4, 4)] = 1e-1;
        q[(5, 5)] = 1e-1;
        let r = SMatrix::<f64, 4, 4>::identity() * (0.5e-6f64).powi(2);
        let mut p = M6::identity() * 1e-6;
        let mut k = SMatrix::<f64, 6, 4>::zeros();
        for _ in 0..20000 {
            let pp = a * p * a.transpose() + q;
            let s = c * pp * c.transpose() + r;
            k = pp * c.transpose() * s.try_inverse().unwrap();
            p = (M6::identity() - k * c) * pp;
        }
        k
    }

    pub fn model_data(&self) -> ReducedModelData<N> {
        let (ad, bd) = self.discrete();
        let (a, _) = self.continuous();
        let l = self.kalman_gain();
        let mut d = ReducedModelData::<N>::zeroed();
        d.period_s = self.period_s;
        d.design_speed_rad_s = self.speed_rad_s;
        d.a_d = to_f32(&ad);
        d.b_d = to_f32(&bd);
        d.c_meas = to_f32(&self.c_meas());
        d.l_gain = to_f32(&l);
        d.disc_pos[0][0] = 1.0;
        d.disc_pos[1][1] = 1.0;
        d.disc_vel[0][2] = 1.0;
        d.disc_vel[1][3] = 1.0;
        for j in 0..N {
            d.disc_acc[0][j] = a[(2, j)] as f32;
            d.disc_acc[1][j] = a[(3, j)] as f32;
        }
        d.disc_acc_per_force = [[(1.0 / self.mass_kg) as f32, 0.0], [0.0, (1.0 / self.mass_kg) as f32]];
        d.damper_pos = d.disc_pos;
        d.damper_vel = d.disc_vel;
        d
    }

    /// The true plant: structural damping only, the film force comes in through `step`.
    pub fn plant(&self) -> Plant {
        let (a, b) = Self::zoh(self.continuous_with_damping(self.damping_ns_m), self.period_s);
        let f = self.unbalance_kg_m * (self.speed_rad_s as f64).powi(2);
        let mut x = SMatrix::<f64, 6, 1>::zeros();
        x[4] = f;
        Plant { a, b, x, geom: self.geom, peak_m: 0.0 }
    }
}

/// The true (f64) plant; the damper force uses the same f32 film model as the controller.
pub struct Plant {
    a: M6,
    b: B6,
    pub x: SMatrix<f64, 6, 1>,
    geom: SfdGeometry,
    peak_m: f64,
}

impl Plant {
    pub fn probes_m(&self) -> [f32; 4] {
        [self.x[0] as f32, self.x[1] as f32, self.x[0] as f32, self.x[1] as f32]
    }

    pub fn pos_m(&self) -> [f64; 2] {
        [self.x[0], self.x[1]]
    }

    pub fn vel_m_s(&self) -> [f64; 2] {
        [self.x[2], self.x[3]]
    }

    pub fn damper_force_n(&self, mu_pa_s: f32) -> [f32; 2] {
        let p = [self.x[0] as f32, self.x[1] as f32];
        let v = [self.x[2] as f32, self.x[3] as f32];
        let f = damper::force_per_viscosity_xy(&self.geom, p, v);
        [mu_pa_s * f[0], mu_pa_s * f[1]]
    }

    /// Advances one period with the damper force held.
    pub fn step(&mut self, force_n: [f32; 2]) {
        let f = SMatrix::<f64, 2, 1>::new(force_n[0] as f64, force_n[1] as f64);
        self.x = self.a * self.x + self.b * f;
        self.peak_m = self.peak_m.max(self.radius_m());
    }

    pub fn radius_m(&self) -> f64 {
        self.x[0].hypot(self.x[1])
    }

    /// Largest radius seen since the last call.
    #[allow(dead_code)]
    pub fn take_peak_m(&mut self) -> f64 {
        core::mem::take(&mut self.peak_m)
    }
}

/// A hand-made 5-rule TS fit of the corrected coefficients on eps in [0, 0.6]: consequents are the tangent lines of
/// the true curves at the centres, so the output is nearly exact at each centre.
pub fn tangent_fit() -> TsModelData<5> {
    let g = SfdGeometry::PAPER;
    let mut d = TsModelData::<5>::zeroed();
    for i in 0..5 {
        let c = 0.15 * i as f32;
        let h = 1e-3;
        let (r0, t0) = damper::radial_tangential_per_viscosity(&g, c, 1.0);
        let (r1, t1) = damper::radial_tangential_per_viscosity(&g, c + h, 1.0);
        for (sys, v0, v1) in [(&mut d.br, r0, r1), (&mut d.bt, t0, t1)] {
            let slope = (v1 - v0) / h;
            sys.center[i] = c;
            sys.sigma[i] = 0.04;
            sys.slope[i] = slope;
            sys.offset[i] = v0 - slope * c;
        }
    }
    d
}
