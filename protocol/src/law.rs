//! The law selection and every law's gains: plain data a config frame carries (the laws themselves live in
//! controller-core's `law`).

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use crate::{check_non_negative, check_positive, ParamError};

/// Which law drives the coil.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum LawKind {
    /// Constant current (`LawGains::passive_current_a`).
    #[default]
    Passive = 0,
    /// Full current above a disc radius, none below another (hysteresis).
    OnOff = 1,
    /// Feedback linearisation on `rho = x^2 + y^2` (Eqs. 8-19, factor 2 restored).
    FeedbackLinearization = 2,
    /// Sliding mode on `y = sqrt(rho)` (Eqs. 20-30, corrected Eqs. 23-24).
    SlidingMode = 3,
    /// Feedback linearisation on `y` with `Q` from the Takagi-Sugeno damper model (Eqs. 33-35).
    Fuzzy = 4,
    /// Vibration limit: holds the per-revolution maximum disc radius at `limit_r_set_m` with the least current.
    Limit = 5,
    /// Speed schedule: the design's least current for the orbit limit at the measured speed.
    Schedule = 6,
    /// The speed schedule as feedforward with the limit regulator as trim.
    ScheduleLimit = 7,
}

impl LawKind {
    /// Every law, in wire order (tests and fuzz targets that must cover each one iterate this).
    pub const ALL: [LawKind; 8] = [
        LawKind::Passive,
        LawKind::OnOff,
        LawKind::FeedbackLinearization,
        LawKind::SlidingMode,
        LawKind::Fuzzy,
        LawKind::Limit,
        LawKind::Schedule,
        LawKind::ScheduleLimit,
    ];

    /// The law's name in rig files, CLI flags and reports (the one map between names and kinds).
    pub const fn name(self) -> &'static str {
        match self {
            LawKind::Passive => "passive",
            LawKind::OnOff => "on-off",
            LawKind::FeedbackLinearization => "fl",
            LawKind::SlidingMode => "smc",
            LawKind::Fuzzy => "fuzzy",
            LawKind::Limit => "limit",
            LawKind::Schedule => "schedule",
            LawKind::ScheduleLimit => "schedule-limit",
        }
    }

    /// Whether the law holds the disc's orbit at `limit_r_set_m` (the schedule is designed for that limit too), so
    /// reports judge it against the setpoint.
    pub const fn holds_limit(self) -> bool {
        matches!(self, LawKind::Limit | LawKind::Schedule | LawKind::ScheduleLimit)
    }

    /// Whether the law needs the design's speed schedule.
    pub const fn needs_schedule(self) -> bool {
        matches!(self, LawKind::Schedule | LawKind::ScheduleLimit)
    }

    /// Every name, in wire order.
    pub const NAMES: [&'static str; LawKind::ALL.len()] = {
        let mut n = [""; LawKind::ALL.len()];
        let mut i = 0;
        while i < n.len() {
            n[i] = LawKind::ALL[i].name();
            i += 1;
        }
        n
    };

    /// The law of a name (exact match), `None` for any other string.
    pub fn from_name(name: &str) -> Option<LawKind> {
        LawKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Gains of every law (SI). Defaults: paper Tables 3 (FL), 4 (SMC), 5 (fuzzy); baselines and guards are ours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields)]
