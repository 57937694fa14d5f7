//! What a rig value may be: every range check of the spec and the CLI names one constant here, so each limit has
//! one source, and the error that names the field. The rig sections (`rig`) and the spec (`spec`) both check
//! against these; this module imports neither.

/// Why a spec could not be read or is not physically meaningful.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// The TOML text does not parse or does not match the schema (unknown key, wrong type). The message from the
    /// TOML parser names the key and the line.
    #[error("rotor spec TOML: {0}")]
    Parse(String),
    /// A value is out of its allowed range.
    #[error("invalid `{field}` = {value}: expected {expected}")]
    Invalid { field: String, value: String, expected: String },
}

impl SpecError {
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        SpecError::Invalid { field: field.into(), value: value.to_string(), expected: expected.into() }
    }
}

/// A closed range `[min, max]` one value must lie in: a rig field of the spec or a command-line flag. Every
/// range check of the spec and the CLI goes through one of the constants below, so each limit has one source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The spec field (`section.key`) or the flag (`--name`) the error names.
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
    /// Unit for messages (empty for dimensionless values and counts).
    pub unit: &'static str,
}

impl Bound {
    const fn new(name: &'static str, min: f64, max: f64, unit: &'static str) -> Self {
        Bound { name, min, max, unit }
    }

    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && v >= self.min && v <= self.max
    }

    /// The accepted range as an error message says it.
    pub fn expected(&self) -> String {
        let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        format!("a finite number in [{}, {}]{unit}", Num(self.min), Num(self.max))
    }

    pub fn check(&self, v: f64) -> Result<(), SpecError> {
        self.check_as(self.name, v)
    }

    /// The same range for an indexed field such as `shaft.segments[3].diameter_mm`.
    pub fn check_as(&self, name: &str, v: f64) -> Result<(), SpecError> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(SpecError::invalid(name, Num(v), self.expected()))
        }
    }

    /// An integer count (elements, steps, points, modes) in `min..=max`.
    pub fn check_count(&self, n: usize) -> Result<(), SpecError> {
        if self.contains(n as f64) {
            Ok(())
        } else {
            Err(SpecError::invalid(self.name, n, format!("an integer in {}..={}", self.min, self.max)))
        }
    }
}

/// A number printed the way a person reads it: shortest round-trip digits in a plain range, scientific notation
/// outside it (`1e300`, not 301 digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // 12 significant digits: a unit conversion's round-off (0.1 us = 0.09999999999999999) is not shown
        let v = format!("{:.11e}", self.0).parse::<f64>().unwrap_or(self.0);
        if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

// Rig bounds: what a real lab or industrial rotor on rolling, fluid-film or squeeze-film supports can have,
// from a bench rig with a 5 mm shaft to a large turbine rotor. They are not tuned to the default rotor; they keep
// every analysis away from values where the linear algebra turns to noise (a modulus of 1e-300 Pa gives a
// 2e-20 Hz "mode", a damping of 1e300 N s/m a 6e252 Hz one).

/// Upper bound on elements: keeps the dense analyses (state size 8 (n + 1)) well under a minute (one modal solve
/// of 200 elements takes ~10 s); a single-span rotor converges with far fewer.
pub const MAX_ELEMENTS: usize = 200;
/// Upper bound on speeds accepted anywhere in the spec and the CLI (small turbomachinery; a faster rotor is not
/// a flexible rotor on a squeeze-film damper).
pub const MAX_RPM: f64 = 1.0e5;
/// Fewest integration steps (or control periods) per revolution: below it the synchronous orbit is not resolved.
pub const MIN_STEPS_PER_REVOLUTION: usize = 8;
/// Largest damping coefficient of a support or of the film's small-motion linearisation, N s/m: ~3x the critical
/// damping of a 10 t rotor on 1e9 N/m; above it the support is a clamp and the damped modes degenerate.
pub const DAMPING_MAX_NS_M: f64 = 1.0e7;
/// Thin-film limit of the short-bearing (pi-film) model: clearance over journal radius (real dampers: 1e-3..3e-2).
pub const SFD_MAX_CLEARANCE_RATIO: f64 = 0.05;
/// Largest mass eccentricity of the unbalance, `mass_radius / rotor mass`, m: far above any balance grade (ISO
/// 21940 G40 at 1000 rpm is 0.4 mm), so only a typo exceeds it.
pub const MAX_UNBALANCE_ECCENTRICITY_M: f64 = 1.0e-3;

