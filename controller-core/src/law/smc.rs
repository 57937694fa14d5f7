//! Sliding-mode law on `y = sqrt(rho)` (paper Eqs. 20-30, with the corrected Eqs. 23-24 of `errata.md` section 6).
//!
//! `y_ddot = P + Q u + d` with `P = (x'^2 + y'^2 + x a0x + y a0y) / y - (x x' + y y')^2 / y^3` and
//! `Q = (x, y) . G B_MRSFD / y`. Sliding variable `s = e + k e_dot`, `e = r_c - y`; demand (Eq. 29)
//! `u = (v2 - P + eta sgn(s)) / Q` with `v2 = k e_dot` (Eq. 30), implemented as written in the paper with Table 4's
//! `k = 100`, `eta = 2.41`. With `boundary_m > 0`, `sgn(s)` is replaced by `sat(s / boundary_m)` against chattering.

use super::{authority_divide, finite_demand, switching, ControlLaw, Demand, DiscTerms, LawGains, LawInput};

/// Sliding-mode law on the disc radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingMode {
    pub k: f32,
    pub eta: f32,
    pub r_c_m: f32,
    pub boundary_m: f32,
    pub q_min: f32,
}

impl SlidingMode {
    pub fn new(g: &LawGains) -> Self {
        SlidingMode { k: g.smc_k, eta: g.smc_eta, r_c_m: g.smc_r_c_m, boundary_m: g.smc_boundary_m, q_min: g.y_q_min }
    }
}

impl ControlLaw for SlidingMode {
    fn viscosity_demand(&mut self, input: &LawInput) -> Demand {
        let t = DiscTerms::new(input, input.b_mrsfd_n_per_pa_s);
        let e = self.r_c_m - t.r;
        let e_dot = -t.r_dot;
        let s = e + self.k * e_dot;
        let v2 = self.k * e_dot;
        let num = v2 - t.p_r + self.eta * switching(s, self.boundary_m);
        finite_demand(authority_divide(num, t.q_r, self.q_min), s, t.q_r)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::orbit_input;
    use super::*;

    #[test]
    fn switching_term_moves_the_demand_by_eta_over_q() {
        // a negligible regulariser, so the demand is the exact inverse
        let g = LawGains { y_q_min: 1e-9, ..LawGains::default() };
        let mut law = SlidingMode::new(&g);
        let mut inp = orbit_input(1.0e-4, 0.3, 104.72, 9000.0);
        inp.est.disc_vel_m_s[0] += 2e-3; // moving out: e_dot < 0, s < 0
        let d = law.viscosity_demand(&inp);
        assert!(d.s < 0.0);
        let t = DiscTerms::new(&inp, inp.b_mrsfd_n_per_pa_s);
        let v2 = -100.0 * t.r_dot;
        let achieved = t.p_r + t.q_r * d.viscosity_pa_s;
        assert!((achieved - (v2 - 2.41)).abs() < 1e-3 * (v2.abs() + 2.41), "{achieved}");
        // with a wide boundary layer the switching term shrinks to eta * s / width
        let width = 100.0 * d.s.abs();
        let mut bl = SlidingMode::new(&LawGains { smc_boundary_m: width, ..g });
        let d2 = bl.viscosity_demand(&inp);
        let achieved2 = t.p_r + t.q_r * d2.viscosity_pa_s;
        assert!((achieved2 - (v2 + 2.41 * d.s / width)).abs() < 1e-3 * (v2.abs() + 2.41));
    }

    #[test]
    fn sliding_variable_uses_the_radius() {
        let mut law = SlidingMode::new(&LawGains { smc_r_c_m: 5e-5, ..LawGains::default() });
        let inp = orbit_input(1.0e-4, 2.0, 104.72, 104.72 * 104.72);
        let d = law.viscosity_demand(&inp);
        // circular orbit: e_dot = 0, so s = e = r_c - r
        assert!((d.s - (5e-5 - 1e-4)).abs() < 1e-9, "{}", d.s);
    }
}
