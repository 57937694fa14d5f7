//! Supervisor: decides, each period, whether the law may drive the coil or the safe current applies, and why.
//!
//! Rules (the paper is silent on all of this; these are ours):
//! - Every sensor frame is checked: all values finite, probes within `probe_range_m`, speed in
//!   `[0, speed_max_rad_s]`, coil current in `[-current_margin_a, i_max + current_margin_a]`. A frame failing any
//!   check is not used and puts the controller in [`Mode::Fault`].
//! - Sequence: a frame whose `seq` or `time_us` does not advance is *stale*: it is dropped and flagged but is not a
//!   fault by itself (the watchdog catches a link that only repeats). A jump of more than `max_missing_frames`
//!   lost frames is a fault (the observer has lost track of time).
//! - Watchdog: each period without an accepted frame is a tick; more than `watchdog_periods` consecutive ticks is a
//!   fault.
//! - An observer divergence (non-finite estimate) is a fault.
//! - In `Fault` the command is `safe_current_a` (default 1.0 A, passive damping) and the observer is reset.
//! - Recovery: the first good frame after a fault enters [`Mode::Recovering`] (observer re-converging, safe
//!   current still applied); after `recovery_frames` consecutive good frames the law takes over ([`Mode::Running`]).
//!   Any fault during recovery starts it again. Start-up is handled the same way (`Startup` -> `Recovering`).
//! - Status: the actuator frame reports the faults of the current period together with the cause of the last
//!   fault, latched until `Running` is reached again.

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use crate::protocol::SensorFrame;
use crate::{check_non_negative, check_positive, ParamError};

/// Operating mode reported in every actuator frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Mode {
    /// No valid sensor frame yet: safe current.
    #[default]
    Startup = 0,
    /// The law drives the coil.
    Running = 1,
    /// A fault is active: safe current.
    Fault = 2,
    /// Faults cleared, waiting for enough consecutive good frames (observer re-converging): safe current.
    Recovering = 3,
}

/// Fault flags (bit set); the reasons the safe current is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Faults(pub u16);

impl Faults {
    /// A measurement is NaN or infinite.
    pub const NON_FINITE: Faults = Faults(1 << 0);
    /// A probe reading is outside the probe range.
    pub const PROBE_RANGE: Faults = Faults(1 << 1);
    /// The measured speed is outside the accepted range.
    pub const SPEED_RANGE: Faults = Faults(1 << 2);
    /// The measured coil current is outside `[-margin, I_max + margin]`.
    pub const CURRENT_RANGE: Faults = Faults(1 << 3);
    /// The frame repeats or goes back in sequence number or time.
    pub const STALE: Faults = Faults(1 << 4);
    /// More consecutive frames were lost than allowed.
    pub const FRAMES_MISSING: Faults = Faults(1 << 5);
    /// No frame arrived within the watchdog time.
    pub const WATCHDOG: Faults = Faults(1 << 6);
    /// Received bytes failed to decode (CRC, framing, version).
    pub const DECODE: Faults = Faults(1 << 7);
    /// The observer produced a non-finite estimate and was reset.
    pub const ESTIMATOR: Faults = Faults(1 << 8);
    /// The configuration was rejected; the previous one stays in force.
    pub const CONFIG: Faults = Faults(1 << 9);

    /// No fault.
    pub const NONE: Faults = Faults(0);

    /// True when no flag is set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// True when every flag of `other` is set.
    pub fn contains(self, other: Faults) -> bool {
        self.0 & other.0 == other.0
    }

    /// Sets the flags of `other`.
    pub fn insert(&mut self, other: Faults) {
        self.0 |= other.0;
    }
}

impl core::ops::BitOr for Faults {
    type Output = Faults;
    fn bitor(self, rhs: Faults) -> Faults {
        Faults(self.0 | rhs.0)
    }
}