/// Largest shaft length over its thickest diameter (long drive shafts reach ~100; the default rotor is 56).
pub const MAX_SLENDERNESS: f64 = 200.0;
/// Largest disc-to-shaft diameter ratio (real rotors: ~3 for turbine discs to ~30 for thin lab discs).
pub const DISC_MAX_DIAMETER_RATIO: f64 = 50.0;

pub const SHAFT_LENGTH: Bound = Bound::new("shaft.length_m", 0.05, 50.0, "m");
pub const SHAFT_ELEMENTS: Bound = Bound::new("shaft.n_elements", 1.0, MAX_ELEMENTS as f64, "");
pub const SEGMENT_DIAMETER: Bound = Bound::new("shaft.segments[].diameter_mm", 1.0, 2000.0, "mm");
/// Polymers and magnesium (~1000-1800) to tungsten alloys (~19000) with margin.
pub const MATERIAL_DENSITY: Bound = Bound::new("material.density_kg_m3", 500.0, 25_000.0, "kg/m^3");
/// Engineering polymers (~2 GPa) to tungsten carbide (~700 GPa) with margin.
pub const YOUNGS_MODULUS: Bound = Bound::new("material.youngs_modulus_pa", 1.0e9, 1.0e12, "Pa");
pub const SHEAR_MODULUS: Bound = Bound::new("material.shear_modulus_pa", 3.0e8, 5.0e11, "Pa");
pub const POISSON_RATIO: Bound = Bound::new("material.poisson_ratio", 0.0, 0.5, "");
pub const DISC_OUTER_DIAMETER: Bound = Bound::new("disc.outer_diameter_m", 0.005, 5.0, "m");
pub const DISC_THICKNESS: Bound = Bound::new("disc.thickness_m", 0.001, 2.0, "m");
pub const DISC_DENSITY: Bound = Bound::new("disc.density_kg_m3", 500.0, 25_000.0, "kg/m^3");
pub const DISC_BORE: Bound = Bound::new("disc.bore_diameter_m", 0.0, 5.0, "m");
/// A soft elastomer mount (~1e3 N/m) to a stiff rolling-element bearing in a rigid housing (~1e10 N/m).
pub const BEARING_KX: Bound = Bound::new("bearings.kx_n_m", 1.0e3, 1.0e11, "N/m");
pub const BEARING_KY: Bound = Bound::new("bearings.ky_n_m", 1.0e3, 1.0e11, "N/m");
pub const BEARING_CX: Bound = Bound::new("bearings.cx_ns_m", 0.0, DAMPING_MAX_NS_M, "N s/m");
pub const BEARING_CY: Bound = Bound::new("bearings.cy_ns_m", 0.0, DAMPING_MAX_NS_M, "N s/m");
/// 1e16 N/m^3 is 1e7 N at 1 mm: a foundation that hard is linear-rigid for any orbit the damper allows.
pub const FOUNDATION_KNB_X: Bound = Bound::new("foundation.knb_x_n_m3", 0.0, 1.0e16, "N/m^3");
pub const FOUNDATION_KNB_Y: Bound = Bound::new("foundation.knb_y_n_m3", 0.0, 1.0e16, "N/m^3");
pub const SFD_LENGTH: Bound = Bound::new("sfd.length_m", 0.002, 0.5, "m");
/// Squeeze-film clearances are 50-500 um in practice.
pub const SFD_CLEARANCE: Bound = Bound::new("sfd.clearance_m", 1.0e-5, 5.0e-3, "m");
pub const SFD_RADIUS: Bound = Bound::new("sfd.radius_m", 0.005, 1.0, "m");
/// Zero-field viscosity: light oils (~0.005) to MR fluids and greases (~1); 0 is the dry damper.
pub const SFD_MU_F: Bound = Bound::new("sfd.mu_f_pa_s", 0.0, 10.0, "Pa s");
pub const UNBALANCE: Bound = Bound::new("unbalance.mass_radius_kg_m", 0.0, 1.0, "kg m");
/// One turn either way: a phase far outside it loses the spin angle to round-off (1e20 rad stops the unbalance).
pub const UNBALANCE_PHASE: Bound =
    Bound::new("unbalance.phase_rad", -2.0 * std::f64::consts::PI, 2.0 * std::f64::consts::PI, "rad");
pub const SPEED: Bound = Bound::new("operation.speed_rpm", 0.0, MAX_RPM, "rpm");
pub const STEPS_PER_REVOLUTION: Bound =
    Bound::new("integration.steps_per_revolution", MIN_STEPS_PER_REVOLUTION as f64, 1.0e6, "");
pub const STEADY_WINDOW_REVOLUTIONS: Bound = Bound::new("integration.steady_window_revolutions", 1.0, 1.0e4, "");

