//! The rig beside the rotor: the measurement chain (`[sensors]`), the damper's coil and driver (`[actuator]`) and
//! the controller (`[controller]`, with `[controller.gains]` and `[controller.supervisor]`).
//!
//! The compiled-in default rig (`rotor-default.toml`) holds every value, so each constant of the sensor chain and
//! the actuator has exactly one source; the `Default` impls here read it. The design step turns these sections
//! into the controller's configuration ([`ControllerSpec::controller_config`]), the SIL plant uses the sensor and
//! actuator sections for its models of the probes, ADC, driver and fluid.

use controller_core::actuator::ViscosityMap;
use controller_core::law::{LawGains, LawKind};
use controller_core::supervisor::{usable_probe_range_m, SupervisorConfig};
use serde::{Deserialize, Serialize};

use crate::bounds::{
    Num, SpecError, ADC_BITS, ADC_RANGE, COIL_INDUCTANCE, COIL_LAG, COIL_RESISTANCE, COMMAND_TIMEOUT, CURRENT_NOISE,
    CURRENT_SENSE, FLUID_LAG, I_MAX, K_MU, PROBE_NOISE, PROBE_RANGE, PROBE_SENSITIVITY, SUP_CROSS_BLOCK,
    SUP_CROSS_FLOOR, SUP_CROSS_RATIO, SUP_CURRENT_MARGIN, SUP_CURRENT_TRACKING, SUP_CURRENT_WINDOW, SUP_MAX_MISSING,
    SUP_PROBE_JUMP, SUP_PROBE_STUCK, SUP_PROBE_STUCK_SPEED, SUP_RECOVERY, SUP_RESYNC, SUP_SAFE_CURRENT_MIN,
    SUP_SPEED_MAX, SUP_SPEED_RATE, SUP_SPEED_TOLERANCE, SUP_WATCHDOG,
};

/// Probe, ADC and shunt settings (API 670 class eddy-current probes, an AD7606 class ADC in the default rig).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSettings {
    /// Probe sensitivity, V per m (the default rig: 7.87 V/mm).
    pub probe_sensitivity_v_per_m: f64,
    /// Linear probe range, +- m.
    pub probe_range_m: f64,
    /// White probe noise, RMS, m.
    pub probe_noise_rms_m: f64,
    /// ADC resolution in bits.
    pub adc_bits: u32,
    /// ADC input range, +- V.
    pub adc_range_v: f64,
    /// Coil-current sense gain into the same ADC, V per A.
    pub current_sense_v_per_a: f64,
    /// White current-sense noise, RMS, A.
    pub current_noise_rms_a: f64,
    /// Node (1-based) of the disc probe pair; absent: the first disc's node (`[disc]` or the first `[[discs]]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disc_probe_node: Option<usize>,
}

impl SensorSettings {
    pub fn validate(&self) -> Result<(), SpecError> {
        PROBE_SENSITIVITY.check(self.probe_sensitivity_v_per_m)?;
        PROBE_RANGE.check(self.probe_range_m)?;
        PROBE_NOISE.check(self.probe_noise_rms_m)?;
        ADC_BITS.check_count(self.adc_bits as usize)?;
        ADC_RANGE.check(self.adc_range_v)?;
        CURRENT_SENSE.check(self.current_sense_v_per_a)?;
        CURRENT_NOISE.check(self.current_noise_rms_a)
    }

    /// One ADC LSB in volts (bipolar converter spanning `2 * adc_range_v`).
    pub fn adc_lsb_v(&self) -> f64 {
        2.0 * self.adc_range_v / (1u64 << self.adc_bits) as f64
    }

    /// The probe range the supervisor should enforce behind this chain, m (the core's [`usable_probe_range_m`]:
    /// below the ADC rail, so a saturated channel is out of range).
    pub fn supervisor_probe_range_m(&self) -> f64 {
        f64::from(usable_probe_range_m(
            self.probe_range_m as f32,
            self.adc_range_v as f32,
            self.probe_sensitivity_v_per_m as f32,
        ))
    }

    /// RMS of a probe reading's measurement error, m: the probe noise and the ADC's quantisation (LSB / sqrt(12)).
    pub fn probe_error_rms_m(&self) -> f64 {
        let q_m = self.adc_lsb_v() / self.probe_sensitivity_v_per_m / 12f64.sqrt();
        self.probe_noise_rms_m.hypot(q_m)
    }
}

/// The damper's coil, its current driver and the fluid's response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSettings {
    /// Viscosity gain of the fluid, `mu = mu_f + k_mu I`, Pa s per A.
    pub k_mu_pa_s_per_a: f64,
    /// Current limit of the driver, A.
    pub i_max_a: f64,
    /// Coil resistance, ohm: the energy cost of a law is `I^2 R`.
    pub coil_resistance_ohm: f64,
    /// Coil inductance, H; the current-controlled driver hides it behind `coil_lag_s`.
    pub coil_inductance_h: f64,
    /// Closed-loop current-driver time constant, s.
    pub coil_lag_s: f64,
    /// MR fluid response time constant, s.
    pub fluid_lag_s: f64,
    /// Consecutive control periods without a valid actuator frame after which the driver applies
    /// `safe_current_a` (its command watchdog). 1 ..= 1000.
    pub command_timeout_periods: u32,
    /// Current of the safe state, A, within `[0, i_max_a]`: the driver's after its watchdog trips and the
    /// controller's supervisor's on a fault, so a dead reply path and a controller fault leave the damper alike.
    pub safe_current_a: f64,
}

impl ActuatorSettings {
    /// The paper's instant actuator: same map, no lags.
    pub fn paper(self) -> Self {
        ActuatorSettings { coil_lag_s: 0.0, fluid_lag_s: 0.0, ..self }
    }