pub struct LawGains {
    /// FL proportional gain on `e = r_c^2 - rho`, 1/s^2 (Table 3: 500).
    pub fl_k1: f32,
    /// FL derivative gain, 1/s (Table 3: 1000).
    pub fl_k2: f32,
    /// FL target radius, m (`rho_c = r_c^2`; default 0, see the README on Table 3's 3e-4).
    pub fl_r_c_m: f32,
    /// FL authority below which the demand fades to "no current", (m^2/s^2)/(Pa s). Default about 1e-3 of the
    /// authority on the default rotor's 1000 rpm orbit (`Q_rho` ~ 6e-5), so it changes nothing there.
    pub fl_q_min: f32,
    /// SMC sliding-surface and auxiliary gain `k` (Table 4: 100).
    pub smc_k: f32,
    /// SMC switching gain `eta`, m/s^2 (Table 4: 2.41).
    pub smc_eta: f32,
    /// SMC target radius, m (Table 4: 0).
    pub smc_r_c_m: f32,
    /// SMC boundary layer half-width on `s`, m; 0 = the paper's `sgn`.
    pub smc_boundary_m: f32,
    /// Fuzzy-law auxiliary gain `k` (Table 5: 10).
    pub fuzzy_k: f32,
    /// Fuzzy-law target radius, m (Table 5: 0).
    pub fuzzy_r_c_m: f32,
    /// SMC and fuzzy authority below which the demand fades to "no current", (m/s^2)/(Pa s). Default about 1e-3
    /// of the authority on the default rotor's 1000 rpm orbit (`Q_y` ~ 0.3).
    pub y_q_min: f32,
    /// Passive law coil current, A (default 0: the paper's uncontrolled `I = 0` reference).
    pub passive_current_a: f32,
    /// On-off law: full current once the disc radius exceeds this, m.
    pub onoff_high_m: f32,
    /// On-off law: no current once the disc radius falls below this, m (<= `onoff_high_m`).
    pub onoff_low_m: f32,
    /// Limit law: the maximum disc orbit radius to hold, m.
    pub limit_r_set_m: f32,
    /// Limit law: exponent `g` of the per-revolution viscosity update `mu <- mu (envelope / r_set)^g` while the
    /// envelope is above the setpoint (dimensionless; 1 = a Newton step where the radius goes as 1 / viscosity).
    pub limit_attack_gain: f32,
    /// Limit law: the same exponent below the setpoint (<= `limit_attack_gain`: current comes off slowly, so
    /// envelope noise cannot make it chatter).
    pub limit_release_gain: f32,
    /// Limit law: the rotor's own damping expressed as film viscosity, Pa s; the update multiplies the total
    /// `mu + limit_base_viscosity_pa_s` (see `law::Limit`).
    pub limit_base_viscosity_pa_s: f32,
}

impl Default for LawGains {
    fn default() -> Self {
        LawGains {
            fl_k1: 500.0,
            fl_k2: 1000.0,
            fl_r_c_m: 0.0,
            fl_q_min: 5.0e-8,
            smc_k: 100.0,
            smc_eta: 2.41,
            smc_r_c_m: 0.0,
            smc_boundary_m: 0.0,
            fuzzy_k: 10.0,
            fuzzy_r_c_m: 0.0,
            y_q_min: 3.0e-4,
            passive_current_a: 0.0,
            onoff_high_m: 50.0e-6,
            onoff_low_m: 30.0e-6,
            limit_r_set_m: 80.0e-6,
            limit_attack_gain: 0.5,
            limit_release_gain: 0.25,
            limit_base_viscosity_pa_s: 0.25,
        }
    }
}

/// `Ok` when `value` is finite, not negative and at most `max`; else an error naming `field` with `expected`.
#[inline(never)]
fn at_most(field: &'static str, value: f32, max: f32, expected: &'static str) -> Result<(), ParamError> {
    check_non_negative(field, value)?;
    if value > max {
        return Err(ParamError { field, expected });
    }
    Ok(())
}

/// Largest accepted limit setpoint, m: far beyond any squeeze-film clearance, so only a unit mistake hits it.
pub const LIMIT_R_SET_MAX_M: f32 = 0.01;
/// Largest accepted limit gain: with the one-revolution delay of the envelope the loop is unstable well before it.
pub const LIMIT_GAIN_MAX: f32 = 4.0;

impl LawGains {
    /// Every gain, in declaration order: the order of the wire (the config frame's encoder writes them so, and its
    /// test against postcard, with a different value in each, holds the order).
    pub fn in_order(&self) -> [f32; 18] {
        [
            self.fl_k1,
            self.fl_k2,
            self.fl_r_c_m,
            self.fl_q_min,
            self.smc_k,
            self.smc_eta,
            self.smc_r_c_m,
            self.smc_boundary_m,
            self.fuzzy_k,
            self.fuzzy_r_c_m,
            self.y_q_min,
            self.passive_current_a,
            self.onoff_high_m,
            self.onoff_low_m,
            self.limit_r_set_m,
            self.limit_attack_gain,
            self.limit_release_gain,
            self.limit_base_viscosity_pa_s,
        ]
    }