// Measurement chain and actuator: any industrial or lab proximity-probe chain and coil driver, so that a unit
// slip (mm for m, mA for A) or an exponent typo is refused instead of turning into an overflowed supervisor range
// or a driver that never follows its command.

/// 0.1 V/mm (a long-range probe) to 1000 V/mm (a capacitive micro-probe).
pub const PROBE_SENSITIVITY: Bound = Bound::new("sensors.probe_sensitivity_v_per_m", 100.0, 1.0e6, "V/m");
/// 10 um (capacitive) to 50 mm (long-range eddy current or laser).
pub const PROBE_RANGE: Bound = Bound::new("sensors.probe_range_m", 1.0e-5, 0.05, "m");
/// 100 um RMS is already a broken cable; the orbit of interest is ~100 um.
pub const PROBE_NOISE: Bound = Bound::new("sensors.probe_noise_rms_m", 0.0, 1.0e-4, "m");
pub const ADC_BITS: Bound = Bound::new("sensors.adc_bits", 2.0, 24.0, "");
pub const ADC_RANGE: Bound = Bound::new("sensors.adc_range_v", 0.1, 100.0, "V");
pub const CURRENT_SENSE: Bound = Bound::new("sensors.current_sense_v_per_a", 0.01, 100.0, "V/A");
pub const CURRENT_NOISE: Bound = Bound::new("sensors.current_noise_rms_a", 0.0, 1.0, "A");
/// MR fluids give ~0.01-10 Pa s per A in a squeeze-film coil.
pub const K_MU: Bound = Bound::new("actuator.k_mu_pa_s_per_a", 1.0e-4, 100.0, "Pa s/A");
/// A 10 mA lab coil to a 100 A industrial driver.
pub const I_MAX: Bound = Bound::new("actuator.i_max_a", 0.01, 100.0, "A");
pub const COIL_RESISTANCE: Bound = Bound::new("actuator.coil_resistance_ohm", 0.0, 1.0e4, "ohm");
pub const COIL_INDUCTANCE: Bound = Bound::new("actuator.coil_inductance_h", 0.0, 100.0, "H");
/// A lag of a second or more is not a semi-active damper at rotor speeds.
pub const COIL_LAG: Bound = Bound::new("actuator.coil_lag_s", 0.0, 1.0, "s");
pub const FLUID_LAG: Bound = Bound::new("actuator.fluid_lag_s", 0.0, 1.0, "s");
pub const COMMAND_TIMEOUT: Bound = Bound::new("actuator.command_timeout_periods", 1.0, 1000.0, "");

// The supervisor's limits: the core checks only their signs, so a rig could set an over-speed trip above any
// speed the CLI runs or a probe-jump limit wider than the probe range and never trip at all.

/// The over-speed trip, up to the largest speed anywhere ([`MAX_RPM`] in rad/s).
pub const SUP_SPEED_MAX: Bound =
    Bound::new("controller.supervisor.speed_max_rad_s", 1.0, MAX_RPM * std::f64::consts::PI / 30.0, "rad/s");
pub const SUP_CURRENT_MARGIN: Bound = Bound::new("controller.supervisor.current_margin_a", 0.0, 10.0, "A");
pub const SUP_SAFE_CURRENT_MIN: Bound = Bound::new("controller.supervisor.safe_current_min_a", 0.0, 100.0, "A");
pub const SUP_WATCHDOG: Bound = Bound::new("controller.supervisor.watchdog_periods", 1.0, 10_000.0, "");
pub const SUP_MAX_MISSING: Bound = Bound::new("controller.supervisor.max_missing_frames", 0.0, 1000.0, "");
pub const SUP_RECOVERY: Bound = Bound::new("controller.supervisor.recovery_frames", 1.0, 1.0e6, "");
/// Up to ten times the fastest run-up the CLI accepts (1e5 rpm/s is ~1e4 rad/s^2).
pub const SUP_SPEED_RATE: Bound = Bound::new("controller.supervisor.speed_rate_max_rad_s2", 1.0e-3, 1.0e5, "rad/s^2");
pub const SUP_SPEED_TOLERANCE: Bound = Bound::new("controller.supervisor.speed_tolerance_rad_s", 0.0, 1000.0, "rad/s");
/// At most the widest probe range: a larger jump limit can never trip.
pub const SUP_PROBE_JUMP: Bound = Bound::new("controller.supervisor.probe_jump_max_m", 1.0e-7, 0.05, "m");
pub const SUP_PROBE_STUCK: Bound = Bound::new("controller.supervisor.probe_stuck_frames", 1.0, 1.0e6, "");
pub const SUP_PROBE_STUCK_SPEED: Bound = Bound::new(
    "controller.supervisor.probe_stuck_min_speed_rad_s",
    0.0,
    MAX_RPM * std::f64::consts::PI / 30.0,
    "rad/s",
);
/// The core's window buffer holds 32 periods.
pub const SUP_CURRENT_WINDOW: Bound = Bound::new("controller.supervisor.current_window_periods", 1.0, 32.0, "");
pub const SUP_CURRENT_TRACKING: Bound = Bound::new("controller.supervisor.current_tracking_a", 0.0, 100.0, "A");
pub const SUP_RESYNC: Bound = Bound::new("controller.supervisor.resync_frames", 2.0, 64.0, "");
/// 0 disables the cross-check; above 1 it could never trip.
pub const SUP_CROSS_RATIO: Bound = Bound::new("controller.supervisor.cross_check_ratio_max", 0.0, 1.0, "");
pub const SUP_CROSS_FLOOR: Bound = Bound::new("controller.supervisor.cross_check_floor_m", 1.0e-9, 0.01, "m");
pub const SUP_CROSS_BLOCK: Bound = Bound::new("controller.supervisor.cross_check_block_periods", 8.0, 4096.0, "");

