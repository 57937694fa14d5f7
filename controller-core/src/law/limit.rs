//! Vibration-limit regulator: holds the disc's maximum orbit radius at `r_set` with the least coil current.
//!
//! Why a slowly moving, nearly constant current: in steady synchronous whirl the damping the film gives follows the
//! mean viscosity, hence the mean current, while the coil power follows the mean of `I^2 >= (mean I)^2`. Any
//! modulation at 1x or 2x buys the same mean damping for more power, so the cheapest way to hold a radius is the
//! constant current that gives it, and the law is built to converge to one:
//!
//! - the measured quantity is the per-revolution envelope (maximum) of the estimated disc radius, not the
//!   instantaneous radius, so the 1x/2x shape of the orbit never reaches the coil;
//! - the revolution is counted on the estimated whirl angle of the disc (the signed sum of its angle increments
//!   reaching 2 pi), which needs neither the keyphasor nor the control period, and is a whirl cycle for any whirl
//!   direction; a window closes after at most [`MAX_WINDOW_PERIODS`] periods when the orbit does not go round the
//!   origin (a tiny or offset orbit);
//! - once per window the viscosity, not the current, is the integrator, and the total damping moves
//!   multiplicatively: `(mu + mu_b) <- (mu + mu_b) (env / r_set)^g`, where `mu_b` is the rest of the rotor's
//!   damping expressed as film viscosity. Near a resonance the orbit radius goes as 1 / damping, so this is a
//!   Newton step scaled by `g` whatever the operating point and the unbalance. Measured on the default rotor (fixed
//!   currents, fitted as `r ~ 1 / (I + a)`): `a` = 0.4 .. 0.65 A at 1180 rpm, 0.9 .. 1.6 A at 1000 rpm, i.e.
//!   `mu_b` = 0.05 .. 0.35 Pa s; the default 0.25 Pa s keeps the loop gain within 0.8 .. 1.5 g, and without it the
//!   step from 0 A (a base of `mu_f` alone) was five times too slow in a run-up. `g` is `attack` when the envelope is above `r_set`
//!   (vibration grows fast, e.g. after an unbalance change) and `release` below it (current comes off slowly, so
//!   envelope noise cannot make it chatter);
//! - fast attack inside a revolution: a sudden rise (an unbalance change at a well-damped speed doubles the orbit
//!   within one revolution) cannot wait for the window to close, so as soon as the running maximum passes the
//!   level already answered in this window by [`INTRA_ATTACK_STEP`] (and is above `r_set`), the attack update for
//!   that rise is applied at once, with [`INTRA_ATTACK_GAIN_FACTOR`] times the attack gain (a rise of more than
//!   5 % inside a revolution is a disturbance change, not envelope noise); the close of the window then applies
//!   only what is left. Near the setpoint (within 5 %) only the window's own update acts, so the steady loop keeps
//!   its quiet gain: measured, the unbalance-x2 step at 1000 rpm peaks at 159.6 um instead of 163.3 um with the
//!   same steady power (`host-sim step --unbalance-factor 2 --at-s 2.5 --duration-s 5 --limit-um 110`);
//! - anti-windup: the integrator itself is clamped to `[0, I_max]`, so a setpoint below what `I_max` reaches
//!   parks at `I_max` and comes off it at the first window below `r_set`, and a setpoint above the uncontrolled
//!   orbit parks at 0 A.

use super::{finite_demand, ControlLaw, Demand, LawGains, LawInput};
use crate::actuator::ViscosityMap;

/// Longest envelope window, periods (0.2 s at the default 100 us period: one revolution at 300 rpm).
pub const MAX_WINDOW_PERIODS: u32 = 2000;

const TAU: f32 = core::f32::consts::TAU;

/// Envelope ratios below this count as this (one window can at most divide the viscosity by `1/RATIO_FLOOR^g`).
const RATIO_FLOOR: f32 = 0.1;

/// Relative rise of the running maximum over the level already answered that triggers an attack inside a window.
pub const INTRA_ATTACK_STEP: f32 = 0.05;

/// The intra-window attack's exponent is this times `attack_gain`: a rise of more than [`INTRA_ATTACK_STEP`] inside
/// one revolution is a disturbance change, not envelope noise, so it is answered harder than the once-per-window
/// regulation (which keeps `attack_gain`, so the steady loop stays as quiet as before).
pub const INTRA_ATTACK_GAIN_FACTOR: f32 = 2.0;

/// A sum of f32 angle increments may land just short of 2 pi on a full turn; a window closes this close to it.
const TURN_ROUNDING_RAD: f32 = 1.0e-3;

