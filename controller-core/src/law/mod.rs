//! Control laws: from the state estimate to a plastic-viscosity demand.
//!
//! Law selection and gains are plain data ([`LawKind`], [`LawGains`]) so that a config frame can carry them.
//! Defaults are the paper's Tables 3-5.

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use crate::{check_non_negative, check_positive, ParamError};

/// Which law drives the coil.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize)]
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
}

/// Gains of every law (SI). Defaults: paper Tables 3 (FL), 4 (SMC), 5 (fuzzy); baselines and guards are ours.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, MaxSize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LawGains {
    /// FL proportional gain on `e = r_c^2 - rho`, 1/s^2 (Table 3: 500).
    pub fl_k1: f32,
    /// FL derivative gain, 1/s (Table 3: 1000).
    pub fl_k2: f32,
    /// FL target radius, m (`rho_c = r_c^2`; default 0, see the README on Table 3's 3e-4).
    pub fl_r_c_m: f32,
    /// FL authority below which the demand fades to "no current", (m^2/s^2)/(Pa s).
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
    /// SMC and fuzzy authority below which the demand fades to "no current", (m/s^2)/(Pa s).
    pub y_q_min: f32,
    /// Passive law coil current, A (default 0: the paper's uncontrolled `I = 0` reference).
    pub passive_current_a: f32,
    /// On-off law: full current once the disc radius exceeds this, m.
    pub onoff_high_m: f32,
    /// On-off law: no current once the disc radius falls below this, m (<= `onoff_high_m`).
    pub onoff_low_m: f32,
}

impl Default for LawGains {
    fn default() -> Self {
        LawGains {
            fl_k1: 500.0,
            fl_k2: 1000.0,
            fl_r_c_m: 0.0,
            fl_q_min: 1.0e-7,
            smc_k: 100.0,
            smc_eta: 2.41,
            smc_r_c_m: 0.0,
            smc_boundary_m: 0.0,
            fuzzy_k: 10.0,
            fuzzy_r_c_m: 0.0,
            y_q_min: 0.03,
            passive_current_a: 0.0,
            onoff_high_m: 50.0e-6,
            onoff_low_m: 30.0e-6,
        }
    }
}

impl LawGains {
    /// Checks signs and finiteness of every gain; names the first bad field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_non_negative("fl_k1", self.fl_k1)?;
        check_non_negative("fl_k2", self.fl_k2)?;
        check_non_negative("fl_r_c_m", self.fl_r_c_m)?;
        check_positive("fl_q_min", self.fl_q_min)?;
        check_non_negative("smc_k", self.smc_k)?;
        check_non_negative("smc_eta", self.smc_eta)?;
        check_non_negative("smc_r_c_m", self.smc_r_c_m)?;
        check_non_negative("smc_boundary_m", self.smc_boundary_m)?;
        check_non_negative("fuzzy_k", self.fuzzy_k)?;
        check_non_negative("fuzzy_r_c_m", self.fuzzy_r_c_m)?;
        check_positive("y_q_min", self.y_q_min)?;
        check_non_negative("passive_current_a", self.passive_current_a)?;
        check_non_negative("onoff_low_m", self.onoff_low_m)?;
        check_non_negative("onoff_high_m", self.onoff_high_m)?;
        if self.onoff_low_m > self.onoff_high_m {
            return Err(ParamError { field: "onoff_low_m", expected: "<= onoff_high_m" });
        }
        Ok(())
    }
}