/// Every numeric rig bound, for documentation and for the bad-input tests that sample each field at its limits.
pub const FIELD_BOUNDS: &[Bound] = &[
    SHAFT_LENGTH,
    SHAFT_ELEMENTS,
    SEGMENT_DIAMETER,
    MATERIAL_DENSITY,
    YOUNGS_MODULUS,
    SHEAR_MODULUS,
    POISSON_RATIO,
    DISC_OUTER_DIAMETER,
    DISC_THICKNESS,
    DISC_DENSITY,
    DISC_BORE,
    BEARING_KX,
    BEARING_KY,
    BEARING_CX,
    BEARING_CY,
    FOUNDATION_KNB_X,
    FOUNDATION_KNB_Y,
    SFD_LENGTH,
    SFD_CLEARANCE,
    SFD_RADIUS,
    SFD_MU_F,
    UNBALANCE,
    UNBALANCE_PHASE,
    SPEED,
    STEPS_PER_REVOLUTION,
    STEADY_WINDOW_REVOLUTIONS,
    PROBE_SENSITIVITY,
    PROBE_RANGE,
    PROBE_NOISE,
    ADC_BITS,
    ADC_RANGE,
    CURRENT_SENSE,
    CURRENT_NOISE,
    K_MU,
    I_MAX,
    COIL_RESISTANCE,
    COIL_INDUCTANCE,
    COIL_LAG,
    FLUID_LAG,
    COMMAND_TIMEOUT,
    SUP_SPEED_MAX,
    SUP_CURRENT_MARGIN,
    SUP_SAFE_CURRENT_MIN,
    SUP_WATCHDOG,
    SUP_MAX_MISSING,
    SUP_RECOVERY,
    SUP_SPEED_RATE,
    SUP_SPEED_TOLERANCE,
    SUP_PROBE_JUMP,
    SUP_PROBE_STUCK,
    SUP_PROBE_STUCK_SPEED,
    SUP_CURRENT_WINDOW,
    SUP_CURRENT_TRACKING,
    SUP_RESYNC,
    SUP_CROSS_RATIO,
    SUP_CROSS_FLOOR,
    SUP_CROSS_BLOCK,
];

/// Limits of the command-line runs, shared by every command that takes the flag.
pub mod run_limits {
    use super::{Bound, MAX_RPM};

    /// Smallest time step of any integration or control loop, s: far below what the stiffest FE mode
    /// (~1e5 Hz) needs, so only a typo reaches it.
    pub const MIN_STEP_S: f64 = 1.0e-7;
    /// Most plant steps (or control periods) of one run: ~4 minutes of plant at ~2 us per step.
    pub const MAX_STEPS: f64 = 1.0e8;
    /// Largest plant step, s (the integrator's own limit).
    pub const MAX_STEP_S: f64 = 1.0;

