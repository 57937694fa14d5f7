//! Feedback linearisation on `rho = x_D^2 + y_D^2` (paper Eqs. 8-19 with the factor 2 of `errata.md` section 5).
//!
//! `rho_ddot = P + Q u` with `P = 2 (x'^2 + y'^2 + x a0x + y a0y)`, `Q = 2 (x, y) . G B_MRSFD`; the demand is
//! `u = (v1 - P) / Q` (regularised, see [`super::authority_divide`]) with the PD auxiliary control
//! `v1 = k1 e + k2 e_dot`, `e = r_c^2 - rho`. `r_c` is taken as a target radius in metres (the paper's Table 3 value
//! 3e-4 "m" only makes sense as a radius; the default is 0).

use super::{authority_divide, finite_demand, ControlLaw, Demand, DiscTerms, LawGains, LawInput};

/// Feedback-linearising law on `rho`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackLinearization {
    pub k1: f32,
    pub k2: f32,
    pub r_c_m: f32,
    pub q_min: f32,
}

impl FeedbackLinearization {
    pub fn new(g: &LawGains) -> Self {
        FeedbackLinearization { k1: g.fl_k1, k2: g.fl_k2, r_c_m: g.fl_r_c_m, q_min: g.fl_q_min }
    }
}

impl ControlLaw for FeedbackLinearization {
    fn viscosity_demand(&mut self, input: &LawInput) -> Demand {
        let t = DiscTerms::new(input, input.b_mrsfd_n_per_pa_s);
        let e = self.r_c_m * self.r_c_m - t.rho;
        let e_dot = -t.rho_dot;
        let v1 = self.k1 * e + self.k2 * e_dot;
        finite_demand(authority_divide(v1 - t.p_rho, t.q_rho, self.q_min), e, t.q_rho)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::orbit_input;
    use super::*;

    #[test]
    fn demand_linearises_rho_ddot() {
        let mut law = FeedbackLinearization::new(&LawGains::default());
        // an outward spiral: the law must ask for P + Q u = v1 exactly (|Q| >> q_min)
        let mut inp = orbit_input(1.0e-4, 0.3, 104.72, 9000.0);
        inp.est.disc_vel_m_s[0] += 2e-3;
        let d = law.viscosity_demand(&inp);
        let t = DiscTerms::new(&inp, inp.b_mrsfd_n_per_pa_s);
        assert!(t.q_rho.abs() > 100.0 * law.q_min, "test needs authority: {}", t.q_rho);
        let v1 = 500.0 * (0.0 - t.rho) + 1000.0 * (-t.rho_dot);
        let achieved = t.p_rho + t.q_rho * d.viscosity_pa_s;
        assert!((achieved - v1).abs() < 1e-4 * v1.abs().max(t.p_rho.abs()), "{achieved} vs {v1}");
        assert_eq!(d.q, t.q_rho);
    }

    #[test]
    fn target_radius_is_in_metres() {
        let r_c = 1.0e-4f32;
        let g = LawGains { fl_r_c_m: r_c, ..LawGains::default() };
        let mut law = FeedbackLinearization::new(&g);
        let inp = orbit_input(r_c, 1.0, 104.72, 104.72 * 104.72);
        // on the target circle with the exact centripetal acceleration: e = e_dot = P = 0, so no demand
        let d = law.viscosity_demand(&inp);
        assert!(d.s.abs() < 1e-6 * r_c * r_c);
        assert!(d.viscosity_pa_s.abs() < 1e-3, "{}", d.viscosity_pa_s);
    }

    #[test]
    fn no_authority_means_no_demand() {
        let mut law = FeedbackLinearization::new(&LawGains::default());
        let mut inp = orbit_input(1.0e-4, 0.3, 104.72, 9000.0);
        inp.b_mrsfd_n_per_pa_s = [0.0, 0.0];
        assert_eq!(law.viscosity_demand(&inp).viscosity_pa_s, 0.0);
    }
}
