//! Control laws: from the state estimate to a plastic-viscosity demand.
//!
//! Law selection and gains are plain data ([`LawKind`], [`LawGains`]) so that a config frame can carry them.
//! Defaults are the paper's Tables 3-5.

pub use mrsfd_protocol::law::{LawGains, LawKind, LIMIT_GAIN_MAX, LIMIT_R_SET_MAX_M};

mod fl;
mod fuzzy;
mod limit;
mod onoff;
mod passive;
mod schedule;
mod smc;

pub use fl::FeedbackLinearization;
pub use fuzzy::FuzzyLaw;
pub use limit::{Limit, MAX_WINDOW_PERIODS};
pub use onoff::OnOff;
pub use passive::Passive;
pub use schedule::{Schedule, ScheduleLimit, SpeedSchedule, SCHEDULE_MAX_POINTS};
pub use smc::SlidingMode;

use crate::fuzzy::TsModel;

use crate::actuator::ViscosityMap;
use crate::damper::{self, Kinematics, SfdGeometry};
use crate::model::{Estimate, ReducedModel};

/// Below this disc radius the `y = sqrt(rho)` laws use this radius instead (their `P` has a `1/r` term); it is
/// five times below the probe noise (0.5 um RMS), so it only matters where the direction of `x` is noise anyway.
pub const RADIUS_FLOOR_M: f32 = 1.0e-7;

/// What every law sees: the estimate plus the damper force per unit viscosity at the estimated damper state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawInput {
    pub est: Estimate,
    /// `B_MRSFD` at the estimated damper position and velocity, N/(Pa s).
    pub b_mrsfd_n_per_pa_s: [f32; 2],
    /// Damper kinematics (eccentricity, whirl rate, direction); `None` if the estimate is not finite.
    pub damper: Option<Kinematics>,
    /// Measured shaft speed, rad/s (the scheduled laws' input).
    pub speed_rad_s: f32,
}

impl LawInput {
    /// Law input from an estimate and the damper geometry.
    ///
    /// `film_damping_in_model_ns_m` is the linear film damping the model's `a_d` already contains at the damper
    /// (see [`crate::model`]): the estimate's zero-input acceleration includes `-c v_damper` through it, which is
    /// added back here so that `P` is the acceleration with zero film force and `Q` multiplies the whole film force.
    pub fn from_estimate(est: &Estimate, geom: &SfdGeometry, film_damping_in_model_ns_m: f32) -> Self {
        let mut est = *est;
        let c = film_damping_in_model_ns_m;
        let [vx, vy] = est.damper_vel_m_s;
        let g = est.disc_acc_per_force;
        est.disc_acc_m_s2[0] += c * (g[0][0] * vx + g[0][1] * vy);
        est.disc_acc_m_s2[1] += c * (g[1][0] * vx + g[1][1] * vy);
        let damper = Kinematics::new(geom, est.damper_pos_m, est.damper_vel_m_s);
        LawInput {
            est,
            b_mrsfd_n_per_pa_s: damper::force_per_viscosity_of(geom, damper.as_ref(), est.damper_vel_m_s),
            damper,
            speed_rad_s: 0.0,
        }
    }

    /// The same input at the measured shaft speed `speed_rad_s`.
    pub fn at_speed(self, speed_rad_s: f32) -> Self {
        LawInput { speed_rad_s, ..self }
    }

    /// Law input for the state `x` of any reduced model (`film_damping_in_model_ns_m` as in
    /// [`Self::from_estimate`]).
    pub fn from_model<const N: usize>(
        model: &ReducedModel<N>,
        x: &nalgebra::SVector<f32, N>,
        geom: &SfdGeometry,
        film_damping_in_model_ns_m: f32,
    ) -> Self {
        Self::from_estimate(&model.estimate(x), geom, film_damping_in_model_ns_m)
    }

