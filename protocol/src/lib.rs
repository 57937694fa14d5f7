//! The frames shared by the controller core, the firmware and the host tools: sensor, actuator, config, design and
//! status frames ([`wire`]: postcard + CRC-32 + COBS, with the protocol version derived from the schema of every
//! frame type), and the plain types they carry: the controller [`Mode`] and [`Faults`], the law selection and
//! gains ([`law`]), and [`ParamError`] for values out of range.
//!
//! It depends on nothing above it: the core's supervisor and laws use these types, never the other way round.
#![no_std]
#![deny(unsafe_code)]

#[cfg(test)]
extern crate std;

use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

mod cobs;
pub mod law;
#[cfg(feature = "signing")]
pub mod signing;
pub mod wire;

pub use law::{LawGains, LawKind};

/// CRC-32 (ISO-HDLC, as postcard's `use-crc` flavour) of every frame and blob.
pub const CRC32: Crc32 = Crc32;

/// The CRC-32/ISO-HDLC (reflected, polynomial 0x04C11DB7, initial and final XOR all ones): the `crc` crate's
/// `CRC_32_ISO_HDLC`, as the tests check, with the same 1 KiB table but a word per pass: one load and one XOR
/// for four bytes, where the crate's byte loop spent 6.3 instructions per byte on the M4 (every frame is checked
/// or sealed with it; `cargo xtask pil`).
#[derive(Debug, Clone, Copy)]
pub struct Crc32;

/// The byte-at-a-time table of the reflected polynomial.
const CRC32_TABLE: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
};

impl Crc32 {
    /// The CRC of `bytes`. Not inlined: one copy for the frames, the blobs and the design (each inlined copy
    /// cost 0.3 KB of flash).
    #[inline(never)]
    pub fn checksum(&self, bytes: &[u8]) -> u32 {
        // one byte into the reflected register: the low byte is the next one in
        let step = |crc: u32| CRC32_TABLE[(crc & 0xFF) as usize] ^ (crc >> 8);
        let mut crc = !0u32;
        let mut words = bytes.chunks_exact(4);
        for w in &mut words {
            let &[b0, b1, b2, b3] = w else { continue };
            crc ^= u32::from_le_bytes([b0, b1, b2, b3]);
            crc = step(step(step(step(crc))));
        }
        for &b in words.remainder() {
            crc = step(crc ^ u32::from(b));
        }
        !crc
    }
}
/// Bytes of the CRC trailer.
pub const CRC_LEN: usize = 4;

/// The bytes before a valid little-endian CRC-32 trailer of `bytes`; `None` when it is missing or wrong.
pub fn check_crc(bytes: &[u8]) -> Option<&[u8]> {
    let split = bytes.len().checked_sub(CRC_LEN)?;
    let (body, trailer) = bytes.split_at(split);
    let want = u32::from_le_bytes(trailer.try_into().ok()?);
    (CRC32.checksum(body) == want).then_some(body)
}

/// Operating mode reported in every actuator frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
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

impl Mode {
    /// Every mode, in wire order.
    pub const ALL: [Mode; 4] = [Mode::Startup, Mode::Running, Mode::Fault, Mode::Recovering];
}

/// Fault flags (bit set); the reasons the safe current is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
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
    /// A probe reading jumped further than noise and the orbit allow (dropout, interference).
    pub const PROBE_JUMP: Faults = Faults(1 << 10);
    /// A probe reading stayed bit for bit the same while the rotor turns (frozen channel).
    pub const PROBE_STUCK: Faults = Faults(1 << 11);
    /// The speed reading is not reachable from the last plausible one (keyphasor lost or spurious).
    pub const SPEED_IMPLAUSIBLE: Faults = Faults(1 << 12);
    /// The measured coil current does not follow the commands (open coil, driver fault).
    pub const ACTUATOR: Faults = Faults(1 << 13);
    /// The sender's `seq`/`time_us` restarted or jumped; the supervisor re-synchronised to the new counters.
    pub const RESYNC: Faults = Faults(1 << 14);
    /// The probes disagree with each other through the model: the observer's innovation stays above what noise
    /// and the reduced model's own error give (a swapped or mis-wired channel, a drifting offset, a wrong design).
    pub const CROSS_CHECK: Faults = Faults(1 << 15);

    /// No fault.
    pub const NONE: Faults = Faults(0);

    /// Every flag with its name in reports (`probe-jump`, ...), lowest bit first.
    pub const NAMES: [(Faults, &'static str); 16] = [
        (Faults::NON_FINITE, "non-finite"),
        (Faults::PROBE_RANGE, "probe-range"),
        (Faults::SPEED_RANGE, "speed-range"),
        (Faults::CURRENT_RANGE, "current-range"),
        (Faults::STALE, "stale"),
        (Faults::FRAMES_MISSING, "frames-missing"),
        (Faults::WATCHDOG, "watchdog"),
        (Faults::DECODE, "decode"),
        (Faults::ESTIMATOR, "estimator"),
        (Faults::CONFIG, "config"),
        (Faults::PROBE_JUMP, "probe-jump"),
        (Faults::PROBE_STUCK, "probe-stuck"),
        (Faults::SPEED_IMPLAUSIBLE, "speed-implausible"),
        (Faults::ACTUATOR, "actuator"),
        (Faults::RESYNC, "resync"),
        (Faults::CROSS_CHECK, "cross-check"),
    ];

    /// The names of the flags set, lowest bit first.
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        Faults::NAMES.iter().filter(move |(b, _)| self.contains(*b)).map(|(_, n)| *n)
    }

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

