//! Fuzzy law (paper Eqs. 33-35): the `y = sqrt(rho)` linearising law `u = (v2 - P) / Q_hat`, `v2 = k e_dot`,
//! `e = r_c - y` (Table 5: `k = 10`, `r_c = 0`), where `Q_hat` uses the Takagi-Sugeno model of the damper instead of
//! the film formula: `B_hat = rotate(TS_r(eps) |omega|, TS_t(eps) omega)` at the estimated damper eccentricity,
//! whirl rate and direction. Below `damper::EPS_SMALL` the direction is unknown and `Q_hat = 0`: no demand.

use super::{authority_divide, finite_demand, ControlLaw, Demand, DiscTerms, LawGains, LawInput};
use crate::fuzzy::TsModel;

/// Fuzzy (TS-model) law on the disc radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuzzyLaw<const R: usize> {
    pub k: f32,
    pub r_c_m: f32,
    pub q_min: f32,
    pub ts: TsModel<R>,
}

impl<const R: usize> FuzzyLaw<R> {
    pub fn new(g: &LawGains, ts: TsModel<R>) -> Self {
        FuzzyLaw { k: g.fuzzy_k, r_c_m: g.fuzzy_r_c_m, q_min: g.y_q_min, ts }
    }

    /// The TS estimate of `B_MRSFD` in the fixed frame, N/(Pa s).
    pub fn b_hat(&self, input: &LawInput) -> [f32; 2] {
        match input.damper {
            Some(k) => {
                let (br, bt) = self.ts.per_whirl(k.eps);
                // TS values are at unit forward whirl: B_r scales with |omega| (always centring), B_t with omega
                k.to_xy(br * k.whirl_rad_s.abs(), bt * k.whirl_rad_s)
            }
            None => [0.0, 0.0],
        }
    }
}

impl<const R: usize> ControlLaw for FuzzyLaw<R> {
    fn viscosity_demand(&mut self, input: &LawInput) -> Demand {
        let t = DiscTerms::new(input, self.b_hat(input));
        let e = self.r_c_m - t.r;
        let e_dot = -t.r_dot;
        let v2 = self.k * e_dot;
        finite_demand(authority_divide(v2 - t.p_r, t.q_r, self.q_min), e, t.q_r)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::orbit_input;
    use super::*;
    use crate::damper::{radial_tangential_per_viscosity, SfdGeometry};
    use crate::fuzzy::{TsModelData, TsSystemData};

    /// A one-rule TS model that is exact at `eps0` (tangent line of the film coefficients).
    fn one_rule(eps0: f32) -> TsModel<1> {
        let g = SfdGeometry::PAPER;
        let h = 1e-3;
        let (r0, t0) = radial_tangential_per_viscosity(&g, eps0, 1.0);
        let (r1, t1) = radial_tangential_per_viscosity(&g, eps0 + h, 1.0);
        let sys = |v0: f32, v1: f32| {
            let slope = (v1 - v0) / h;
            TsSystemData { center: [eps0], sigma: [0.1], slope: [slope], offset: [v0 - slope * eps0] }
        };
        TsModel::from_data(&TsModelData { br: sys(r0, r1), bt: sys(t0, t1) }).unwrap()
    }

    #[test]
    fn exact_ts_model_reproduces_the_film_force_and_the_linearising_demand() {
        let inp = orbit_input(1.0e-4, 0.8, 104.72, 9000.0);
        let law = FuzzyLaw::new(&LawGains { y_q_min: 1e-9, ..LawGains::default() }, one_rule(0.1));
        let b_hat = law.b_hat(&inp);
        let b = inp.b_mrsfd_n_per_pa_s;
        assert!((b_hat[0] - b[0]).abs() < 1e-3 * b[0].abs().max(b[1].abs()), "{b_hat:?} vs {b:?}");
        assert!((b_hat[1] - b[1]).abs() < 1e-3 * b[0].abs().max(b[1].abs()));
        let mut law = law;
        let mut inp2 = inp;
        inp2.est.disc_vel_m_s[1] -= 1e-3;
        let d = law.viscosity_demand(&inp2);
        let t = DiscTerms::new(&inp2, law.b_hat(&inp2));
        let achieved = t.p_r + t.q_r * d.viscosity_pa_s;
        let v2 = 10.0 * -t.r_dot;
        assert!((achieved - v2).abs() < 1e-3 * (v2.abs() + t.p_r.abs()), "{achieved} vs {v2}");
    }

    #[test]
    fn unknown_damper_direction_means_no_demand() {
        let mut inp = orbit_input(1.0e-4, 0.8, 104.72, 9000.0);
        inp.damper = None;
        let mut law = FuzzyLaw::new(&LawGains::default(), one_rule(0.1));
        assert_eq!(law.viscosity_demand(&inp).viscosity_pa_s, 0.0);
    }
}