/// The limit law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    pub r_set_m: f32,
    /// Exponent `g` of the viscosity update per window when the envelope is above `r_set`.
    pub attack_gain: f32,
    /// Exponent `g` of the viscosity update per window when the envelope is below `r_set`.
    pub release_gain: f32,
    /// `mu_b`: the rotor's own damping as film viscosity, Pa s (> 0).
    pub base_viscosity_pa_s: f32,
    pub map: ViscosityMap,
    /// The integrator, Pa s: the viscosity on top of the feedforward (none for `limit`: the viscosity itself, in
    /// `[mu_f, mu_max]`; the schedule's for `schedule-limit`); feedforward + trim is kept in `[mu_f, mu_max]`.
    trim_pa_s: f32,
    /// Where the integrator starts and returns on a reset.
    trim_start_pa_s: f32,
    /// The feedforward of the current period, Pa s.
    feedforward_pa_s: f32,
    last_pos_m: Option<[f32; 2]>,
    angle_rad: f32,
    window_max_m: f32,
    window_periods: u32,
    /// The radius up to which the rise in this window has been answered (`r_set` at the window start), m.
    answered_m: f32,
    /// Envelope of the last closed window minus `r_set`, m (the law's error signal).
    last_error_m: f32,
}

impl Limit {
    pub fn new(g: &LawGains, map: ViscosityMap) -> Self {
        Self::starting_at(g, map, map.mu_f_pa_s)
    }

    /// The regulator as a trim over a feedforward viscosity ([`Self::demand_over`]), starting at no trim.
    pub fn trim(g: &LawGains, map: ViscosityMap) -> Self {
        Self::starting_at(g, map, 0.0)
    }

    fn starting_at(g: &LawGains, map: ViscosityMap, trim_start_pa_s: f32) -> Self {
        Limit {
            r_set_m: g.limit_r_set_m,
            attack_gain: g.limit_attack_gain,
            release_gain: g.limit_release_gain,
            base_viscosity_pa_s: g.limit_base_viscosity_pa_s,
            map,
            trim_pa_s: trim_start_pa_s,
            trim_start_pa_s,
            feedforward_pa_s: 0.0,
            last_pos_m: None,
            angle_rad: 0.0,
            window_max_m: 0.0,
            window_periods: 0,
            answered_m: g.limit_r_set_m,
            last_error_m: 0.0,
        }
    }

    /// The integrator's current, A (in `[0, I_max]`).
    pub fn current_a(&self) -> f32 {
        self.map.current_a(self.viscosity_pa_s())
    }

    /// Feedforward plus trim, clipped to what the fluid can do, Pa s.
    fn viscosity_pa_s(&self) -> f32 {
        self.map.clip_viscosity_pa_s(self.feedforward_pa_s + self.trim_pa_s)
    }

    /// Multiplies the total damping by `ratio^g` (attack gain above 1, release below).
    fn update(&mut self, ratio: f32) {
        let gain = if ratio > 1.0 { self.attack_gain } else { self.release_gain };
        self.update_with(ratio, gain);
    }

    fn update_with(&mut self, ratio: f32, gain: f32) {
        let total = self.viscosity_pa_s() + self.base_viscosity_pa_s;
        // a zero envelope (disc at rest) asks for the least viscosity the map allows, at the release rate
        let next = total * crate::fmath::pow(ratio.max(RATIO_FLOOR), gain) - self.base_viscosity_pa_s;
        if next.is_finite() {
            // anti-windup: the trim never asks beyond what the fluid can add to the feedforward
            self.trim_pa_s = self.map.clip_viscosity_pa_s(next) - self.feedforward_pa_s;
        }
    }

    /// Closes the envelope window: the update for what the window's maximum asks beyond what was answered in it.
    fn close_window(&mut self) {
        let error_m = self.window_max_m - self.r_set_m;
        self.update(self.window_max_m / crate::fmath::max(self.answered_m, self.r_set_m));
        self.answered_m = self.r_set_m;
        self.last_error_m = error_m;
        self.angle_rad = 0.0;
        self.window_max_m = 0.0;
        self.window_periods = 0;
    }
}