/// A parameter outside its accepted range: names the field and what is accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ParamError {
    /// Field name, as spelled in the struct (e.g. `"clearance_m"`).
    pub field: &'static str,
    /// The accepted range, human readable (e.g. `"finite and > 0"`).
    pub expected: &'static str,
}

impl core::fmt::Display for ParamError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "invalid `{}`: expected {}", self.field, self.expected)
    }
}

/// `Ok(())` when `value` is finite and strictly positive, else an error naming `field`.
// never inlined: the validations call it dozens of times in cold code, and flash is what it costs there
#[inline(never)]
pub fn check_positive(field: &'static str, value: f32) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError { field, expected: "finite and > 0" })
    }
}

/// `Ok(())` when `value` is finite and not negative, else an error naming `field`.
#[inline(never)]
pub fn check_non_negative(field: &'static str, value: f32) -> Result<(), ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParamError { field, expected: "finite and >= 0" })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One name per bit, in bit order, all distinct: a new flag cannot go unnamed in reports.
    /// The word-at-a-time CRC is the crate's CRC-32/ISO-HDLC for every length and alignment.
    #[test]
    fn the_crc_is_the_crates_iso_hdlc() {
        let reference = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);
        let bytes: std::vec::Vec<u8> = (0..600u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
        for start in 0..5 {
            for len in 0..300 {
                let b = &bytes[start..start + len];
                assert_eq!(CRC32.checksum(b), reference.checksum(b), "start {start} len {len}");
            }
        }
        assert_eq!(CRC32.checksum(b"123456789"), 0xCBF4_3926, "the catalogue's check value");
    }

    #[test]
    fn every_fault_bit_has_one_name() {
        for (k, (f, name)) in Faults::NAMES.iter().enumerate() {
            assert_eq!(f.0, 1 << k, "{name}");
            assert_eq!(Faults::NAMES.iter().filter(|(_, n)| n == name).count(), 1, "{name}");
        }
        assert_eq!(Faults(0b101).names().collect::<std::vec::Vec<_>>(), ["non-finite", "speed-range"]);
    }

    /// Every gain has an upper end: just above it the field is named, at it the gains pass, and NaN or a negative
    /// value is refused too.
    #[test]
    fn every_gain_is_bounded_above_and_named() {
        type Set = fn(&mut LawGains, f32);
        let cases: [(&str, f32, Set); 16] = [
            ("fl_k1", 1.0e9, |g, v| g.fl_k1 = v),
            ("fl_k2", 1.0e5, |g, v| g.fl_k2 = v),
            ("fl_r_c_m", 0.01, |g, v| g.fl_r_c_m = v),
            ("fl_q_min", 1.0e6, |g, v| g.fl_q_min = v),
            ("smc_k", 1.0e4, |g, v| g.smc_k = v),
            ("smc_eta", 1.0e6, |g, v| g.smc_eta = v),
            ("smc_r_c_m", 0.01, |g, v| g.smc_r_c_m = v),
            ("smc_boundary_m", 0.01, |g, v| g.smc_boundary_m = v),
            ("fuzzy_k", 1.0e4, |g, v| g.fuzzy_k = v),
            ("fuzzy_r_c_m", 0.01, |g, v| g.fuzzy_r_c_m = v),
            ("y_q_min", 1.0e6, |g, v| g.y_q_min = v),
            ("onoff_high_m", 0.01, |g, v| g.onoff_high_m = v),
            ("limit_r_set_m", 0.01, |g, v| g.limit_r_set_m = v),
            ("limit_attack_gain", 4.0, |g, v| g.limit_attack_gain = v),
            ("limit_base_viscosity_pa_s", 100.0, |g, v| g.limit_base_viscosity_pa_s = v),
            ("passive_current_a", f32::INFINITY, |g, v| g.passive_current_a = v),
        ];
        assert!(LawGains::default().validate().is_ok());
        for (field, max, set) in cases {
            let mut g = LawGains::default();
            if max.is_finite() {
                set(&mut g, max);
                assert!(g.validate().is_ok(), "{field} at its maximum {max}");
                set(&mut g, max * 1.01);
                assert_eq!(g.validate().unwrap_err().field, field, "{field} above {max}");
            }
            for bad in [f32::NAN, -1.0, f32::INFINITY] {
                let mut g = LawGains::default();
                set(&mut g, bad);
                assert_eq!(g.validate().unwrap_err().field, field, "{field} = {bad}");
            }
        }
    }
}