/// Supervisor limits and timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SupervisorConfig {
    /// Probe range (+-), m. Default 1.5 mm (API 670 probes).
    pub probe_range_m: f32,
    /// Highest plausible spin speed, rad/s. Default 1500 rad/s (~14 300 rpm).
    pub speed_max_rad_s: f32,
    /// Largest coil current the driver can produce, A (the actuator's `I_max`).
    pub i_max_a: f32,
    /// Tolerance on the measured coil current outside `[0, I_max]`, A. Default 0.2 A.
    pub current_margin_a: f32,
    /// Current applied on any fault, A. Default 1.0 A.
    pub safe_current_a: f32,
    /// Periods without an accepted frame before the watchdog trips. Default 10 (1 ms at 10 kHz).
    pub watchdog_periods: u32,
    /// Largest tolerated jump in sensor `seq` minus one. Default 3.
    pub max_missing_frames: u32,
    /// Consecutive good frames before the law takes over after a fault or at start-up. Default 200 (20 ms).
    pub recovery_frames: u32,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            probe_range_m: 1.5e-3,
            speed_max_rad_s: 1500.0,
            i_max_a: 2.0,
            current_margin_a: 0.2,
            safe_current_a: 1.0,
            watchdog_periods: 10,
            max_missing_frames: 3,
            recovery_frames: 200,
        }
    }
}

impl SupervisorConfig {
    /// Checks every limit; names the first bad field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("probe_range_m", self.probe_range_m)?;
        check_positive("speed_max_rad_s", self.speed_max_rad_s)?;
        check_positive("i_max_a", self.i_max_a)?;
        check_non_negative("current_margin_a", self.current_margin_a)?;
        check_non_negative("safe_current_a", self.safe_current_a)?;
        if self.safe_current_a > self.i_max_a {
            return Err(ParamError { field: "safe_current_a", expected: "<= i_max_a" });
        }
        if self.watchdog_periods == 0 {
            return Err(ParamError { field: "watchdog_periods", expected: ">= 1" });
        }
        Ok(())
    }
}

/// What the supervisor says about one sensor frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Verdict {
    /// Use the frame (observer correction).
    pub accept: bool,
    /// Flags raised by this frame.
    pub faults: Faults,
}

/// The supervisor state machine (see the module doc for the rules).
#[derive(Debug, Clone, PartialEq)]
pub struct Supervisor {
    pub cfg: SupervisorConfig,
    mode: Mode,
    latched: Faults,
    pending: Faults,
    good_run: u32,
    idle_ticks: u32,
    last_seq: Option<u32>,
    last_time_us: u64,
    /// Set when a fault was entered and the owner has not yet reset the observer and laws.
    reset_request: bool,
}