    /// Speed of a run (simulate, compare, robustness, faults, runup): slow roll upwards.
    pub const RUN_RPM: Bound = Bound::new("--rpm", 1.0, MAX_RPM, "rpm");
    /// Speed of a linear analysis (0: the rotor at rest).
    pub const MODAL_RPM: Bound = Bound::new("--rpm", 0.0, MAX_RPM, "rpm");
    pub const MAX_RPM_FLAG: Bound = Bound::new("--max-rpm", 1.0, MAX_RPM, "rpm");
    pub const FROM_RPM: Bound = Bound::new("--from-rpm", 1.0, MAX_RPM, "rpm");
    pub const TO_RPM: Bound = Bound::new("--to-rpm", 1.0, MAX_RPM, "rpm");
    /// Run-up acceleration: a turning gear (~0.1 rpm/s) to a fast electric spindle (~1e5 rpm/s).
    pub const RATE_RPM_S: Bound = Bound::new("--rate-rpm-s", 0.1, 1.0e5, "rpm/s");
    pub const DURATION_S: Bound = Bound::new("--duration-s", 1.0e-3, 3600.0, "s");
    pub const DT_US: Bound = Bound::new("--dt-us", MIN_STEP_S * 1e6, 1.0e6, "us");
    /// Control period: a fast FPGA loop (10 us) to a slow PLC task (10 ms).
    pub const PERIOD_US: Bound = Bound::new("--period-us", 10.0, 1.0e4, "us");
    /// Probe noise RMS: eddy-current probes give 0.1-2 um; 20 um is a broken cable.
    pub const NOISE_UM: Bound = Bound::new("--noise-um", 0.0, 20.0, "um");
    pub const SETTLE_S: Bound = Bound::new("--settle-s", 0.0, 100.0, "s");
    pub const WINDOW_REV: Bound = Bound::new("--window-rev", 1.0, 1.0e4, "rev");
    pub const FULL_MODES: Bound = Bound::new("--full-modes", 0.0, 64.0, "");
    pub const ALPHA: Bound = Bound::new("--alpha", 0.1, 10.0, "");
    /// Apparent viscosity of the MR fluid with the field on (the field-off value is `sfd.mu_f_pa_s`).
    pub const VISCOSITY_PA_S: Bound = Bound::new("--viscosity-pa-s", 0.0, 1000.0, "Pa s");
    pub const DAMPER_VISCOSITY_PA_S: Bound = Bound::new("--damper-viscosity-pa-s", 0.0, 1000.0, "Pa s");
    pub const MODES: Bound = Bound::new("--modes", 1.0, 1000.0, "");
    /// Each Campbell or critical-speed grid point is a full eigen-solve; unbalance points are one banded solve.
    pub const CAMPBELL_POINTS: Bound = Bound::new("--points", 2.0, 2000.0, "");
    pub const GRID_POINTS: Bound = Bound::new("--grid-points", 3.0, 2000.0, "");
    pub const UNBALANCE_POINTS: Bound = Bound::new("--points", 2.0, 100_000.0, "");
    /// The unbalance after a `step` over the one before: from removing it to a hundredfold (a lost blade).
    pub const UNBALANCE_FACTOR: Bound = Bound::new("--unbalance-factor", 0.0, 100.0, "");
    /// Time of the unbalance step after the closed loop starts; also before `--duration-s`.
    pub const AT_S: Bound = Bound::new("--at-s", 1.0e-3, 3600.0, "s");
    /// The `limit` law's setpoint: the core holds at most 10 mm.
    pub const LIMIT_UM: Bound = Bound::new("--limit-um", 1.0, 1.0e4, "um");
    /// The core's bound on the `limit` law's exponents.
    pub const LIMIT_ATTACK_GAIN: Bound = Bound::new("--limit-attack-gain", 0.0, 4.0, "");
    pub const LIMIT_RELEASE_GAIN: Bound = Bound::new("--limit-release-gain", 0.0, 4.0, "");
    pub const LIMIT_BASE_VISCOSITY_PA_S: Bound = Bound::new("--limit-base-viscosity-pa-s", 1.0e-4, 1000.0, "Pa s");
    /// Config files are a few kB; anything larger is not a rotor override.
    pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

    /// Every flag bound, for the bad-input tests.
    pub const FLAG_BOUNDS: &[Bound] = &[
        RUN_RPM,
        MODAL_RPM,
        MAX_RPM_FLAG,
        FROM_RPM,
        TO_RPM,
        RATE_RPM_S,
        DURATION_S,
        DT_US,
        PERIOD_US,
        NOISE_UM,
        SETTLE_S,
        WINDOW_REV,
        FULL_MODES,
        ALPHA,
        VISCOSITY_PA_S,
        DAMPER_VISCOSITY_PA_S,
        MODES,
        CAMPBELL_POINTS,
        GRID_POINTS,
        UNBALANCE_POINTS,
        UNBALANCE_FACTOR,
        AT_S,
        LIMIT_UM,
        LIMIT_ATTACK_GAIN,
        LIMIT_RELEASE_GAIN,
        LIMIT_BASE_VISCOSITY_PA_S,
    ];
}
