//! A design: everything the controller needs for one rig (reduced model and observer, TS damper model, controller
//! configuration, probe chain), as one CRC-checked blob that the host's design step writes (`design.postcard`) and
//! the controller loads at start-up or through the upload frames ([`crate::upload`]).
//!
//! Layout (all little-endian):
//!
//! ```text
//! "MRDS" | format u8 | fingerprint [u8; 16] | postcard(DesignConfig) | u16 len | model blob | u16 len | TS blob | CRC-32
//! ```
//!
//! The model and TS blobs are the core's own formats (each with its own header and CRC); the outer CRC-32 covers
//! every byte before it. The fingerprint is the host's hash of the rig, the design settings and the protocol
//! version: the controller does not recompute it, it reports it, so the host can tell which rig's design runs.

use serde::{Deserialize, Serialize};

use crate::blob::{check_crc, BlobError, CRC32, CRC_LEN};
use crate::config::ControllerConfig;
use crate::fuzzy::{TsError, TsModel};
use crate::model::{ModelError, ReducedModel};
use crate::protocol::FINGERPRINT_LEN;
use crate::{ParamError, MAX_RULES, MAX_STATES};

/// A design's fingerprint (first 16 bytes of the host's SHA-256).
pub type Fingerprint = [u8; FINGERPRINT_LEN];

const MAGIC: [u8; 4] = *b"MRDS";
/// Design blob format version.
pub const FORMAT: u8 = 1;

/// How the board's converters turn volts into SI (used by boards with an ADC; the PIL board sends SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ProbeChain {
    /// Proximity probe sensitivity, V/m (the same for the four probes).
    pub probe_sensitivity_v_per_m: f32,
    /// Coil current-sense gain, V/A.
    pub current_sense_v_per_a: f32,
}

impl ProbeChain {
    /// Checks both gains are finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        crate::check_positive("probe_sensitivity_v_per_m", self.probe_sensitivity_v_per_m)?;
        crate::check_positive("current_sense_v_per_a", self.current_sense_v_per_a)
    }
}

/// The design's configuration part.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DesignConfig {
    /// Damper geometry, actuator map, start law and gains, supervisor limits.
    pub controller: ControllerConfig,
    pub probes: ProbeChain,
}

/// A design's parts, borrowed from a blob or to be encoded into one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignParts<'a> {
    pub fingerprint: Fingerprint,
    pub config: DesignConfig,
    /// A reduced-model blob (`ReducedModelData::to_blob` format, any state count up to [`MAX_STATES`]).
    pub model_blob: &'a [u8],
    /// A TS-model blob (`TsModelData::to_blob` format, any rule count up to [`MAX_RULES`]).
    pub ts_blob: &'a [u8],
}

/// Largest postcard encoding of a [`DesignConfig`] accepted, bytes (the encoding is about 200).
const CONFIG_MAX: usize = 336;

/// Bytes of a reduced-model blob of `n` states and a TS blob of `r` rules (header 6 bytes below 128).
const fn model_blob_len(n: usize) -> usize {
    6 + 4 * (n * n + 20 * n + 6) + CRC_LEN
}
const fn ts_blob_len(r: usize) -> usize {
    6 + 4 * 8 * r + CRC_LEN
}

/// Largest design blob this build accepts, bytes: a design of [`MAX_STATES`] states and [`MAX_RULES`] rules.
pub const DESIGN_MAX: usize =
    4 + 1 + FINGERPRINT_LEN + CONFIG_MAX + 2 + model_blob_len(MAX_STATES) + 2 + ts_blob_len(MAX_RULES) + CRC_LEN;

/// Why a design blob was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DesignError {
    /// The output buffer is too small.
    BufferTooSmall { needed: usize },
    /// Not a design blob, another format, a bad length field, or trailing bytes.
    Layout(BlobError),
    /// The outer CRC-32 does not match.
    Crc,
    /// The configuration does not parse.
    Config,
    /// A configuration value is out of range.
    Param(ParamError),
    /// The reduced model was refused.
    Model(ModelError),
    /// The TS model was refused.
    Ts(TsError),
}

impl DesignError {
    /// More states or rules than this build holds.
    pub fn is_capacity(&self) -> bool {
        matches!(
            self,
            DesignError::Model(ModelError::Blob(BlobError::Capacity { .. }))
                | DesignError::Ts(TsError::Blob(BlobError::Capacity { .. }))
        )
    }
}