impl Supervisor {
    pub fn new(cfg: SupervisorConfig) -> Self {
        Supervisor {
            cfg,
            mode: Mode::Startup,
            latched: Faults::NONE,
            pending: Faults::NONE,
            good_run: 0,
            idle_ticks: 0,
            last_seq: None,
            last_time_us: 0,
            reset_request: false,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// True when the law's command goes to the coil.
    pub fn law_may_drive(&self) -> bool {
        self.mode == Mode::Running
    }

    /// The current to apply given the law's current: the law's in `Running`, else the safe current; always
    /// finite and in `[0, I_max]`.
    pub fn command_a(&self, law_current_a: f32) -> f32 {
        let i = if self.law_may_drive() { law_current_a } else { self.cfg.safe_current_a };
        crate::actuator::clamp_current_a(i, self.cfg.i_max_a)
    }

    /// Flags to report this period: this period's plus the latched cause while not running. Clears this
    /// period's flags.
    pub fn take_status(&mut self) -> Faults {
        let out = self.pending | if self.mode == Mode::Running { Faults::NONE } else { self.latched };
        self.pending = Faults::NONE;
        out
    }

    /// True once after a fault was entered: the owner resets the observer and the laws' state.
    pub fn take_reset_request(&mut self) -> bool {
        core::mem::take(&mut self.reset_request)
    }

    fn fault(&mut self, why: Faults) {
        self.pending.insert(why);
        self.latched = if self.mode == Mode::Fault { self.latched | why } else { why };
        if self.mode != Mode::Fault {
            self.reset_request = true;
        }
        self.mode = Mode::Fault;
        self.good_run = 0;
    }

    /// Flags a condition that is reported but does not change the mode (decode error, rejected config).
    pub fn note(&mut self, what: Faults) {
        self.pending.insert(what);
    }

    /// Checks one sensor frame and advances the state machine.
    pub fn on_frame(&mut self, f: &SensorFrame) -> Verdict {
        let c = &self.cfg;
        let mut faults = Faults::NONE;
        let values = [f.coil_current_a, f.speed_rad_s, f.keyphasor_phase_rad];
        if !(f.probes_m.iter().chain(values.iter()).all(|v| v.is_finite())) {
            faults.insert(Faults::NON_FINITE);
        }
        if f.probes_m.iter().any(|p| p.abs() > c.probe_range_m) {
            faults.insert(Faults::PROBE_RANGE);
        }
        if !(0.0..=c.speed_max_rad_s).contains(&f.speed_rad_s) && f.speed_rad_s.is_finite() {
            faults.insert(Faults::SPEED_RANGE);
        }
        let i_lo = -c.current_margin_a;
        let i_hi = c.i_max_a + c.current_margin_a;
        if !(i_lo..=i_hi).contains(&f.coil_current_a) && f.coil_current_a.is_finite() {
            faults.insert(Faults::CURRENT_RANGE);
        }
        if let Some(last) = self.last_seq {
            let step = f.seq.wrapping_sub(last);
            if step == 0 || step > u32::MAX / 2 || f.time_us <= self.last_time_us {
                // repeated or going back: drop it, let the watchdog judge the link
                self.pending.insert(Faults::STALE);
                return Verdict { accept: false, faults: Faults::STALE };
            }
            if step - 1 > self.cfg.max_missing_frames {
                faults.insert(Faults::FRAMES_MISSING);
            }
        }
        self.last_seq = Some(f.seq);
        self.last_time_us = f.time_us;
        if !faults.is_empty() {
            self.fault(faults);
            return Verdict { accept: false, faults };
        }
        self.idle_ticks = 0;
        self.good_run = self.good_run.saturating_add(1);
        self.mode = match self.mode {
            Mode::Running => Mode::Running,
            _ if self.good_run >= self.cfg.recovery_frames => Mode::Running,
            _ => Mode::Recovering,
        };
        if self.mode == Mode::Running {
            self.latched = Faults::NONE;
        }
        Verdict { accept: true, faults }
    }

    /// A period passed without an accepted frame.
    pub fn on_tick(&mut self) {
        self.idle_ticks = self.idle_ticks.saturating_add(1);
        if self.idle_ticks > self.cfg.watchdog_periods {
            self.fault(Faults::WATCHDOG);
        }
    }

    /// The observer diverged and was reset.
    pub fn on_estimator_fault(&mut self) {
        self.fault(Faults::ESTIMATOR);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(seq: u32) -> SensorFrame {
        SensorFrame {
            seq,
            time_us: 100 * seq as u64 + 1,
            probes_m: [1e-4, -1e-4, 5e-5, 0.0],
            coil_current_a: 0.5,
            speed_rad_s: 104.7,
            keyphasor_phase_rad: 1.0,
        }
    }

    fn sup() -> Supervisor {
        Supervisor::new(SupervisorConfig { recovery_frames: 5, ..SupervisorConfig::default() })
    }

    fn run_to_running(s: &mut Supervisor, from: u32) -> u32 {
        let mut seq = from;
        while s.mode() != Mode::Running {
            assert!(s.on_frame(&frame(seq)).accept);
            seq += 1;
            assert!(seq < from + 100);
        }
        seq
    }

    #[test]
    fn startup_then_running_after_recovery_frames() {
        let mut s = sup();
        assert_eq!(s.mode(), Mode::Startup);
        assert_eq!(s.command_a(1.7), 1.0);
        for k in 0..4 {
            s.on_frame(&frame(k));
            assert_eq!(s.mode(), Mode::Recovering);
            assert_eq!(s.command_a(1.7), 1.0);
        }
        s.on_frame(&frame(4));
        assert_eq!(s.mode(), Mode::Running);
        assert_eq!(s.command_a(1.7), 1.7);
        assert_eq!(s.command_a(f32::NAN), 0.0);
        assert_eq!(s.command_a(9.0), 2.0);
    }

    #[test]
    fn each_bad_measurement_faults_with_its_reason_and_recovers() {
        type Spoil = fn(&mut SensorFrame);
        let cases: [(Spoil, Faults); 6] = [
            (|f| f.probes_m[2] = f32::NAN, Faults::NON_FINITE),
            (|f| f.speed_rad_s = f32::INFINITY, Faults::NON_FINITE),
            (|f| f.probes_m[0] = 2e-3, Faults::PROBE_RANGE),
            (|f| f.speed_rad_s = -5.0, Faults::SPEED_RANGE),
            (|f| f.coil_current_a = 3.0, Faults::CURRENT_RANGE),
            (|f| f.coil_current_a = f32::NAN, Faults::NON_FINITE),
        ];
        for (spoil, why) in cases {
            let mut s = sup();
            let mut seq = run_to_running(&mut s, 0);
            assert!(s.take_status().is_empty());
            let mut f = frame(seq);
            spoil(&mut f);
            let v = s.on_frame(&f);
            seq += 1;
            assert!(!v.accept && v.faults == why, "{why:?}: {v:?}");
            assert_eq!(s.mode(), Mode::Fault);
            assert!(s.take_reset_request() && !s.take_reset_request());
            assert_eq!(s.command_a(2.0), 1.0, "safe current on fault");
            assert_eq!(s.take_status(), why);
            // recovery: good frames, still safe current and the cause still reported until running again
            assert!(s.on_frame(&frame(seq)).accept);
            seq += 1;
            assert_eq!(s.mode(), Mode::Recovering);
            assert_eq!(s.command_a(2.0), 1.0);
            assert_eq!(s.take_status(), why, "latched cause");
            run_to_running(&mut s, seq);
            assert!(s.take_status().is_empty());
            assert_eq!(s.command_a(2.0), 2.0);
        }
    }

    #[test]
    fn fault_during_recovery_restarts_it() {
        let mut s = sup();
        let seq = run_to_running(&mut s, 0);
        let mut f = frame(seq);
        f.probes_m[1] = 1.0;
        s.on_frame(&f);
        s.on_frame(&frame(seq + 1));
        s.on_frame(&frame(seq + 2));
        let mut f = frame(seq + 3);
        f.speed_rad_s = 1e5;
        s.on_frame(&f);
        assert_eq!(s.mode(), Mode::Fault);
        assert!(s.take_status().contains(Faults::PROBE_RANGE | Faults::SPEED_RANGE));
        for k in 0..4 {
            s.on_frame(&frame(seq + 4 + k));
            assert_eq!(s.mode(), Mode::Recovering);
        }
        s.on_frame(&frame(seq + 8));
        assert_eq!(s.mode(), Mode::Running);
    }

    #[test]
    fn watchdog_and_stale_frames() {
        let mut s = sup();
        let seq = run_to_running(&mut s, 0);
        for _ in 0..10 {
            s.on_tick();
        }
        assert_eq!(s.mode(), Mode::Running, "ten idle periods are tolerated");
        // a repeated frame does not feed the watchdog
        assert!(!s.on_frame(&frame(seq - 1)).accept);
        assert!(s.take_status().contains(Faults::STALE));
        assert_eq!(s.mode(), Mode::Running);
        s.on_tick();
        assert_eq!(s.mode(), Mode::Fault);
        assert!(s.take_status().contains(Faults::WATCHDOG));
        // time going backwards with a new seq is stale too
        let mut f = frame(seq + 1);
        f.time_us = 0;
        assert!(!s.on_frame(&f).accept);
        // link back
        run_to_running(&mut s, seq + 1);
    }

    #[test]
    fn missing_frames_tolerance_and_seq_wrap() {
        let mut s = sup();
        let start = u32::MAX - 2;
        let at = |k: u32| SensorFrame { seq: start.wrapping_add(k), time_us: 1000 + 100 * k as u64, ..frame(0) };
        for k in 0..5 {
            assert!(s.on_frame(&at(k)).accept, "{k}");
        }
        assert_eq!(s.mode(), Mode::Running, "seq wrapped through 0");
        // skip 3 frames: tolerated
        assert!(s.on_frame(&at(8)).accept);
        assert_eq!(s.mode(), Mode::Running);
        // skip 4: fault
        let v = s.on_frame(&at(13));
        assert_eq!(v.faults, Faults::FRAMES_MISSING);
        assert_eq!(s.mode(), Mode::Fault);
    }

    #[test]
    fn config_validation_names_fields() {
        assert!(SupervisorConfig::default().validate().is_ok());
        let c = SupervisorConfig { safe_current_a: 2.5, ..SupervisorConfig::default() };
        assert_eq!(c.validate().unwrap_err().field, "safe_current_a");
        let c = SupervisorConfig { probe_range_m: f32::NAN, ..SupervisorConfig::default() };
        assert_eq!(c.validate().unwrap_err().field, "probe_range_m");
    }
}