    pub fn validate(&self) -> Result<(), SpecError> {
        K_MU.check(self.k_mu_pa_s_per_a)?;
        I_MAX.check(self.i_max_a)?;
        COIL_RESISTANCE.check(self.coil_resistance_ohm)?;
        COIL_INDUCTANCE.check(self.coil_inductance_h)?;
        COIL_LAG.check(self.coil_lag_s)?;
        FLUID_LAG.check(self.fluid_lag_s)?;
        COMMAND_TIMEOUT.check_count(self.command_timeout_periods as usize)?;
        if !(self.safe_current_a.is_finite() && (0.0..=self.i_max_a).contains(&self.safe_current_a)) {
            return Err(SpecError::invalid(
                "actuator.safe_current_a",
                Num(self.safe_current_a),
                format!("a finite number in [0, {}] A (0 to actuator.i_max_a)", Num(self.i_max_a)),
            ));
        }
        Ok(())
    }

    /// The current-to-viscosity map of this actuator on a fluid of field-off viscosity `mu_f_pa_s`.
    pub fn viscosity_map(&self, mu_f_pa_s: f64) -> ViscosityMap {
        ViscosityMap {
            mu_f_pa_s: mu_f_pa_s as f32,
            k_mu_pa_s_per_a: self.k_mu_pa_s_per_a as f32,
            i_max_a: self.i_max_a as f32,
        }
    }
}

/// The supervisor's limits a rig sets. The rest of [`SupervisorConfig`] follows from other sections: the probe
/// range from `[sensors]`, the current limit and safe current from `[actuator]`, the frame period from
/// `[controller].period_us`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorLimits {
    pub speed_max_rad_s: f32,
    pub current_margin_a: f32,
    /// The build's floor for the safe current: a config frame may not set the safe current below it.
    pub safe_current_min_a: f32,
    pub watchdog_periods: u32,
    pub max_missing_frames: u32,
    pub recovery_frames: u32,
    pub speed_rate_max_rad_s2: f32,
    pub speed_tolerance_rad_s: f32,
    pub probe_jump_max_m: f32,
    pub probe_stuck_frames: u32,
    pub probe_stuck_min_speed_rad_s: f32,
    pub current_window_periods: u32,
    pub current_tracking_a: f32,
    pub resync_frames: u32,
    /// The cross-check of the probes through the model (optional in a rig file: the core's defaults).
    #[serde(default = "default_cross_check_ratio_max")]
    pub cross_check_ratio_max: f32,
    #[serde(default = "default_cross_check_floor_m")]
    pub cross_check_floor_m: f32,
    #[serde(default = "default_cross_check_block_periods")]
    pub cross_check_block_periods: u32,
}

fn default_cross_check_ratio_max() -> f32 {
    SupervisorConfig::default().cross_check_ratio_max
}

fn default_cross_check_floor_m() -> f32 {
    SupervisorConfig::default().cross_check_floor_m
}

fn default_cross_check_block_periods() -> u32 {
    SupervisorConfig::default().cross_check_block_periods
}

impl SupervisorLimits {
    pub fn validate(&self) -> Result<(), SpecError> {
        SUP_SPEED_MAX.check(f64::from(self.speed_max_rad_s))?;
        SUP_CURRENT_MARGIN.check(f64::from(self.current_margin_a))?;
        SUP_SAFE_CURRENT_MIN.check(f64::from(self.safe_current_min_a))?;
        SUP_WATCHDOG.check_count(self.watchdog_periods as usize)?;
        SUP_MAX_MISSING.check_count(self.max_missing_frames as usize)?;
        SUP_RECOVERY.check_count(self.recovery_frames as usize)?;
        SUP_SPEED_RATE.check(f64::from(self.speed_rate_max_rad_s2))?;
        SUP_SPEED_TOLERANCE.check(f64::from(self.speed_tolerance_rad_s))?;
        SUP_PROBE_JUMP.check(f64::from(self.probe_jump_max_m))?;
        SUP_PROBE_STUCK.check_count(self.probe_stuck_frames as usize)?;
        SUP_PROBE_STUCK_SPEED.check(f64::from(self.probe_stuck_min_speed_rad_s))?;
        SUP_CURRENT_WINDOW.check_count(self.current_window_periods as usize)?;
        SUP_CURRENT_TRACKING.check(f64::from(self.current_tracking_a))?;
        SUP_RESYNC.check_count(self.resync_frames as usize)?;
        SUP_CROSS_RATIO.check(f64::from(self.cross_check_ratio_max))?;
        SUP_CROSS_FLOOR.check(f64::from(self.cross_check_floor_m))?;
        SUP_CROSS_BLOCK.check_count(self.cross_check_block_periods as usize)
    }
}

/// `[controller]`: which law runs, its gains, the control period and the supervisor's limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// The law the controller starts with: one of [`LawKind::NAMES`].
    pub law: String,
    /// Control period, us (the design's observer is discretised for it).
    pub period_us: f64,
    /// Gains of every law (SI; field names carry the units).
    pub gains: LawGains,
    pub supervisor: SupervisorLimits,
}

/// Shortest and longest control period accepted, us.
pub const PERIOD_US_RANGE: (f64, f64) = (10.0, 100_000.0);

impl ControllerSpec {
    /// The start law.
    pub fn law_kind(&self) -> Result<LawKind, SpecError> {
        LawKind::from_name(&self.law).ok_or_else(|| {
            SpecError::invalid("controller.law", &self.law, format!("one of {}", LawKind::NAMES.join(", ")))
        })
    }

    pub fn period_s(&self) -> f64 {
        self.period_us / 1e6
    }
}