    /// Disc acceleration per unit viscosity produced by a damper force `b` (N/(Pa s)): `G b`.
    pub fn disc_acc_per_viscosity(&self, b: [f32; 2]) -> [f32; 2] {
        let g = self.est.disc_acc_per_force;
        [g[0][0] * b[0] + g[0][1] * b[1], g[1][0] * b[0] + g[1][1] * b[1]]
    }
}

/// A law's output for one period (before the semi-active clip).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Demand {
    /// Demanded plastic viscosity, Pa s; always finite (may be outside what the fluid can do).
    pub viscosity_pa_s: f32,
    /// The law's error signal (`s` for SMC), for diagnostics.
    pub s: f32,
    /// The law's authority `Q`, for diagnostics.
    pub q: f32,
}

/// A control law: estimate in, viscosity demand out.
pub trait ControlLaw {
    /// The demand for this period. Must be finite for any input, finite or not.
    fn viscosity_demand(&mut self, input: &LawInput) -> Demand;

    /// Forget internal state (after a fault).
    fn reset(&mut self) {}
}

/// The semi-active clip: a demand below `mu_f` means no current, above `mu_max` full current.
///
/// The one law that integrates ([`Limit`]) clamps its own integrator to `[0, I_max]`, so nothing winds up against
/// this clip; the observer is fed the viscosity actually applied
/// (from the measured coil current), not the demand.
pub fn semi_active_current_a(map: &ViscosityMap, demand: &Demand) -> f32 {
    map.current_a(demand.viscosity_pa_s)
}

/// `num / q`, regularised: `num q / (q^2 + q_min^2)`.
///
/// Equal to `num / q` to within `(q_min/q)^2` when `|q| >> q_min`, continuous through `q = 0`, where it is 0 (so the
/// demand falls to "no current" when the damper has no authority, instead of flipping between the clip limits on
/// the sign of a noise-sized `q`). Non-finite results give 0.
pub fn authority_divide(num: f32, q: f32, q_min: f32) -> f32 {
    let u = num * q / (q * q + q_min * q_min);
    if u.is_finite() {
        u
    } else {
        0.0
    }
}

/// `sgn(s)` with `sgn(0) = 0`, or the boundary-layer saturation `sat(s / width)` when `width > 0`.
pub fn switching(s: f32, width: f32) -> f32 {
    if width > 0.0 {
        (s / width).clamp(-1.0, 1.0)
    } else if s > 0.0 {
        1.0
    } else if s < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Disc output terms shared by the laws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DiscTerms {
    /// `rho = x^2 + y^2`, m^2.
    pub rho: f32,
    /// `rho_dot = 2 (x x' + y y')`, m^2/s.
    pub rho_dot: f32,
    /// `rho_ddot` with zero damper force: `2 (x'^2 + y'^2 + x a0x + y a0y)` (corrected Eq. 16).
    pub p_rho: f32,
    /// `rho_ddot` per unit viscosity: `2 (x, y) . G B` (corrected Eq. 17).
    pub q_rho: f32,
    /// `r = sqrt(rho)` floored at [`RADIUS_FLOOR_M`].
    pub r: f32,
    /// `r_dot = rho_dot / (2 r)`.
    pub r_dot: f32,
    /// `r_ddot` with zero damper force: `P_rho / (2r) - rho_dot^2 / (4 r^3)` (corrected Eqs. 23-24).
    pub p_r: f32,
    /// `r_ddot` per unit viscosity: `Q_rho / (2 r)` (Eq. 25).
    pub q_r: f32,
}

impl DiscTerms {
    /// Terms for a damper force per unit viscosity `b` (the model's `B_MRSFD` or the TS estimate of it).
    pub fn new(input: &LawInput, b: [f32; 2]) -> Self {
        let [x, y] = input.est.disc_pos_m;
        let [vx, vy] = input.est.disc_vel_m_s;
        let [ax, ay] = input.est.disc_acc_m_s2;
        let [gx, gy] = input.disc_acc_per_viscosity(b);
        let rho = x * x + y * y;
        let rho_dot = 2.0 * (x * vx + y * vy);
        let p_rho = 2.0 * (vx * vx + vy * vy + x * ax + y * ay);
        let q_rho = 2.0 * (x * gx + y * gy);
        // a plain comparison, not `f32::max` (a call to `fmaxf` on the M4): the same for every input, NaN included
        let r = crate::fmath::sqrt(rho);
        let r = if r > RADIUS_FLOOR_M { r } else { RADIUS_FLOOR_M };
        let two_r = 2.0 * r;
        let r_dot = rho_dot / two_r;
        let p_r = p_rho / two_r - r_dot * r_dot / r;
        let q_r = q_rho / two_r;
        DiscTerms { rho, rho_dot, p_rho, q_rho, r, r_dot, p_r, q_r }
    }
}

/// A demand that is finite whatever happened upstream (NaN estimate, overflow): non-finite becomes 0.
pub(crate) fn finite_demand(viscosity_pa_s: f32, s: f32, q: f32) -> Demand {
    let f = |v: f32| if v.is_finite() { v } else { 0.0 };
    Demand { viscosity_pa_s: f(viscosity_pa_s), s: f(s), q: f(q) }
}

/// The registry's dispatch: every law, each with its own state, so switching law never reuses another law's
/// state. A new law is a variant of [`LawKind`] (its name there), a file here, and a field and an arm below; the
/// compiler points at each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawSet<const R: usize> {
    pub fl: FeedbackLinearization,
    pub smc: SlidingMode,
    pub fuzzy: FuzzyLaw<R>,
    pub passive: Passive,
    pub onoff: OnOff,
    pub limit: Limit,
    pub schedule: Schedule,
    pub schedule_limit: ScheduleLimit,
}