impl core::fmt::Display for DesignError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DesignError::BufferTooSmall { needed } => write!(f, "buffer too small: {needed} bytes needed"),
            DesignError::Layout(e) => write!(f, "design blob layout: {e}"),
            DesignError::Crc => write!(f, "design blob CRC-32 mismatch"),
            DesignError::Config => write!(f, "design configuration does not parse"),
            DesignError::Param(e) => write!(f, "design configuration: {e}"),
            DesignError::Model(e) => write!(f, "design reduced model: {e}"),
            DesignError::Ts(e) => write!(f, "design TS model: {e}"),
        }
    }
}

/// Writes the design blob of `parts` into `out`; returns its length. The parts are not checked here: a host
/// checks them with [`decode`] and [`DecodedDesign::build`] before it uploads.
pub fn encode(parts: &DesignParts<'_>, out: &mut [u8]) -> Result<usize, DesignError> {
    let mut w = Writer { out, at: 0 };
    w.put(&MAGIC)?;
    w.put(&[FORMAT])?;
    w.put(&parts.fingerprint)?;
    let mut cfg = [0u8; CONFIG_MAX];
    let cfg = postcard::to_slice(&parts.config, &mut cfg).map_err(|_| DesignError::Config)?;
    w.put(cfg)?;
    for blob in [parts.model_blob, parts.ts_blob] {
        let len = u16::try_from(blob.len())
            .map_err(|_| DesignError::Layout(BlobError::Length { expected: 0xffff, found: blob.len() }))?;
        w.put(&len.to_le_bytes())?;
        w.put(blob)?;
    }
    let crc = CRC32.checksum(w.out.get(..w.at).unwrap_or_default()).to_le_bytes();
    w.put(&crc)?;
    Ok(w.at)
}

struct Writer<'o> {
    out: &'o mut [u8],
    at: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) -> Result<(), DesignError> {
        let end = self.at + bytes.len();
        let dst = self.out.get_mut(self.at..end).ok_or(DesignError::BufferTooSmall { needed: end })?;
        for (d, s) in dst.iter_mut().zip(bytes) {
            *d = *s;
        }
        self.at = end;
        Ok(())
    }
}

/// Reads the parts of a design blob, checking its layout and outer CRC (the parts' values: [`DecodedDesign::build`]).
#[inline(never)]
#[cold]
pub fn decode(bytes: &[u8]) -> Result<DesignParts<'_>, DesignError> {
    let layout = |e| DesignError::Layout(e);
    let body =
        check_crc(bytes)
            .map_err(|_| if bytes.len() < CRC_LEN { layout(BlobError::Magic) } else { DesignError::Crc })?;
    let rest = body.strip_prefix(&MAGIC[..]).ok_or(layout(BlobError::Magic))?;
    let (&format, rest) = rest.split_first().ok_or(layout(BlobError::Magic))?;
    if format != FORMAT {
        return Err(layout(BlobError::Format { expected: FORMAT, found: format }));
    }
    let (fp, rest) = rest.split_at_checked(FINGERPRINT_LEN).ok_or(layout(BlobError::Magic))?;
    let fingerprint: Fingerprint = fp.try_into().map_err(|_| layout(BlobError::Magic))?;
    let (config, rest) = postcard::take_from_bytes::<DesignConfig>(rest).map_err(|_| DesignError::Config)?;
    let (model_blob, rest) = take_sized(rest)?;
    let (ts_blob, rest) = take_sized(rest)?;
    if !rest.is_empty() {
        return Err(layout(BlobError::Length { expected: bytes.len() - rest.len(), found: bytes.len() }));
    }
    Ok(DesignParts { fingerprint, config, model_blob, ts_blob })
}

fn take_sized(bytes: &[u8]) -> Result<(&[u8], &[u8]), DesignError> {
    let (len, rest) = bytes.split_at_checked(2).ok_or(DesignError::Layout(BlobError::Magic))?;
    let len = usize::from(u16::from_le_bytes([len.first().copied().unwrap_or(0), len.get(1).copied().unwrap_or(0)]));
    rest.split_at_checked(len).ok_or(DesignError::Layout(BlobError::Length { expected: len, found: rest.len() }))
}