impl Limit {
    /// The demand with `feedforward_pa_s` under the trim this period (0 for the plain `limit` law).
    pub fn demand_over(&mut self, input: &LawInput, feedforward_pa_s: f32) -> Demand {
        if feedforward_pa_s.is_finite() {
            self.feedforward_pa_s = feedforward_pa_s;
        }
        let pos = input.est.disc_pos_m;
        let r = crate::fmath::hypot(pos[0], pos[1]);
        if r.is_finite() {
            if let Some([px, py]) = self.last_pos_m {
                // the angle swept since the last period, in (-pi, pi]
                let d = crate::fmath::atan2(px * pos[1] - py * pos[0], px * pos[0] + py * pos[1]);
                if d.is_finite() {
                    self.angle_rad += d;
                }
            }
            self.last_pos_m = Some(pos);
            self.window_max_m = crate::fmath::max(self.window_max_m, r);
            self.window_periods = self.window_periods.saturating_add(1);
            let answered = crate::fmath::max(self.answered_m, self.r_set_m);
            if self.window_max_m > answered * (1.0 + INTRA_ATTACK_STEP) {
                self.update_with(self.window_max_m / answered, INTRA_ATTACK_GAIN_FACTOR * self.attack_gain);
                self.answered_m = self.window_max_m;
            }
            if libm::fabsf(self.angle_rad) >= TAU - TURN_ROUNDING_RAD {
                // keep what was swept past the full turn, so windows stay one revolution long on average
                let left = self.angle_rad - libm::copysignf(TAU, self.angle_rad);
                self.close_window();
                self.angle_rad = left;
            } else if self.window_periods >= MAX_WINDOW_PERIODS {
                self.close_window();
            }
        } else {
            // a non-finite estimate says nothing about the orbit: drop the partial window, hold the current
            self.last_pos_m = None;
            self.angle_rad = 0.0;
            self.window_max_m = 0.0;
            self.window_periods = 0;
            self.answered_m = self.r_set_m;
        }
        finite_demand(self.viscosity_pa_s(), self.last_error_m, 0.0)
    }
}

impl ControlLaw for Limit {
    fn viscosity_demand(&mut self, input: &LawInput) -> Demand {
        self.demand_over(input, 0.0)
    }