impl<const R: usize> LawSet<R> {
    pub fn new(g: &LawGains, map: ViscosityMap, ts: TsModel<R>, table: SpeedSchedule) -> Self {
        LawSet {
            fl: FeedbackLinearization::new(g),
            smc: SlidingMode::new(g),
            fuzzy: FuzzyLaw::new(g, ts),
            passive: Passive::new(g, map),
            onoff: OnOff::new(g, map),
            limit: Limit::new(g, map),
            schedule: Schedule::new(table, map),
            schedule_limit: ScheduleLimit::new(g, table, map),
        }
    }

    fn law(&mut self, kind: LawKind) -> &mut dyn ControlLaw {
        match kind {
            LawKind::Passive => &mut self.passive,
            LawKind::OnOff => &mut self.onoff,
            LawKind::FeedbackLinearization => &mut self.fl,
            LawKind::SlidingMode => &mut self.smc,
            LawKind::Fuzzy => &mut self.fuzzy,
            LawKind::Limit => &mut self.limit,
            LawKind::Schedule => &mut self.schedule,
            LawKind::ScheduleLimit => &mut self.schedule_limit,
        }
    }

    /// The demand of law `kind`.
    pub fn demand(&mut self, kind: LawKind, input: &LawInput) -> Demand {
        self.law(kind).viscosity_demand(input)
    }

