//! Coil current <-> MR fluid plastic viscosity.
//!
//! Linear map `mu_p(I) = mu_f + k_mu I` for `0 <= I <= I_max` (`rotor-default.md`, after the paper's ref. [16]).
//! The inverse saturates at both ends: the damper is semi-active, so a demand below `mu_f` (what the fluid gives with
//! no field) means "no current", and a demand above `mu_p(I_max)` means full current. Every current this module
//! returns is finite and inside `[0, I_max]`, whatever the input.

use crate::{check_non_negative, check_positive, ParamError};

/// Viscosity-current map of the MR fluid and coil.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ViscosityMap {
    /// Viscosity with no current (Newtonian fluid viscosity), Pa s.
    pub mu_f_pa_s: f32,
    /// Viscosity gained per ampere, Pa s / A.
    pub k_mu_pa_s_per_a: f32,
    /// Largest coil current, A.
    pub i_max_a: f32,
}

impl Default for ViscosityMap {
    /// The default actuator: `mu_f = 0.061 Pa s`, `k_mu = 0.25 Pa s/A`, `I_max = 2 A`.
    fn default() -> Self {
        ViscosityMap { mu_f_pa_s: 0.061, k_mu_pa_s_per_a: 0.25, i_max_a: 2.0 }
    }
}

/// Clamps `current_a` into `[0, i_max_a]`; NaN (and a non-finite or negative `i_max_a`) give 0.
pub fn clamp_current_a(current_a: f32, i_max_a: f32) -> f32 {
    let top = if i_max_a.is_finite() && i_max_a > 0.0 { i_max_a } else { 0.0 };
    if current_a >= top {
        top
    } else if current_a > 0.0 {
        current_a
    } else {
        // negative, NaN
        0.0
    }
}

impl ViscosityMap {
    /// Checks `mu_f >= 0`, `k_mu > 0`, `I_max > 0` (all finite).
    pub fn validate(&self) -> Result<(), ParamError> {
        check_non_negative("mu_f_pa_s", self.mu_f_pa_s)?;
        check_positive("k_mu_pa_s_per_a", self.k_mu_pa_s_per_a)?;
        check_positive("i_max_a", self.i_max_a)
    }

    /// Largest viscosity the fluid reaches, `mu_f + k_mu I_max`, Pa s.
    pub fn mu_max_pa_s(&self) -> f32 {
        self.mu_f_pa_s + self.k_mu_pa_s_per_a * self.i_max_a
    }

    /// Viscosity at coil current `current_a` (the current is first clamped into `[0, I_max]`).
    pub fn viscosity_pa_s(&self, current_a: f32) -> f32 {
        self.mu_f_pa_s + self.k_mu_pa_s_per_a * clamp_current_a(current_a, self.i_max_a)
    }

    /// Coil current giving `viscosity_pa_s`, saturated into `[0, I_max]`; NaN gives 0 (no current).
    pub fn current_a(&self, viscosity_pa_s: f32) -> f32 {
        let excess_pa_s = viscosity_pa_s - self.mu_f_pa_s;
        if excess_pa_s.is_nan() || excess_pa_s <= 0.0 {
            return 0.0;
        }
        clamp_current_a(excess_pa_s / self.k_mu_pa_s_per_a, self.i_max_a)
    }

    /// Clips a viscosity demand to what the fluid can do, `[mu_f, mu_max]`; NaN gives `mu_f`.
    pub fn clip_viscosity_pa_s(&self, viscosity_pa_s: f32) -> f32 {
        self.viscosity_pa_s(self.current_a(viscosity_pa_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_inside_range() {
        let m = ViscosityMap::default();
        assert!((m.mu_max_pa_s() - 0.561).abs() < 1e-6);
        for i in 0..=200 {
            let current = i as f32 * 0.01;
            let mu = m.viscosity_pa_s(current);
            assert!((mu - (0.061 + 0.25 * current)).abs() < 1e-6);
            assert!((m.current_a(mu) - current).abs() < 1e-5, "{current}");
        }
    }

    #[test]
    fn saturates_at_both_ends() {
        let m = ViscosityMap::default();
        assert_eq!(m.current_a(0.0), 0.0);
        assert_eq!(m.current_a(0.061), 0.0);
        assert_eq!(m.current_a(-5.0), 0.0);
        assert_eq!(m.current_a(0.561), 2.0);
        assert_eq!(m.current_a(100.0), 2.0);
        assert_eq!(m.current_a(f32::INFINITY), 2.0);
        assert_eq!(m.current_a(f32::NEG_INFINITY), 0.0);
        assert_eq!(m.current_a(f32::NAN), 0.0);
        assert_eq!(m.viscosity_pa_s(-1.0), 0.061);
        assert_eq!(m.viscosity_pa_s(9.0), m.mu_max_pa_s());
        assert_eq!(m.viscosity_pa_s(f32::NAN), 0.061);
        assert_eq!(m.clip_viscosity_pa_s(0.01), 0.061);
        assert_eq!(m.clip_viscosity_pa_s(1.0), m.mu_max_pa_s());
    }

    #[test]
    fn broken_parameters_are_reported_and_still_never_give_bad_current() {
        let bad = ViscosityMap { mu_f_pa_s: 0.061, k_mu_pa_s_per_a: 0.0, i_max_a: 2.0 };
        assert_eq!(bad.validate().unwrap_err().field, "k_mu_pa_s_per_a");
        assert_eq!(bad.current_a(0.3), 2.0);
        let bad = ViscosityMap { mu_f_pa_s: 0.061, k_mu_pa_s_per_a: 0.25, i_max_a: f32::NAN };
        assert_eq!(bad.validate().unwrap_err().field, "i_max_a");
        assert_eq!(bad.current_a(0.3), 0.0);
        let bad = ViscosityMap { mu_f_pa_s: -1.0, ..ViscosityMap::default() };
        assert_eq!(bad.validate().unwrap_err().field, "mu_f_pa_s");
    }
}