    fn reset(&mut self) {
        *self = Limit::starting_at(
            &LawGains {
                limit_r_set_m: self.r_set_m,
                limit_attack_gain: self.attack_gain,
                limit_release_gain: self.release_gain,
                limit_base_viscosity_pa_s: self.base_viscosity_pa_s,
                ..LawGains::default()
            },
            self.map,
            self.trim_start_pa_s,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::super::semi_active_current_a;
    use super::super::test_support::orbit_input;
    use super::*;

    const PER_REV: u32 = 600;

    /// A law fed a circular orbit, one sample per call, `PER_REV` samples per revolution.
    struct Drive {
        law: Limit,
        k: i64,
    }

    impl Drive {
        fn new() -> Self {
            let g = LawGains {
                limit_r_set_m: 80e-6,
                limit_attack_gain: 1.0,
                limit_release_gain: 0.25,
                ..LawGains::default()
            };
            let mut law = Limit::new(&g, ViscosityMap::default());
            // a first, negligible sample at angle 0: the next one sweeps exactly one step
            law.viscosity_demand(&orbit_input(1e-9, 0.0, 104.7, 0.0));
            Drive { law, k: 0 }
        }

        /// `revolutions` turns at radius `r` (`dir` = +1 forward, -1 backward); the last current.
        fn run(&mut self, r: f32, revolutions: u32, dir: i64) -> f32 {
            let map = self.law.map;
            let mut i = 0.0;
            for _ in 0..PER_REV * revolutions {
                self.k += dir;
                let phi = TAU * (self.k % PER_REV as i64) as f32 / PER_REV as f32;
                i = semi_active_current_a(&map, &self.law.viscosity_demand(&orbit_input(r, phi, 104.7, 0.0)));
            }
            i
        }
    }

    fn mu(d: &Drive) -> f32 {
        d.law.viscosity_pa_s()
    }

    /// The update by hand: the total damping `mu + mu_b` times `ratio^g`.
    fn updated(d: &Drive, mu: f32, ratio: f32, g: f32) -> f32 {
        let b = d.law.base_viscosity_pa_s;
        (mu + b) * ratio.powf(g) - b
    }

    #[test]
    fn one_multiplicative_update_per_revolution_with_fast_attack_and_slow_release() {
        let mut d = Drive::new();
        let mu_f = d.law.map.mu_f_pa_s;
        // 100 um against 80 um (more than INTRA_ATTACK_STEP above it) with attack 1: the total damping grows by
        // (100/80)^(2 x 1) per revolution, answered at the first sample
        d.run(100e-6, 1, 1);
        let want = updated(&d, mu_f, 1.25, INTRA_ATTACK_GAIN_FACTOR);
        assert!((mu(&d) / want - 1.0).abs() < 1e-5, "{} vs {want}", mu(&d));
        d.run(100e-6, 1, 1);
        let want = updated(&d, want, 1.25, INTRA_ATTACK_GAIN_FACTOR);
        assert!((mu(&d) / want - 1.0).abs() < 1e-5);
        assert!((d.law.last_error_m - 20e-6).abs() < 1e-9);
        assert!((d.law.current_a() - (want - mu_f) / d.law.map.k_mu_pa_s_per_a).abs() < 1e-5);
        // 60 um with release 0.25: x (60/80)^0.25 per revolution
        let want = updated(&d, mu(&d), 0.75, 0.25);
        d.run(60e-6, 1, 1);
        assert!((mu(&d) / want - 1.0).abs() < 1e-5);
        // within a revolution an elliptic orbit below the setpoint changes nothing: the coil sees a constant current
        let before = d.law.current_a();
        for k in 1..PER_REV - 1 {
            let phi = TAU * k as f32 / PER_REV as f32;
            d.law.viscosity_demand(&orbit_input(60e-6 + 20e-6 * libm::sinf(2.0 * phi), phi, 104.7, 0.0));
        }
        assert_eq!(d.law.current_a(), before);
    }

    #[test]
    fn a_sudden_rise_is_answered_inside_the_revolution_and_only_once() {
        let mut d = Drive::new();
        let mu0 = mu(&d);
        // a quarter revolution at 120 um against 80: the attack for x1.5 comes at the first sample, not at the close
        for k in 1..PER_REV as i64 / 4 {
            let phi = TAU * k as f32 / PER_REV as f32;
            d.law.viscosity_demand(&orbit_input(120e-6, phi, 104.7, 0.0));
        }
        d.k = PER_REV as i64 / 4 - 1;
        let want = updated(&d, mu0, 1.5, INTRA_ATTACK_GAIN_FACTOR);
        assert!((mu(&d) / want - 1.0).abs() < 1e-5, "{} vs {want}", mu(&d));
        // the rest of the revolution at the same radius: the close adds nothing
        d.run(120e-6, 1, 1);
        let after_close = updated(&d, want, 1.5, INTRA_ATTACK_GAIN_FACTOR);
        assert!(mu(&d) <= after_close * 1.0001, "one more window at 120 um: at most one more attack");
        assert!(mu(&d) > want, "the next window, still at 120 um, attacks again");
    }

    #[test]
    fn a_thousand_revolutions_close_a_thousand_windows() {
        let mut d = Drive::new();
        d.law.attack_gain = 1e-3;
        d.law.release_gain = 1e-3;
        d.run(100e-6, 1000, 1);
        // x 1.25^(2e-3) per window: no window lost or doubled by the rounding of the angle sum
        let want = updated(&d, d.law.map.mu_f_pa_s, 1.25, INTRA_ATTACK_GAIN_FACTOR);
        assert!((mu(&d) / want - 1.0).abs() < 2e-3, "{} vs {want}", mu(&d));
    }

    #[test]
    fn anti_windup_at_both_ends() {
        let mut d = Drive::new();
        assert_eq!(d.run(400e-6, 20, 1), 2.0, "unreachable setpoint parks at I_max");
        assert!(d.run(70e-6, 1, 1) < 2.0, "the first revolution under the setpoint takes current off");
        let mut d = Drive::new();
        assert_eq!(d.run(10e-6, 5, 1), 0.0, "setpoint above the orbit parks at 0 A");
        assert!(d.run(90e-6, 1, 1) > 0.0, "and leaves it at the first revolution above");
    }

    #[test]
    fn backward_whirl_and_orbits_that_miss_the_origin_still_close_windows() {
        let mut d = Drive::new();
        d.run(100e-6, 2, -1);
        let g = INTRA_ATTACK_GAIN_FACTOR;
        let want = updated(&d, updated(&d, d.law.map.mu_f_pa_s, 1.25, g), 1.25, g);
        assert!((mu(&d) / want - 1.0).abs() < 1e-5, "two backward revolutions");
        // a still disc off the origin sweeps no angle: windows close on the period cap. 100 um against 80: the
        // first sample attacks x1.25, the window asks nothing more, and the next window attacks again
        let mut l = Drive::new().law;
        l.reset();
        let mut inp = LawInput::default();
        inp.est.disc_pos_m = [100e-6, 0.0];
        let b = l.base_viscosity_pa_s;
        let once = (l.map.mu_f_pa_s + b) * 1.25f32.powf(INTRA_ATTACK_GAIN_FACTOR) - b;
        for _ in 0..MAX_WINDOW_PERIODS {
            l.viscosity_demand(&inp);
            assert!((l.viscosity_pa_s() / once - 1.0).abs() < 1e-5);
        }
        l.viscosity_demand(&inp);
        assert!((l.viscosity_pa_s() / ((once + b) * 1.25f32.powf(INTRA_ATTACK_GAIN_FACTOR) - b) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn non_finite_estimates_hold_the_current() {
        let mut d = Drive::new();
        d.run(100e-6, 2, 1);
        let i = d.law.current_a();
        let mut inp = LawInput::default();
        inp.est.disc_pos_m = [f32::NAN, 1.0];
        for _ in 0..5000 {
            assert!(d.law.viscosity_demand(&inp).viscosity_pa_s.is_finite());
        }
        assert_eq!(d.law.current_a(), i);
        d.law.reset();
        assert_eq!(d.law.current_a(), 0.0);
        assert_eq!((d.law.r_set_m, d.law.attack_gain, d.law.release_gain), (80e-6, 1.0, 0.25));
    }
}