    /// Resets every law's state.
    pub fn reset(&mut self) {
        self.fl.reset();
        self.smc.reset();
        self.fuzzy.reset();
        self.passive.reset();
        self.onoff.reset();
        self.limit.reset();
        self.schedule.reset();
        self.schedule_limit.reset();
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::*;
    use proptest::prelude::*;

    /// Any f32 including NaN, infinities, subnormals and realistic rotor magnitudes.
    pub fn any_f32() -> impl Strategy<Value = f32> {
        prop_oneof![
            Just(f32::NAN),
            Just(f32::INFINITY),
            Just(f32::NEG_INFINITY),
            Just(0.0f32),
            Just(-0.0f32),
            Just(f32::MIN_POSITIVE / 4.0),
            Just(f32::MAX),
            -1e-3f32..1e-3f32,
            -1e2f32..1e2f32,
            any::<f32>(),
        ]
    }

    pub fn any_pair() -> impl Strategy<Value = [f32; 2]> {
        [any_f32(), any_f32()]
    }

    prop_compose! {
        pub fn any_input()(p in any_pair(), v in any_pair(), a in any_pair(), g0 in any_pair(), g1 in any_pair(),
                           dp in any_pair(), dv in any_pair(), b in any_pair(),
                           kin in proptest::option::of((any_f32(), any_f32(), any_pair())), w in any_f32()) -> LawInput {
            LawInput {
                est: Estimate {
                    disc_pos_m: p, disc_vel_m_s: v, disc_acc_m_s2: a, disc_acc_per_force: [g0, g1],
                    damper_pos_m: dp, damper_vel_m_s: dv,
                },
                b_mrsfd_n_per_pa_s: b,
                damper: kin.map(|(eps, whirl_rad_s, e_r)| Kinematics { eps, whirl_rad_s, e_r }),
                speed_rad_s: w,
            }
        }
    }

    /// A realistic input: disc on a circular forward orbit of radius `r` at `omega`, damper at the disc.
    pub fn orbit_input(r: f32, phi: f32, omega: f32, acc_scale: f32) -> LawInput {
        let (s, c) = libm::sincosf(phi);
        let pos = [r * c, r * s];
        let vel = [-r * omega * s, r * omega * c];
        let est = Estimate {
            disc_pos_m: pos,
            disc_vel_m_s: vel,
            disc_acc_m_s2: [-acc_scale * pos[0], -acc_scale * pos[1]],
            disc_acc_per_force: [[1.0, 0.0], [0.0, 1.0]],
            damper_pos_m: pos,
            damper_vel_m_s: vel,
        };
        LawInput::from_estimate(&est, &SfdGeometry::PAPER, 0.0)
    }

    fn ts2() -> crate::fuzzy::TsModel<2> {
        use crate::fuzzy::{TsModel, TsModelData, TsSystemData};
        let br = TsSystemData { center: [0.1, 0.6], sigma: [0.2, 0.2], slope: [-10.0, -400.0], offset: [0.5, 150.0] };
        let bt = TsSystemData { center: [0.1, 0.6], sigma: [0.2, 0.2], slope: [-30.0, -90.0], offset: [0.0, 20.0] };
        TsModel::from_data(&TsModelData { br, bt }).unwrap()
    }

    fn any_gains() -> impl Strategy<Value = LawGains> {
        (0.0f32..1e4, 0.0f32..1e4, 0.0f32..1e-3, 0.0f32..10.0, 0.0f32..1e-3, 0.0f32..1e-3).prop_map(
            |(k1, k2, rc, eta, bl, ton)| LawGains {
                fl_k1: k1,
                fl_k2: k2,
                fl_r_c_m: rc,
                smc_k: k2 / 10.0,
                smc_eta: eta,
                smc_r_c_m: rc,
                smc_boundary_m: bl,
                fuzzy_k: k1 / 50.0,
                fuzzy_r_c_m: rc,
                onoff_high_m: ton,
                onoff_low_m: ton / 2.0,
                passive_current_a: eta,
                limit_r_set_m: rc + 1e-6,
                limit_attack_gain: eta / 4.0,
                limit_release_gain: eta / 16.0,
                ..LawGains::default()
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        /// Every law, for any input (finite or not) and any valid gains: finite demand, current in [0, I_max].
        #[test]
        fn every_law_gives_a_finite_current_in_range(inp in any_input(), g in any_gains(), steps in 1usize..4) {
            let map = ViscosityMap::default();
            let mut laws: [&mut dyn ControlLaw; 6] = [
                &mut FeedbackLinearization::new(&g),
                &mut SlidingMode::new(&g),
                &mut FuzzyLaw::new(&g, ts2()),
                &mut Passive::new(&g, map),
                &mut OnOff::new(&g, map),
                &mut Limit::new(&g, map),
            ];
            for law in laws.iter_mut() {
                for _ in 0..steps {
                    let d = law.viscosity_demand(&inp);
                    prop_assert!(d.viscosity_pa_s.is_finite() && d.s.is_finite() && d.q.is_finite());
                    let i = semi_active_current_a(&map, &d);
                    prop_assert!(i.is_finite() && (0.0..=map.i_max_a).contains(&i), "{i}");
                }
            }
        }
    }

    #[test]
    fn regularised_division_limits() {
        assert_eq!(authority_divide(1.0, 0.0, 1e-3), 0.0);
        assert!((authority_divide(2.0, 4.0, 1e-3) - 0.5).abs() < 1e-7);
        assert!((authority_divide(-2.0, -1e-2, 1e-5) - 200.0).abs() < 1e-3);
        assert_eq!(authority_divide(f32::NAN, 1.0, 1e-3), 0.0);
        assert_eq!(authority_divide(1e30, 1e-30, 0.0), 0.0);
        // bounded by |num| / (2 q_min) for every q
        for i in -100..100 {
            let q = i as f32 * 1e-5;
            assert!(authority_divide(1.0, q, 1e-3).abs() <= 1.0 / 2e-3 * 1.0001);
        }
    }

    #[test]
    fn switching_function() {
        assert_eq!(switching(1e-9, 0.0), 1.0);
        assert_eq!(switching(-1e-9, 0.0), -1.0);
        assert_eq!(switching(0.0, 0.0), 0.0);
        assert_eq!(switching(f32::NAN, 0.0), 0.0);
        assert_eq!(switching(5e-5, 1e-4), 0.5);
        assert_eq!(switching(-1.0, 1e-4), -1.0);
    }

    #[test]
    fn disc_terms_against_finite_differences_on_an_orbit() {
        // Circular orbit of radius r: rho constant, rho_dot = 0, r_ddot = 0 when the acceleration is centripetal.
        let r = 1.2e-4f32;
        let w = 104.72f32;
        let inp = orbit_input(r, 0.4, w, w * w);
        let t = DiscTerms::new(&inp, [0.0, 0.0]);
        assert!((t.rho - r * r).abs() < 1e-6 * r * r);
        assert!(t.rho_dot.abs() < 1e-6 * r * r * w);
        // rho_ddot = 2 (v^2 - w^2 r^2) = 0 for the exact centripetal acceleration
        assert!(t.p_rho.abs() < 1e-5 * r * r * w * w, "{}", t.p_rho);
        assert!(t.p_r.abs() < 1e-5 * r * w * w);
        // a spiral: r(t) = r0 + a t^2/2 with the same angle; check r_ddot = a with acceleration from kinematics
        let (r0, rd, a, phi) = (1e-4f32, 2e-3f32, 0.7f32, 0.3f32);
        let (s, c) = libm::sincosf(phi);
        // x = r cos(phi), phi const: x'' = r'' cos(phi)
        let est = Estimate {
            disc_pos_m: [r0 * c, r0 * s],
            disc_vel_m_s: [rd * c, rd * s],
            disc_acc_m_s2: [a * c, a * s],
            disc_acc_per_force: [[2.0, 0.0], [0.0, 2.0]],
            ..Estimate::default()
        };
        let inp = LawInput { est, b_mrsfd_n_per_pa_s: [-3.0 * c, -3.0 * s], damper: None, speed_rad_s: 0.0 };
        let t = DiscTerms::new(&inp, inp.b_mrsfd_n_per_pa_s);
        assert!((t.r - r0).abs() < 1e-9 && (t.r_dot - rd).abs() < 1e-6 * rd);
        assert!((t.p_r - a).abs() < 1e-5, "{} vs {a}", t.p_r);
        // radial force -3 N/(Pa s) through G = 2: r_ddot per unit viscosity = -6
        assert!((t.q_r + 6.0).abs() < 1e-4, "{}", t.q_r);
        assert!((t.q_rho - 2.0 * r0 * -6.0).abs() < 1e-8);
    }
}