    /// The gains from [`Self::in_order`]'s array.
    pub fn from_order(g: [f32; 18]) -> Self {
        let [fl_k1, fl_k2, fl_r_c_m, fl_q_min, smc_k, smc_eta, smc_r_c_m, smc_boundary_m, fuzzy_k, fuzzy_r_c_m, y_q_min, passive_current_a, onoff_high_m, onoff_low_m, limit_r_set_m, limit_attack_gain, limit_release_gain, limit_base_viscosity_pa_s] =
            g;
        LawGains {
            fl_k1,
            fl_k2,
            fl_r_c_m,
            fl_q_min,
            smc_k,
            smc_eta,
            smc_r_c_m,
            smc_boundary_m,
            fuzzy_k,
            fuzzy_r_c_m,
            y_q_min,
            passive_current_a,
            onoff_high_m,
            onoff_low_m,
            limit_r_set_m,
            limit_attack_gain,
            limit_release_gain,
            limit_base_viscosity_pa_s,
        }
    }

    /// Checks signs and finiteness of every gain; names the first bad field.
    #[inline(never)]
    #[cold]
    pub fn validate(&self) -> Result<(), ParamError> {
        // Upper ends: far beyond any useful setting, so that only a unit or sign mistake (or a hostile frame) hits
        // them, and every product the laws form stays finite in f32.
        at_most("fl_k1", self.fl_k1, 1.0e9, "0..=1e9 1/s^2 (a natural frequency beyond any sampled loop's)")?;
        at_most("fl_k2", self.fl_k2, 1.0e5, "0..=1e5 1/s")?;
        at_most("fl_r_c_m", self.fl_r_c_m, LIMIT_R_SET_MAX_M, "0..=0.01 m")?;
        check_positive("fl_q_min", self.fl_q_min)?;
        at_most("fl_q_min", self.fl_q_min, 1.0e6, "> 0 and <= 1e6")?;
        at_most("smc_k", self.smc_k, 1.0e4, "0..=1e4")?;
        at_most("smc_eta", self.smc_eta, 1.0e6, "0..=1e6")?;
        at_most("smc_r_c_m", self.smc_r_c_m, LIMIT_R_SET_MAX_M, "0..=0.01 m")?;
        at_most("smc_boundary_m", self.smc_boundary_m, LIMIT_R_SET_MAX_M, "0..=0.01 m")?;
        at_most("fuzzy_k", self.fuzzy_k, 1.0e4, "0..=1e4")?;
        at_most("fuzzy_r_c_m", self.fuzzy_r_c_m, LIMIT_R_SET_MAX_M, "0..=0.01 m")?;
        check_positive("y_q_min", self.y_q_min)?;
        at_most("y_q_min", self.y_q_min, 1.0e6, "> 0 and <= 1e6")?;
        // the upper end of the passive current is the actuator's I_max, checked where it is known
        check_non_negative("passive_current_a", self.passive_current_a)?;
        at_most("onoff_low_m", self.onoff_low_m, LIMIT_R_SET_MAX_M, "0..=0.01 m")?;
        at_most("onoff_high_m", self.onoff_high_m, LIMIT_R_SET_MAX_M, "0..=0.01 m")?;
        if self.onoff_low_m > self.onoff_high_m {
            return Err(ParamError { field: "onoff_low_m", expected: "<= onoff_high_m" });
        }
        check_positive("limit_r_set_m", self.limit_r_set_m)?;
        if self.limit_r_set_m > LIMIT_R_SET_MAX_M {
            return Err(ParamError { field: "limit_r_set_m", expected: "<= 0.01 m" });
        }
        check_non_negative("limit_attack_gain", self.limit_attack_gain)?;
        if self.limit_attack_gain > LIMIT_GAIN_MAX {
            return Err(ParamError { field: "limit_attack_gain", expected: "<= 4" });
        }
        check_non_negative("limit_release_gain", self.limit_release_gain)?;
        if self.limit_release_gain > self.limit_attack_gain {
            return Err(ParamError { field: "limit_release_gain", expected: "<= limit_attack_gain" });
        }
        check_positive("limit_base_viscosity_pa_s", self.limit_base_viscosity_pa_s)?;
        at_most("limit_base_viscosity_pa_s", self.limit_base_viscosity_pa_s, 100.0, "> 0 and <= 100 Pa s")?;
        Ok(())
    }
}
