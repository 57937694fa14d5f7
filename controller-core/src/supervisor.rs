//! Supervisor: decides, each period, whether the law may drive the coil or the safe current applies, and why.

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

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