/// The checked, ready-to-run content of a design of capacity `N` states and `R` rules.
#[derive(Debug, Clone)]
pub struct DecodedDesign<const N: usize, const R: usize> {
    pub fingerprint: Fingerprint,
    pub model: ReducedModel<N>,
    pub ts: TsModel<R>,
    pub config: DesignConfig,
}

impl<const N: usize, const R: usize> DecodedDesign<N, R> {
    /// Builds and checks every part of `parts` (model, TS model, configuration and probe chain).
    #[inline(never)]
    #[cold]
    pub fn build(parts: &DesignParts<'_>) -> Result<Self, DesignError> {
        let model = ReducedModel::<N>::from_blob(parts.model_blob).map_err(DesignError::Model)?;
        let ts = TsModel::<R>::from_blob(parts.ts_blob).map_err(DesignError::Ts)?;
        parts.config.controller.validate().map_err(DesignError::Param)?;
        parts.config.probes.validate().map_err(DesignError::Param)?;
        Ok(DecodedDesign { fingerprint: parts.fingerprint, model, ts, config: parts.config })
    }

    /// [`decode`] then [`Self::build`].
    pub fn from_blob(bytes: &[u8]) -> Result<Self, DesignError> {
        Self::build(&decode(bytes)?)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::vec;
    use std::vec::Vec;

    /// A design blob of the built-in TS model with `model_blob`, `controller` and fingerprint `fp`.
    pub(crate) fn blob_of(fp: Fingerprint, controller: ControllerConfig, model_blob: &[u8]) -> Vec<u8> {
        let probes = ProbeChain { probe_sensitivity_v_per_m: 7870.0, current_sense_v_per_a: 4.0 };
        let parts = DesignParts {
            fingerprint: fp,
            config: DesignConfig { controller, probes },
            model_blob,
            ts_blob: crate::generated::BUILTIN_TS_BLOB,
        };
        let mut out = vec![0u8; DESIGN_MAX];
        let n = encode(&parts, &mut out).unwrap();
        out.truncate(n);
        out
    }

    fn default_blob() -> Vec<u8> {
        blob_of([7; FINGERPRINT_LEN], ControllerConfig::default(), crate::generated::BUILTIN_MODEL_BLOB)
    }

    #[test]
    fn round_trip_and_every_corruption_is_refused() {
        let blob = default_blob();
        assert!(blob.len() <= DESIGN_MAX);
        let d = DecodedDesign::<MAX_STATES, MAX_RULES>::from_blob(&blob).unwrap();
        assert_eq!(d.fingerprint, [7; FINGERPRINT_LEN]);
        assert_eq!(d.model.states(), crate::generated::rotor_default::STATES);
        assert_eq!(d.ts.rules(), crate::generated::ts_default::RULES);
        assert_eq!(d.config.controller, ControllerConfig::default());
        for i in 0..blob.len() {
            let mut b = blob.clone();
            b[i] ^= 0x5a;
            assert!(DecodedDesign::<MAX_STATES, MAX_RULES>::from_blob(&b).is_err(), "flip at {i}");
        }
        for cut in 0..blob.len() {
            assert!(decode(&blob[..cut]).is_err(), "cut at {cut}");
        }
        // a capacity smaller than the design is refused as such
        let e = DecodedDesign::<6, MAX_RULES>::from_blob(&blob).unwrap_err();
        assert!(e.is_capacity(), "{e:?}");
    }

    #[test]
    fn worst_case_config_fits_its_bound() {
        let mut c = ControllerConfig::default();
        c.supervisor.watchdog_periods = u32::MAX;
        c.supervisor.max_missing_frames = u32::MAX;
        c.supervisor.recovery_frames = u32::MAX;
        c.supervisor.probe_stuck_frames = u32::MAX;
        c.supervisor.current_window_periods = u32::MAX;
        c.supervisor.frame_period_us = u32::MAX;
        c.supervisor.resync_frames = u32::MAX;
        c.supervisor.cross_check_block_periods = u32::MAX;
        let cfg = DesignConfig {
            controller: c,
            probes: ProbeChain { probe_sensitivity_v_per_m: 1.0, current_sense_v_per_a: 1.0 },
        };
        let mut buf = [0u8; CONFIG_MAX];
        assert!(postcard::to_slice(&cfg, &mut buf).is_ok());
    }
}
