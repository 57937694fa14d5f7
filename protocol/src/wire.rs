//! Frame protocol between the sensor side (firmware I/O or the host plant) and the controller.
//!
//! Wire format of every frame:
//!
//! ```text
//! COBS( postcard(PROTOCOL_VERSION: u8, kind: FrameKind, frame) ++ CRC-32(all previous bytes, LE) ) ++ 0x00
//! ```
//!
//! The version byte comes first so that a peer speaking another version gets [`FrameError::Version`] rather than a
//! payload error; the kind byte keeps a frame of one type from decoding as another. The CRC (ISO-HDLC CRC-32, the
//! same as postcard's `use-crc` flavour) is over the raw postcard bytes, before COBS. Buffers are sized from
//! postcard's `MaxSize`: [`SENSOR_FRAME_MAX`], [`ACTUATOR_FRAME_MAX`], [`CONFIG_FRAME_MAX`] bytes on the wire
//! including the terminating zero. Every decoder returns `Ok` or a [`FrameError`] for any byte string.
//!
//! Sequence numbers: each sender counts its own frames (`seq`, wrapping `u32`); the actuator frame echoes the
//! sensor `seq` it answers so the sender can measure loss and latency.

use postcard::experimental::max_size::MaxSize;
use serde::{de::DeserializeOwned, Deserialize, Serialize};

use crate::law::{LawGains, LawKind};
use crate::{Faults, Mode, CRC32, CRC_LEN};

/// The schema key of the protocol: a 64-bit FNV-1a hash (postcard-schema's `Key`) of the complete schema of every
/// frame type, in wire order (field names, types, order, enum variants). Any change of any frame type changes it,
/// so no changed type can keep an old version; `schema_key_is_pinned` makes the change visible in review.
pub const SCHEMA_KEY: [u8; 8] = postcard_schema::key::Key::for_path::<(
    FrameKind,
    SensorFrame,
    ActuatorFrame,
    ConfigFrame,
    (DesignFrame, DesignReply),
    (StatusQuery, StatusReply),
)>("mrsfd/protocol")
.to_bytes();

/// Protocol version carried in every frame: derived from [`SCHEMA_KEY`] (its bytes XOR-folded, 0 avoided), so
/// peers built from different frame types refuse each other's frames. A fold can collide (1 in 255); the
/// fingerprint of a design carries the whole key.
pub const PROTOCOL_VERSION: u8 = fold_key(SCHEMA_KEY);

const fn fold_key(key: [u8; 8]) -> u8 {
    let mut v = 0u8;
    let mut i = 0;
    while i < key.len() {
        v ^= key[i];
        i += 1;
    }
    if v == 0 {
        1
    } else {
        v
    }
}

/// What a frame carries (the second byte of every frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum FrameKind {
    Sensor = 1,
    Actuator = 2,
    Config = 3,
    /// Host -> controller: one step of a design upload.
    Design = 4,
    /// Controller -> host: the answer to a design frame.
    DesignReply = 5,
    /// Host -> controller: ask for the status (no change).
    Status = 6,
    /// Controller -> host: the answer to a status query.
    StatusReply = 7,
}

/// One sampling instant of the measurements (SI).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SensorFrame {
    /// Sender's frame counter (wrapping).
    pub seq: u32,
    /// Sample time, microseconds since the sender started.
    pub time_us: u64,
    /// Probe displacements `[disc x, disc y, damper x, damper y]`, m.
    pub probes_m: [f32; 4],
    /// Measured coil current, A.
    pub coil_current_a: f32,
    /// Spin speed from the keyphasor, rad/s.
    pub speed_rad_s: f32,
    /// Spin angle since the last keyphasor pulse, rad.
    pub keyphasor_phase_rad: f32,
}

/// Diagnostics the controller reports with each command.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Diagnostics {
    /// Estimated `rho = x^2 + y^2` of the disc, m^2.
    pub rho_m2: f32,
    /// Sliding variable `s` (SMC), or the law's error signal (others), m.
    pub s: f32,
    /// The law's control authority `Q` (units depend on the law).
    pub q: f32,
    /// Viscosity demand before clipping, Pa s.
    pub demand_pa_s: f32,
}

/// The controller's answer to a sensor frame (or a watchdog tick).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ActuatorFrame {
    /// Controller's frame counter (wrapping).
    pub seq: u32,
    /// `seq` of the last sensor frame accepted.
    pub sensor_seq: u32,
    /// Coil current command, A, always finite and in `[0, I_max]`.
    pub current_cmd_a: f32,
    /// Law in force.
    pub law: LawKind,
    /// Operating mode.
    pub mode: Mode,
    /// Why the safe current applies (empty when running).
    pub faults: Faults,
    pub diag: Diagnostics,
}

/// What a config frame asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum ConfigOp {
    /// Hello: no change; the controller answers with its configuration.
    #[default]
    Hello = 0,
    /// Apply the law, gains and safe current carried in the frame.
    Apply = 1,
}

/// Hello / configuration frame (either direction).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ConfigFrame {
    /// Sender's frame counter (wrapping).
    pub seq: u32,
    pub op: ConfigOp,
    pub law: LawKind,
    pub gains: LawGains,
    /// Current applied on any fault, A.
    pub safe_current_a: f32,
    /// Authentication trailer (all zero when unsigned; see [`crate::signing`]).
    pub auth: ConfigAuth,
}

/// The signature trailer of a config frame, after MAVLink 2's: the sender's link id, a 48-bit timestamp that must
/// grow from frame to frame, and the first 6 bytes of SHA-256 over the pre-shared key and the frame with these 6
/// bytes zeroed. A controller built to require it refuses unsigned, forged and replayed frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ConfigAuth {
    pub link_id: u8,
    /// Microseconds on the sender's clock (any epoch), below 2^48.
    pub timestamp: u64,
    pub signature: [u8; 6],
}

/// Telemetry decimation of the boards' host link: one actuator frame out of this many control periods goes out
/// (the link budget is in `firmware/README.md`).
pub const TELEMETRY_EVERY: u32 = 10;

/// Payload bytes of one design chunk.
pub const DESIGN_CHUNK: usize = 16;

/// Length of a design fingerprint, bytes.
pub const FINGERPRINT_LEN: usize = 16;

/// One step of a design upload (see controller-core's `upload` for the rules).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DesignOp {
    /// Report the active design (no change).
    Query,
    /// Hold the coil at the safe current (the law stops driving) until a commit or an abort.
    Hold,
    /// Start an upload of `total_len` bytes whose CRC-32 is `crc` and whose fingerprint is `fingerprint`.
    Begin { total_len: u32, crc: u32, fingerprint: [u8; FINGERPRINT_LEN] },
    /// Chunk number `index` (0, 1, ...), `len` bytes of `data` used.
    Chunk { index: u16, len: u8, data: [u8; DESIGN_CHUNK] },
    /// Check the whole blob and switch to it.
    Commit,
    /// Drop the upload and release the hold; the active design stays.
    Abort,
}

/// Host -> controller design frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DesignFrame {
    /// Sender's frame counter (wrapping).
    pub seq: u32,
    pub op: DesignOp,
}

/// What became of a design frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum UploadStatus {
    /// Done (for `Commit`: the new design is active).
    #[default]
    Ok = 0,
    /// Refused: the law is driving; send `Hold` first.
    Running = 1,
    /// Refused: a chunk or commit without a `Begin`.
    NotStarted = 2,
    /// Refused: not the next chunk.
    OutOfOrder = 3,
    /// Refused: larger than the controller's buffer, or a chunk past the announced length.
    Oversize = 4,
    /// Refused: commit before every announced byte arrived.
    Missing = 5,
    /// Refused: the blob's CRC-32 is not the announced one, or the blob's own CRC fails.
    Crc = 6,
    /// Refused: the fingerprint inside the blob is not the announced one.
    Fingerprint = 7,
    /// Refused: the design does not parse or a value is out of range.
    Invalid = 8,
    /// Refused: more states or rules than this build holds.
    Capacity = 9,
}

/// Controller -> host answer to a design frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DesignReply {
    /// Controller's frame counter (wrapping).
    pub seq: u32,
    /// `seq` of the design frame answered.
    pub ack_seq: u32,
    pub status: UploadStatus,
    /// The chunk index expected next (0 when no upload is open).
    pub next_index: u16,
    /// Fingerprint of the design in force (after this frame).
    pub active: [u8; FINGERPRINT_LEN],
    /// Operating mode after this frame.
    pub mode: Mode,
}

/// Host -> controller status query (changes nothing).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StatusQuery {
    /// Sender's frame counter (wrapping).
    pub seq: u32,
}

/// What became of the last `Apply` config frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum ConfigResult {
    /// No `Apply` frame since start.
    #[default]
    None = 0,
    /// Applied.
    Applied = 1,
    /// Refused: its `seq` does not follow the last applied one (a replay or an older frame).
    Replayed = 2,
    /// Refused: a value out of range (`StatusReply::refused_field` names it).
    Invalid = 3,
    /// Refused: the controller requires signed config frames and this one's signature is missing, wrong, or its
    /// timestamp does not grow (`refused_field` says which: `auth.signature` or `auth.timestamp`).
    Unauthenticated = 4,
}

/// Length of the refused field's name in a status reply, bytes (zero padded, truncated).
pub const FIELD_NAME_LEN: usize = 20;

/// Counters of the board's control task and of the link the status query came over (wrapping). The controller
/// leaves them zero; the board fills them in (`mrsfd-drivers`' link).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LinkCounters {
    /// Control periods run.
    pub periods: u32,
    /// Periods that overran their cycle budget or missed a tick (0 where the board has no control timer).
    pub overruns: u32,
    /// Good frames received on the link.
    pub rx_frames: u32,
    /// Received byte strings that failed the CRC-32.
    pub rx_crc_errors: u32,
    /// Other bad frames received (COBS, version, kind, payload, too long).
    pub rx_other_errors: u32,
    /// Telemetry frames queued for sending.
    pub telemetry_sent: u32,
    /// Telemetry frames dropped because the transmit queue was full.
    pub telemetry_dropped: u32,
}

/// Controller -> host answer to a status query.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, MaxSize, postcard_schema::Schema)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StatusReply {
    /// Controller's frame counter (wrapping).
    pub seq: u32,
    /// `seq` of the query answered.
    pub ack_seq: u32,
    pub mode: Mode,
    /// The cause of the last fault, latched until `Running` is reached again (empty when running).
    pub latched: Faults,
    /// Law in force.
    pub law: LawKind,
    /// Fingerprint of the design in force.
    pub design: [u8; FINGERPRINT_LEN],
    /// `seq` of the last applied config frame (meaningful when `config_applied`).
    pub config_seq: u32,
    pub config_applied: bool,
    /// What became of the last `Apply` config frame, and its `seq`.
    pub last_config: ConfigResult,
    pub last_config_seq: u32,
    /// For [`ConfigResult::Invalid`]: the name of the refused field (zero padded).
    pub refused_field: [u8; FIELD_NAME_LEN],
    pub counters: LinkCounters,
}

/// Why bytes were not a frame, or a frame did not fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FrameError {
    /// The output buffer is too small.
    BufferTooSmall { needed: usize },
    /// No bytes (or only the terminator).
    Empty,
    /// Longer than the largest frame of its kind.
    TooLong,
    /// Not valid COBS (including a zero byte inside the frame).
    Cobs,
    /// CRC-32 mismatch.
    Crc,
    /// Another protocol version.
    Version { found: u8 },
    /// A valid frame of another kind (or an unknown kind byte).
    Kind { found: u8 },
    /// The payload does not parse as the frame type.
    Payload,
    /// Bytes left over after the payload.
    Trailing,
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FrameError::BufferTooSmall { needed } => write!(f, "buffer too small: {needed} bytes needed"),
            FrameError::Empty => write!(f, "empty frame"),
            FrameError::TooLong => write!(f, "frame longer than the largest frame"),
            FrameError::Cobs => write!(f, "invalid COBS framing"),
            FrameError::Crc => write!(f, "CRC-32 mismatch"),
            FrameError::Version { found } => write!(f, "protocol version {found}, expected {PROTOCOL_VERSION}"),
            FrameError::Kind { found } => write!(f, "unexpected frame kind {found}"),
            FrameError::Payload => write!(f, "payload does not parse"),
            FrameError::Trailing => write!(f, "trailing bytes after the payload"),
        }
    }
}

const HEADER_LEN: usize = 2;

const fn raw_max(payload_max: usize) -> usize {
    HEADER_LEN + payload_max + CRC_LEN
}

const fn wire_max(payload_max: usize) -> usize {
    crate::cobs::max_encoding_length(raw_max(payload_max)) + 1
}

const fn max(a: usize, b: usize) -> usize {
    if a > b {
        a
    } else {
        b
    }
}

/// Largest encoded sensor frame on the wire, bytes (with the terminating zero).
pub const SENSOR_FRAME_MAX: usize = wire_max(SensorFrame::POSTCARD_MAX_SIZE);
/// Largest encoded actuator frame on the wire, bytes.
pub const ACTUATOR_FRAME_MAX: usize = wire_max(ActuatorFrame::POSTCARD_MAX_SIZE);
/// Largest encoded config frame on the wire, bytes.
pub const CONFIG_FRAME_MAX: usize = wire_max(ConfigFrame::POSTCARD_MAX_SIZE);
/// Largest encoded design frame on the wire, bytes.
pub const DESIGN_FRAME_MAX: usize = wire_max(DesignFrame::POSTCARD_MAX_SIZE);
/// Largest encoded design reply on the wire, bytes.
pub const DESIGN_REPLY_MAX: usize = wire_max(DesignReply::POSTCARD_MAX_SIZE);
/// Largest encoded status query on the wire, bytes.
pub const STATUS_QUERY_MAX: usize = wire_max(StatusQuery::POSTCARD_MAX_SIZE);
/// Largest encoded status reply on the wire, bytes.
pub const STATUS_REPLY_MAX: usize = wire_max(StatusReply::POSTCARD_MAX_SIZE);
/// Largest frame of any kind on the wire, bytes (size of a receive buffer).
pub const FRAME_MAX: usize = max(
    max(max(SENSOR_FRAME_MAX, max(ACTUATOR_FRAME_MAX, CONFIG_FRAME_MAX)), max(DESIGN_FRAME_MAX, DESIGN_REPLY_MAX)),
    max(STATUS_QUERY_MAX, STATUS_REPLY_MAX),
);

const PAYLOAD_MAX: usize = max(
    max(
        max(SensorFrame::POSTCARD_MAX_SIZE, max(ActuatorFrame::POSTCARD_MAX_SIZE, ConfigFrame::POSTCARD_MAX_SIZE)),
        max(DesignFrame::POSTCARD_MAX_SIZE, DesignReply::POSTCARD_MAX_SIZE),
    ),
    max(StatusQuery::POSTCARD_MAX_SIZE, StatusReply::POSTCARD_MAX_SIZE),
);
const RAW_CAP: usize = raw_max(PAYLOAD_MAX);
// Every frame's raw bytes are shorter than one COBS run: its encoding is one byte longer, and each frame is
// stuffed in place (`encode_frame`).
const _: () = assert!(RAW_CAP < 254 && crate::cobs::max_encoding_length(RAW_CAP) == RAW_CAP + 1);

/// The frame serialised straight into `out` one byte in, then stuffed where it lies: no buffer to clear, no copy
/// (a third of an actuator frame's encode on the MCU).
fn encode_frame<T: Serialize + MaxSize>(kind: FrameKind, frame: &T, out: &mut [u8]) -> Result<usize, FrameError> {
    // what a frame of this type can need at most: postcard does not say how much more it wanted
    let too_small = FrameError::BufferTooSmall { needed: wire_max(T::POSTCARD_MAX_SIZE) };
    let body = out.get_mut(1..).ok_or(too_small)?;
    let body_len = postcard::to_slice(&(PROTOCOL_VERSION, kind as u8, frame), body).map_err(|_| too_small)?.len();
    seal_frame(out, body_len, too_small)
}

/// CRC and COBS around the `body_len` bytes serialised at `out[1..]`; `too_small` is the error of a short `out`.
fn seal_frame(out: &mut [u8], body_len: usize, too_small: FrameError) -> Result<usize, FrameError> {
    let raw_len = body_len + CRC_LEN;
    let needed = raw_len + 2;
    if out.len() < needed {
        return Err(FrameError::BufferTooSmall { needed });
    }
    let crc = CRC32.checksum(out.get(1..1 + body_len).unwrap_or_default()).to_le_bytes();
    out.get_mut(1 + body_len..1 + raw_len).ok_or(too_small)?.copy_from_slice(&crc);
    // no frame is a run of 254 bytes or more (the assertion under `RAW_CAP`)
    let n = crate::cobs::stuff_in_place(out.get_mut(..1 + raw_len).unwrap_or_default()).ok_or(too_small)?;
    *out.get_mut(n).ok_or(too_small)? = 0;
    Ok(n + 1)
}

/// COBS-decodes and CRC-checks `bytes` (one frame, terminator optional) into `raw`; returns the checked body.
/// `raw` holds `RAW_CAP` bytes, or fewer for a frame known to decode into them (see [`decode_to_controller`]).
fn unwrap_frame<'r>(bytes: &[u8], raw: &'r mut [u8]) -> Result<&'r [u8], FrameError> {
    let bytes = match bytes.split_last() {
        Some((0, rest)) => rest,
        _ => bytes,
    };
    if bytes.is_empty() {
        return Err(FrameError::Empty);
    }
    if bytes.len() > crate::cobs::max_encoding_length(RAW_CAP) {
        return Err(FrameError::TooLong);
    }
    // A zero inside the frame is `FrameError::Cobs` from the decoder: at most this long, the decoded bytes fit `raw`
    // (at most one byte for each after the first, and `RAW_CAP` is one run), so no `TooLong` can come first.
    let n = crate::cobs::decode(bytes, raw).map_err(|e| match e {
        crate::cobs::DecodeError::TooLong => FrameError::TooLong,
        crate::cobs::DecodeError::Invalid => FrameError::Cobs,
    })?;
    let decoded = raw.get(..n).ok_or(FrameError::Cobs)?;
    crate::check_crc(decoded).ok_or(FrameError::Crc)
}

/// Reads version and kind from a checked body; returns the payload bytes.
fn split_header(body: &[u8]) -> Result<(FrameKind, &[u8]), FrameError> {
    let (&version, rest) = body.split_first().ok_or(FrameError::Payload)?;
    if version != PROTOCOL_VERSION {
        return Err(FrameError::Version { found: version });
    }
    let (&kind_byte, payload) = rest.split_first().ok_or(FrameError::Payload)?;
    let kind = match kind_byte {
        1 => FrameKind::Sensor,
        2 => FrameKind::Actuator,
        3 => FrameKind::Config,
        4 => FrameKind::Design,
        5 => FrameKind::DesignReply,
        6 => FrameKind::Status,
        7 => FrameKind::StatusReply,
        found => return Err(FrameError::Kind { found }),
    };
    Ok((kind, payload))
}

fn parse_payload<T: DeserializeOwned>(payload: &[u8]) -> Result<T, FrameError> {
    let (frame, rest) = postcard::take_from_bytes::<T>(payload).map_err(|_| FrameError::Payload)?;
    if rest.is_empty() {
        Ok(frame)
    } else {
        Err(FrameError::Trailing)
    }
}

/// A sensor frame's payload, read by hand with postcard's rules (a test holds the two together on any bytes):
/// postcard's deserialiser cost 160 instructions per frame on the M4, and one arrives every period in PIL.
fn parse_sensor(payload: &[u8]) -> Result<SensorFrame, FrameError> {
    let mut r = PayloadReader { bytes: payload };
    let seq = r.varint_u32()?;
    let time_us = r.varint_u64()?;
    let probes_m = [r.f32()?, r.f32()?, r.f32()?, r.f32()?];
    let frame = SensorFrame {
        seq,
        time_us,
        probes_m,
        coil_current_a: r.f32()?,
        speed_rad_s: r.f32()?,
        keyphasor_phase_rad: r.f32()?,
    };
    if r.bytes.is_empty() {
        Ok(frame)
    } else {
        Err(FrameError::Trailing)
    }
}

/// An actuator frame's payload, read by hand as [`parse_sensor`] reads a sensor frame's: the host decodes one every
/// period of a SIL or PIL run, and postcard's deserialiser was an eighth of the controller's side of the exchange
/// (callgrind of `host-sim compare`).
fn parse_actuator(payload: &[u8]) -> Result<ActuatorFrame, FrameError> {
    let mut r = PayloadReader { bytes: payload };
    let seq = r.varint_u32()?;
    let sensor_seq = r.varint_u32()?;
    let current_cmd_a = r.f32()?;
    // unit variants come as their index in declaration order, which `ALL` lists
    let law = r.variant(&LawKind::ALL)?;
    let mode = r.variant(&Mode::ALL)?;
    let faults = Faults(r.varint_u16()?);
    let diag = Diagnostics { rho_m2: r.f32()?, s: r.f32()?, q: r.f32()?, demand_pa_s: r.f32()? };
    r.end(ActuatorFrame { seq, sensor_seq, current_cmd_a, law, mode, faults, diag })
}

/// A config frame's payload, read by hand with postcard's rules as [`parse_sensor`] reads a sensor frame's (a test
/// holds the two together on any bytes): the controller's image then holds no postcard deserialiser for its link
/// frames (`cargo xtask size`).
fn parse_config(payload: &[u8]) -> Result<ConfigFrame, FrameError> {
    let mut r = PayloadReader { bytes: payload };
    let seq = r.cold_varint(U32)? as u32;
    let op = r.variant(&[ConfigOp::Hello, ConfigOp::Apply])?;
    let law = r.variant(&LawKind::ALL)?;
    // the 18 gains and the safe current: 19 floats in a row (the NaN fallbacks are never taken: 76 bytes are 19
    // words; they keep the parser free of panics)
    let floats: [u8; 76] = r.array()?;
    let mut f = floats.chunks_exact(4).map(|w| w.try_into().map_or(f32::NAN, f32::from_le_bytes));
    let mut next = || f.next().unwrap_or(f32::NAN);
    let gains = LawGains::from_order(core::array::from_fn(|_| next()));
    let safe_current_a = next();
    let auth = ConfigAuth { link_id: r.byte()?, timestamp: r.cold_varint(U64)?, signature: r.array()? };
    r.end(ConfigFrame { seq, op, law, gains, safe_current_a, auth })
}

/// A design frame's payload, read by hand as [`parse_config`].
fn parse_design(payload: &[u8]) -> Result<DesignFrame, FrameError> {
    let mut r = PayloadReader { bytes: payload };
    let seq = r.cold_varint(U32)? as u32;
    // the variants in declaration order, their fields after the index
    let op = match r.variant(&[0u8, 1, 2, 3, 4, 5])? {
        0 => DesignOp::Query,
        1 => DesignOp::Hold,
        2 => DesignOp::Begin {
            total_len: r.cold_varint(U32)? as u32,
            crc: r.cold_varint(U32)? as u32,
            fingerprint: r.array()?,
        },
        3 => DesignOp::Chunk { index: r.cold_varint(U16)? as u16, len: r.byte()?, data: r.array()? },
        4 => DesignOp::Commit,
        _ => DesignOp::Abort,
    };
    r.end(DesignFrame { seq, op })
}

/// A status query's payload, read by hand as [`parse_config`].
fn parse_status_query(payload: &[u8]) -> Result<StatusQuery, FrameError> {
    let mut r = PayloadReader { bytes: payload };
    let seq = r.cold_varint(U32)? as u32;
    r.end(StatusQuery { seq })
}

/// The LEB128 bounds of each width, `(max_bytes, last_max)`: the bytes it may take and what its last byte may carry
/// (postcard's `try_take_varint_*`). u16: 3 bytes, the last with 16 - 14 = 2 bits; u32: 5, the last with 4 bits;
/// u64: 10, the last with 1 bit.
const U16: (u32, u8) = (3, 0x03);
const U32: (u32, u8) = (5, 0x0F);
const U64: (u32, u8) = (10, 0x01);

/// Postcard's decoding of the plain fields; every failure is [`FrameError::Payload`], as [`parse_payload`] has it.
struct PayloadReader<'a> {
    bytes: &'a [u8],
}

impl PayloadReader<'_> {
    fn byte(&mut self) -> Result<u8, FrameError> {
        let (&b, rest) = self.bytes.split_first().ok_or(FrameError::Payload)?;
        self.bytes = rest;
        Ok(b)
    }

    /// LEB128 of at most `max_bytes` bytes, the last of which may carry at most `last_max` (postcard's
    /// `try_take_varint_u32` / `_u64`).
    fn varint(&mut self, max_bytes: u32, last_max: u8) -> Result<u64, FrameError> {
        let mut out = 0u64;
        for i in 0..max_bytes {
            let b = self.byte()?;
            out |= u64::from(b & 0x7F) << (7 * i);
            if b & 0x80 == 0 {
                return if i == max_bytes - 1 && b > last_max { Err(FrameError::Payload) } else { Ok(out) };
            }
        }
        Err(FrameError::Payload)
    }

    fn varint_u32(&mut self) -> Result<u32, FrameError> {
        self.varint(U32.0, U32.1).map(|v| v as u32)
    }

    fn varint_u64(&mut self) -> Result<u64, FrameError> {
        self.varint(U64.0, U64.1)
    }

    fn varint_u16(&mut self) -> Result<u16, FrameError> {
        self.varint(U16.0, U16.1).map(|v| v as u16)
    }

    /// [`Self::varint`] of a width's `(max_bytes, last_max)` as a call: the link frames' parsers (a frame now and
    /// then) read their varints through one copy, where the per-period parsers have theirs compiled in place.
    #[inline(never)]
    fn cold_varint(&mut self, (max_bytes, last_max): (u32, u8)) -> Result<u64, FrameError> {
        self.varint(max_bytes, last_max)
    }

    /// The entry of `all` at a variant's index (postcard writes it as a u32 varint; `all` in declaration order).
    fn variant<T: Copy>(&mut self, all: &[T]) -> Result<T, FrameError> {
        let i = self.cold_varint(U32)?;
        usize::try_from(i).ok().and_then(|i| all.get(i)).copied().ok_or(FrameError::Payload)
    }

    /// A byte array: its `N` bytes.
    fn array<const N: usize>(&mut self) -> Result<[u8; N], FrameError> {
        let (a, rest) = self.bytes.split_first_chunk::<N>().ok_or(FrameError::Payload)?;
        self.bytes = rest;
        Ok(*a)
    }

    /// `value` when every byte was read, as postcard's `take_from_bytes` with nothing left over.
    fn end<T>(self, value: T) -> Result<T, FrameError> {
        if self.bytes.is_empty() {
            Ok(value)
        } else {
            Err(FrameError::Trailing)
        }
    }

    fn f32(&mut self) -> Result<f32, FrameError> {
        let (word, rest) = self.bytes.split_first_chunk::<4>().ok_or(FrameError::Payload)?;
        self.bytes = rest;
        Ok(f32::from_le_bytes(*word))
    }
}

fn decode_frame<T: DeserializeOwned>(want: FrameKind, bytes: &[u8]) -> Result<T, FrameError> {
    decode_with(want, bytes, parse_payload)
}

/// One frame of kind `want`, its payload read by `parse`.
fn decode_with<T>(
    want: FrameKind,
    bytes: &[u8],
    parse: impl FnOnce(&[u8]) -> Result<T, FrameError>,
) -> Result<T, FrameError> {
    let mut raw = [0u8; RAW_CAP];
    let (kind, payload) = split_header(unwrap_frame(bytes, &mut raw)?)?;
    if kind != want {
        return Err(FrameError::Kind { found: kind as u8 });
    }
    parse(payload)
}

/// Encodes a sensor frame into `out` (at least [`SENSOR_FRAME_MAX`] bytes); returns the bytes written.
///
/// By hand, as [`encode_actuator`]: the host sends one every period of a SIL or PIL run.
pub fn encode_sensor(frame: &SensorFrame, out: &mut [u8]) -> Result<usize, FrameError> {
    encode_by_hand(FrameKind::Sensor, frame, out, |w, f| {
        w.varint(f.seq);
        w.varint_u64(f.time_us);
        for v in f.probes_m {
            w.f32(v);
        }
        for v in [f.coil_current_a, f.speed_rad_s, f.keyphasor_phase_rad] {
            w.f32(v);
        }
    })
}

/// Encodes an actuator frame into `out` (at least [`ACTUATOR_FRAME_MAX`] bytes); returns the bytes written.
///
/// By hand: postcard's serialiser copied each varint through a `memcpy` call, and the frame goes out every period
/// on the PIL board and every tenth on the link.
pub fn encode_actuator(frame: &ActuatorFrame, out: &mut [u8]) -> Result<usize, FrameError> {
    encode_by_hand(FrameKind::Actuator, frame, out, |w, f| {
        w.varint(f.seq);
        w.varint(f.sensor_seq);
        w.f32(f.current_cmd_a);
        // unit variants go out as their index, which is the discriminant of these enums (the test checks every one)
        w.varint(u32::from(f.law as u8));
        w.varint(u32::from(f.mode as u8));
        w.varint(u32::from(f.faults.0));
        let d = &f.diag;
        for v in [d.rho_m2, d.s, d.q, d.demand_pa_s] {
            w.f32(v);
        }
    })
}

/// A frame whose payload `write` puts down by hand, byte for byte postcard's (a test per frame type holds the two
/// together), into an `out` that holds the longest frame of its type; a shorter `out` is refused with the error
/// postcard's path gives when a frame does not fit. No frame the controller sends goes through postcard's
/// serialiser, which was 1.5 KB of the firmware's flash for the three replies (`cargo xtask size`).
#[inline(always)]
fn encode_by_hand<T: MaxSize>(
    kind: FrameKind,
    frame: &T,
    out: &mut [u8],
    write: impl FnOnce(&mut PayloadWriter, &T),
) -> Result<usize, FrameError> {
    let max = wire_max(T::POSTCARD_MAX_SIZE);
    if out.len() < max {
        return Err(FrameError::BufferTooSmall { needed: max });
    }
    let mut w = PayloadWriter { buf: out, at: 1 };
    w.byte(PROTOCOL_VERSION);
    w.byte(kind as u8);
    write(&mut w, frame);
    let body_len = w.at - 1;
    seal_frame(out, body_len, FrameError::BufferTooSmall { needed: max })
}

/// Postcard's encoding of the plain fields, written at `at` into a buffer known to hold the whole frame.
struct PayloadWriter<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl PayloadWriter<'_> {
    fn byte(&mut self, b: u8) {
        if let Some(slot) = self.buf.get_mut(self.at) {
            *slot = b;
        }
        self.at += 1;
    }

    /// LEB128, as postcard writes every unsigned integer wider than a byte.
    fn varint(&mut self, mut v: u32) {
        while v >= 0x80 {
            self.byte(v as u8 | 0x80);
            v >>= 7;
        }
        self.byte(v as u8);
    }

    /// As [`Self::varint`], for the 64-bit sample time (the MCU encodes no such field; its varint stays 32-bit).
    fn varint_u64(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.byte(v as u8 | 0x80);
            v >>= 7;
        }
        self.byte(v as u8);
    }

    fn f32(&mut self, v: f32) {
        self.bytes(&v.to_le_bytes());
    }

    /// A byte array: postcard writes `[u8; N]` as its `N` bytes.
    fn bytes(&mut self, v: &[u8]) {
        if let Some(slot) = self.buf.get_mut(self.at..self.at + v.len()) {
            slot.copy_from_slice(v);
        }
        self.at += v.len();
    }
}

/// Encodes a config frame into `out` (at least [`CONFIG_FRAME_MAX`] bytes); returns the bytes written. By hand, as
/// every frame the controller sends (the answer to a config frame is one).
pub fn encode_config(frame: &ConfigFrame, out: &mut [u8]) -> Result<usize, FrameError> {
    encode_by_hand(FrameKind::Config, frame, out, |w, f| {
        w.varint(f.seq);
        w.varint(u32::from(f.op as u8));
        w.varint(u32::from(f.law as u8));
        for v in f.gains.in_order() {
            w.f32(v);
        }
        w.f32(f.safe_current_a);
        w.byte(f.auth.link_id);
        w.varint_u64(f.auth.timestamp);
        w.bytes(&f.auth.signature);
    })
}

/// Encodes a design frame into `out` (at least [`DESIGN_FRAME_MAX`] bytes); returns the bytes written.
pub fn encode_design(frame: &DesignFrame, out: &mut [u8]) -> Result<usize, FrameError> {
    encode_frame(FrameKind::Design, frame, out)
}

/// Encodes a design reply into `out` (at least [`DESIGN_REPLY_MAX`] bytes); returns the bytes written. By hand.
pub fn encode_design_reply(frame: &DesignReply, out: &mut [u8]) -> Result<usize, FrameError> {
    encode_by_hand(FrameKind::DesignReply, frame, out, |w, f| {
        w.varint(f.seq);
        w.varint(f.ack_seq);
        w.varint(u32::from(f.status as u8));
        w.varint(u32::from(f.next_index));
        w.bytes(&f.active);
        w.varint(u32::from(f.mode as u8));
    })
}

/// Encodes a status query into `out` (at least [`STATUS_QUERY_MAX`] bytes); returns the bytes written.
pub fn encode_status_query(frame: &StatusQuery, out: &mut [u8]) -> Result<usize, FrameError> {
    encode_frame(FrameKind::Status, frame, out)
}

/// Encodes a status reply into `out` (at least [`STATUS_REPLY_MAX`] bytes); returns the bytes written. By hand.
pub fn encode_status_reply(frame: &StatusReply, out: &mut [u8]) -> Result<usize, FrameError> {
    encode_by_hand(FrameKind::StatusReply, frame, out, |w, f| {
        w.varint(f.seq);
        w.varint(f.ack_seq);
        w.varint(u32::from(f.mode as u8));
        w.varint(u32::from(f.latched.0));
        w.varint(u32::from(f.law as u8));
        w.bytes(&f.design);
        w.varint(f.config_seq);
        w.byte(u8::from(f.config_applied));
        w.varint(u32::from(f.last_config as u8));
        w.varint(f.last_config_seq);
        w.bytes(&f.refused_field);
        let c = &f.counters;
        let counters = [
            c.periods,
            c.overruns,
            c.rx_frames,
            c.rx_crc_errors,
            c.rx_other_errors,
            c.telemetry_sent,
            c.telemetry_dropped,
        ];
        for v in counters {
            w.varint(v);
        }
    })
}

/// Decodes one status reply.
pub fn decode_status_reply(bytes: &[u8]) -> Result<StatusReply, FrameError> {
    decode_frame(FrameKind::StatusReply, bytes)
}

/// Decodes one design frame.
pub fn decode_design(bytes: &[u8]) -> Result<DesignFrame, FrameError> {
    decode_with(FrameKind::Design, bytes, parse_design)
}

/// Decodes one design reply.
pub fn decode_design_reply(bytes: &[u8]) -> Result<DesignReply, FrameError> {
    decode_frame(FrameKind::DesignReply, bytes)
}

/// Decodes one sensor frame (COBS bytes, terminator optional).
pub fn decode_sensor(bytes: &[u8]) -> Result<SensorFrame, FrameError> {
    decode_with(FrameKind::Sensor, bytes, parse_sensor)
}

/// Decodes one actuator frame.
pub fn decode_actuator(bytes: &[u8]) -> Result<ActuatorFrame, FrameError> {
    decode_with(FrameKind::Actuator, bytes, parse_actuator)
}

/// Decodes one config frame.
pub fn decode_config(bytes: &[u8]) -> Result<ConfigFrame, FrameError> {
    decode_with(FrameKind::Config, bytes, parse_config)
}

/// A frame of any kind.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Frame {
    Sensor(SensorFrame),
    Actuator(ActuatorFrame),
    Config(ConfigFrame),
    Design(DesignFrame),
    DesignReply(DesignReply),
    Status(StatusQuery),
    StatusReply(StatusReply),
}

impl Frame {
    /// The kind its header carries.
    pub fn kind(&self) -> FrameKind {
        match self {
            Frame::Sensor(_) => FrameKind::Sensor,
            Frame::Actuator(_) => FrameKind::Actuator,
            Frame::Config(_) => FrameKind::Config,
            Frame::Design(_) => FrameKind::Design,
            Frame::DesignReply(_) => FrameKind::DesignReply,
            Frame::Status(_) => FrameKind::Status,
            Frame::StatusReply(_) => FrameKind::StatusReply,
        }
    }
}

/// Decodes one frame of whatever kind its header says.
pub fn decode_any(bytes: &[u8]) -> Result<Frame, FrameError> {
    let mut raw = [0u8; RAW_CAP];
    let (kind, payload) = split_header(unwrap_frame(bytes, &mut raw)?)?;
    Ok(match kind {
        FrameKind::Sensor => Frame::Sensor(parse_sensor(payload)?),
        FrameKind::Actuator => Frame::Actuator(parse_actuator(payload)?),
        FrameKind::Config => Frame::Config(parse_config(payload)?),
        FrameKind::Design => Frame::Design(parse_design(payload)?),
        FrameKind::DesignReply => Frame::DesignReply(parse_payload(payload)?),
        FrameKind::Status => Frame::Status(parse_status_query(payload)?),
        FrameKind::StatusReply => Frame::StatusReply(parse_payload(payload)?),
    })
}

/// Decodes one frame addressed to the controller: a sensor, config, design or status frame. The kinds the
/// controller sends (actuator frames, design and status replies) are refused as [`FrameError::Kind`] without parsing their payload, so the
/// controller's image holds no parser it never needs.
pub fn decode_to_controller(bytes: &[u8]) -> Result<Frame, FrameError> {
    // A frame no longer than the longest sensor frame (every period's) decodes into a buffer of that frame's raw
    // size: at most one decoded byte per wire byte after the first, so it fits, and the period clears that many bytes
    // rather than `RAW_CAP`. Any kind may take this path; the result is the same as through `RAW_CAP` bytes.
    if bytes.len() <= SHORT_WIRE {
        // copied from word-aligned zeros the optimiser cannot see (word loads and stores), not a zero literal: that
        // becomes a call to clear the buffer (45 instructions per period on the M4, `cargo xtask pil`)
        let mut raw = *core::hint::black_box(&SHORT_ZEROS);
        return controller_frame(unwrap_frame(bytes, &mut raw.0)?);
    }
    let mut raw = [0u8; RAW_CAP];
    controller_frame(unwrap_frame(bytes, &mut raw)?)
}

const SHORT_RAW: usize = raw_max(SensorFrame::POSTCARD_MAX_SIZE);
const SHORT_WIRE: usize = SHORT_RAW + 1;
#[derive(Clone, Copy)]
#[repr(C, align(4))]
struct ShortRaw([u8; SHORT_RAW]);
static SHORT_ZEROS: ShortRaw = ShortRaw([0; SHORT_RAW]);
const _: () = assert!(SHORT_RAW <= RAW_CAP && SHORT_WIRE == crate::cobs::max_encoding_length(SHORT_RAW));

/// The frame of a checked body, of the kinds a controller receives.
fn controller_frame(body: &[u8]) -> Result<Frame, FrameError> {
    let (kind, payload) = split_header(body)?;
    Ok(match kind {
        FrameKind::Sensor => Frame::Sensor(parse_sensor(payload)?),
        FrameKind::Config => Frame::Config(parse_config(payload)?),
        FrameKind::Design => Frame::Design(parse_design(payload)?),
        FrameKind::Status => Frame::Status(parse_status_query(payload)?),
        found @ (FrameKind::Actuator | FrameKind::DesignReply | FrameKind::StatusReply) => {
            return Err(FrameError::Kind { found: found as u8 })
        }
    })
}

/// Splits a byte stream at the zero terminators and decodes each frame.
///
/// Bytes beyond [`FRAME_MAX`] without a terminator are dropped and reported once as [`FrameError::TooLong`] when
/// the terminator finally comes, so a lost terminator costs at most two frames.
#[derive(Debug, Clone, Default)]
pub struct FrameReceiver {
    buf: heapless::Vec<u8, FRAME_MAX>,
    overflow: bool,
}

impl FrameReceiver {
    pub const fn new() -> Self {
        FrameReceiver { buf: heapless::Vec::new(), overflow: false }
    }

    /// Feeds one received byte; returns a result when the byte ends a frame.
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, FrameError>> {
        self.push_with(byte, decode_any)
    }

    /// As [`Self::push`], decoding with [`decode_to_controller`].
    pub fn push_to_controller(&mut self, byte: u8) -> Option<Result<Frame, FrameError>> {
        self.push_with(byte, decode_to_controller)
    }

    fn push_with(
        &mut self,
        byte: u8,
        decode: fn(&[u8]) -> Result<Frame, FrameError>,
    ) -> Option<Result<Frame, FrameError>> {
        if byte != 0 {
            if self.buf.push(byte).is_err() {
                self.overflow = true;
            }
            return None;
        }
        let result = if self.overflow {
            Some(Err(FrameError::TooLong))
        } else if self.buf.is_empty() {
            // back-to-back terminators are idle line, not frames
            None
        } else {
            Some(decode(&self.buf))
        };
        self.buf.clear();
        self.overflow = false;
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sensor() -> SensorFrame {
        SensorFrame {
            seq: 0xdead_beef,
            time_us: 123_456_789_012,
            probes_m: [1.2e-4, -3.4e-5, 0.0, -1.5e-3],
            coil_current_a: 0.75,
            speed_rad_s: 104.72,
            keyphasor_phase_rad: 3.0,
        }
    }

    fn actuator() -> ActuatorFrame {
        ActuatorFrame {
            seq: 7,
            sensor_seq: u32::MAX,
            current_cmd_a: 1.0,
            law: LawKind::SlidingMode,
            mode: Mode::Fault,
            faults: Faults::WATCHDOG | Faults::STALE,
            diag: Diagnostics { rho_m2: 1e-8, s: -2e-4, q: 0.3, demand_pa_s: 0.2 },
        }
    }

    fn config() -> ConfigFrame {
        ConfigFrame {
            seq: 1,
            op: ConfigOp::Apply,
            law: LawKind::Fuzzy,
            gains: LawGains::default(),
            safe_current_a: 1.0,
            auth: Default::default(),
        }
    }

    /// The pin of the wire schema. When this fails, a frame type changed: the version byte and every design
    /// fingerprint changed with it. Update the pin and run `cargo xtask regen` (the built-in design's fingerprint),
    /// and regenerate the fuzz corpora (`host-sim faults --corpus`).
    #[test]
    fn schema_key_is_pinned() {
        assert_eq!((SCHEMA_KEY, PROTOCOL_VERSION), (PINNED_KEY, PINNED_VERSION), "{SCHEMA_KEY:02x?}");
    }

    const PINNED_KEY: [u8; 8] = [0x3c, 0x79, 0x0d, 0xbc, 0xa6, 0x6a, 0x1c, 0x9c];
    const PINNED_VERSION: u8 = 184;

    /// The key sees a field's type, its name and the field order, not just the byte layout.
    #[test]
    fn the_schema_key_changes_with_any_field() {
        #[derive(postcard_schema::Schema)]
        #[allow(dead_code)]
        struct A {
            seq: u32,
            x_m: f32,
        }
        #[derive(postcard_schema::Schema)]
        #[allow(dead_code)]
        struct B {
            seq: u32,
            x_m: f64,
        }
        #[derive(postcard_schema::Schema)]
        #[allow(dead_code)]
        struct C {
            x_m: f32,
            seq: u32,
        }
        let key = |k: postcard_schema::key::Key| k.to_bytes();
        let a = key(postcard_schema::key::Key::for_path::<A>("p"));
        assert_ne!(a, key(postcard_schema::key::Key::for_path::<B>("p")));
        assert_ne!(a, key(postcard_schema::key::Key::for_path::<C>("p")));
    }

    /// The hand-written actuator payload is postcard's, for every law, mode and any field values.
    #[test]
    fn the_actuator_encoder_writes_postcards_bytes() {
        let modes = [Mode::Startup, Mode::Running, Mode::Fault, Mode::Recovering];
        let mut k = 0u32;
        for law in LawKind::ALL {
            for mode in modes {
                for (seq, faults) in [(0u32, 0u16), (127, 128), (128, 0x3fff), (0x4000, 0xffff), (u32::MAX, 1)] {
                    k = k.wrapping_mul(2_654_435_761).wrapping_add(seq ^ 0x9e37);
                    let f = ActuatorFrame {
                        seq,
                        sensor_seq: k,
                        current_cmd_a: f32::from_bits(k.rotate_left(7)),
                        law,
                        mode,
                        faults: Faults(faults),
                        diag: Diagnostics {
                            rho_m2: f32::from_bits(k),
                            s: -0.0,
                            q: f32::NAN,
                            demand_pa_s: f32::from_bits(k ^ 0x8000_0000),
                        },
                    };
                    let (mut a, mut b) = ([0u8; FRAME_MAX], [0u8; FRAME_MAX]);
                    let n = encode_actuator(&f, &mut a).unwrap();
                    let m = encode_frame(FrameKind::Actuator, &f, &mut b).unwrap();
                    assert_eq!(a[..n], b[..m], "{f:?}");
                    for short in [0, 1, ACTUATOR_FRAME_MAX - 1] {
                        let mut c = [0u8; FRAME_MAX];
                        let too_small = Err(FrameError::BufferTooSmall { needed: ACTUATOR_FRAME_MAX });
                        assert_eq!(encode_actuator(&f, &mut c[..short]), too_small);
                    }
                }
            }
        }
    }

    /// `encode` against postcard's path on `frame`, and a buffer one byte short of the type's longest frame
    /// refused as postcard's path refuses a frame that does not fit.
    fn same_as_postcard<T: Serialize + MaxSize + core::fmt::Debug>(
        kind: FrameKind,
        frame: &T,
        encode: fn(&T, &mut [u8]) -> Result<usize, FrameError>,
    ) {
        let (mut a, mut b) = ([0u8; FRAME_MAX], [0u8; FRAME_MAX]);
        let n = encode(frame, &mut a).unwrap();
        let m = encode_frame(kind, frame, &mut b).unwrap();
        assert_eq!(a[..n], b[..m], "{frame:?}");
        let max = wire_max(T::POSTCARD_MAX_SIZE);
        assert_eq!(encode(frame, &mut a[..max - 1]), Err(FrameError::BufferTooSmall { needed: max }));
    }

    /// Varint edges and a different value in every field (so a field out of order shows), every variant of
    /// every enum.
    const EDGES: [u32; 6] = [0, 127, 128, 0x3fff, 0x4000, u32::MAX];

    #[test]
    fn the_config_encoder_writes_postcards_bytes() {
        for (k, seq) in EDGES.into_iter().enumerate() {
            for law in LawKind::ALL {
                for op in [ConfigOp::Hello, ConfigOp::Apply] {
                    let bits = |i: u32| f32::from_bits((k as u32 * 31 + i).wrapping_mul(2_654_435_761));
                    let gains = LawGains {
                        fl_k1: bits(1),
                        smc_eta: f32::NAN,
                        onoff_low_m: -0.0,
                        limit_base_viscosity_pa_s: bits(2),
                        ..LawGains::default()
                    };
                    let f = ConfigFrame {
                        seq,
                        op,
                        law,
                        gains,
                        safe_current_a: bits(3),
                        auth: ConfigAuth {
                            link_id: k as u8 * 51,
                            timestamp: [0, 127, 128, (1 << 48) - 1, 1 << 35, u64::MAX][k],
                            signature: core::array::from_fn(|i| (k * 7 + i * 40) as u8),
                        },
                    };
                    same_as_postcard(FrameKind::Config, &f, encode_config);
                }
            }
        }
        // each gain in its place: a distinct value in each, so any two out of order differ from postcard's bytes
        let g = LawGains {
            fl_k1: 0.5,
            fl_k2: 1.5,
            fl_r_c_m: 2.5,
            fl_q_min: 3.5,
            smc_k: 4.5,
            smc_eta: 5.5,
            smc_r_c_m: 6.5,
            smc_boundary_m: 7.5,
            fuzzy_k: 8.5,
            fuzzy_r_c_m: 9.5,
            y_q_min: 10.5,
            passive_current_a: 11.5,
            onoff_high_m: 12.5,
            onoff_low_m: 13.5,
            limit_r_set_m: 14.5,
            limit_attack_gain: 15.5,
            limit_release_gain: 16.5,
            limit_base_viscosity_pa_s: 17.5,
        };
        assert_eq!(g.in_order(), core::array::from_fn(|i| i as f32 + 0.5));
        // and read back into the same fields (`LawGains::from_order`)
        let mut buf = [0u8; FRAME_MAX];
        let n = encode_config(&ConfigFrame { gains: g, ..config() }, &mut buf).unwrap();
        assert_eq!(decode_config(&buf[..n]).unwrap().gains, g);
        same_as_postcard(FrameKind::Config, &ConfigFrame { gains: g, ..config() }, encode_config);
    }

    #[test]
    fn the_design_reply_encoder_writes_postcards_bytes() {
        use UploadStatus::*;
        let statuses = [Ok, Running, NotStarted, OutOfOrder, Oversize, Missing, Crc, Fingerprint, Invalid, Capacity];
        for (k, seq) in EDGES.into_iter().enumerate() {
            for status in statuses {
                for mode in Mode::ALL {
                    let f = DesignReply {
                        seq,
                        ack_seq: seq.wrapping_mul(2_654_435_761),
                        status,
                        next_index: [0, 127, 128, 0x3fff, 0x4000, u16::MAX][k],
                        active: core::array::from_fn(|i| (k * 13 + i * 17) as u8),
                        mode,
                    };
                    same_as_postcard(FrameKind::DesignReply, &f, encode_design_reply);
                }
            }
        }
    }

    #[test]
    fn the_status_reply_encoder_writes_postcards_bytes() {
        use ConfigResult::*;
        for (k, seq) in EDGES.into_iter().enumerate() {
            for law in LawKind::ALL {
                for (j, last_config) in [None, Applied, Replayed, Invalid, Unauthenticated].into_iter().enumerate() {
                    let e = |i: usize| EDGES[(k + i) % EDGES.len()];
                    let f = StatusReply {
                        seq,
                        ack_seq: e(1),
                        mode: Mode::ALL[(k + j) % Mode::ALL.len()],
                        latched: Faults([0, 127, 128, 0x3fff, 0x4000, u16::MAX][(k + j) % 6]),
                        law,
                        design: core::array::from_fn(|i| (k * 3 + i * 29) as u8),
                        config_seq: e(2),
                        config_applied: (k + j) % 2 == 0,
                        last_config,
                        last_config_seq: e(3),
                        refused_field: core::array::from_fn(|i| if i < 5 + k { b'a' + i as u8 } else { 0 }),
                        counters: LinkCounters {
                            periods: e(4),
                            overruns: e(5),
                            rx_frames: e(6),
                            rx_crc_errors: e(7),
                            rx_other_errors: e(8),
                            telemetry_sent: e(9),
                            telemetry_dropped: e(10),
                        },
                    };
                    same_as_postcard(FrameKind::StatusReply, &f, encode_status_reply);
                }
            }
        }
    }

    #[test]
    fn sizes_come_from_max_size() {
        assert_eq!(SensorFrame::POSTCARD_MAX_SIZE, 5 + 10 + 16 + 12);
        const { assert!(FRAME_MAX >= SENSOR_FRAME_MAX && FRAME_MAX >= CONFIG_FRAME_MAX && FRAME_MAX < 128) };
        const { assert!(FRAME_MAX >= DESIGN_FRAME_MAX && FRAME_MAX >= DESIGN_REPLY_MAX) };
        const { assert!(FRAME_MAX >= STATUS_QUERY_MAX && FRAME_MAX >= STATUS_REPLY_MAX) };
        let mut buf = [0u8; FRAME_MAX];
        // worst-case varints fill the buffers exactly to the bound, never past it
        let s = SensorFrame { seq: u32::MAX, time_us: u64::MAX, ..sensor() };
        assert!(encode_sensor(&s, &mut buf).unwrap() <= SENSOR_FRAME_MAX);
        let a = ActuatorFrame { seq: u32::MAX, faults: Faults(u16::MAX), ..actuator() };
        assert!(encode_actuator(&a, &mut buf).unwrap() <= ACTUATOR_FRAME_MAX);
        assert!(encode_config(&ConfigFrame { seq: u32::MAX, ..config() }, &mut buf).unwrap() <= CONFIG_FRAME_MAX);
    }

    #[test]
    fn round_trips() {
        let mut buf = [0u8; FRAME_MAX];
        let n = encode_sensor(&sensor(), &mut buf).unwrap();
        assert_eq!(buf[n - 1], 0);
        assert!(!buf[..n - 1].contains(&0));
        assert_eq!(decode_sensor(&buf[..n]).unwrap(), sensor());
        assert_eq!(decode_sensor(&buf[..n - 1]).unwrap(), sensor(), "terminator optional");
        let n = encode_actuator(&actuator(), &mut buf).unwrap();
        assert_eq!(decode_actuator(&buf[..n]).unwrap(), actuator());
        assert_eq!(decode_any(&buf[..n]).unwrap(), Frame::Actuator(actuator()));
        let n = encode_config(&config(), &mut buf).unwrap();
        assert_eq!(decode_config(&buf[..n]).unwrap(), config());
        // non-finite floats travel unchanged: judging them is the supervisor's job
        let mut s = sensor();
        s.probes_m[2] = f32::NAN;
        let n = encode_sensor(&s, &mut buf).unwrap();
        assert!(decode_sensor(&buf[..n]).unwrap().probes_m[2].is_nan());
    }

    #[test]
    fn wrong_kind_version_and_small_buffer() {
        let mut buf = [0u8; FRAME_MAX];
        let n = encode_actuator(&actuator(), &mut buf).unwrap();
        assert_eq!(decode_sensor(&buf[..n]), Err(FrameError::Kind { found: 2 }));
        // a frame of the next version with a valid CRC
        let next = PROTOCOL_VERSION + 1;
        let mut raw = [0u8; 64];
        let len = postcard::to_slice(&(next, FrameKind::Sensor as u8, sensor()), &mut raw).unwrap().len();
        let crc = CRC32.checksum(&raw[..len]).to_le_bytes();
        raw[len..len + 4].copy_from_slice(&crc);
        let mut wire = [0u8; 80];
        let m = cobs::try_encode(&raw[..len + 4], &mut wire).unwrap();
        assert_eq!(decode_sensor(&wire[..m]), Err(FrameError::Version { found: next }));
        let needed = encode_sensor(&sensor(), &mut buf).unwrap();
        assert!(matches!(encode_sensor(&sensor(), &mut buf[..needed - 1]), Err(FrameError::BufferTooSmall { .. })));
        assert_eq!(decode_sensor(&[]), Err(FrameError::Empty));
        assert_eq!(decode_sensor(&[0]), Err(FrameError::Empty));
        assert_eq!(decode_sensor(&[5u8; 200]), Err(FrameError::TooLong));
    }

    #[test]
    fn every_bit_flip_and_truncation_is_caught() {
        for which in 0..3 {
            let mut buf = [0u8; FRAME_MAX];
            let n = match which {
                0 => encode_sensor(&sensor(), &mut buf),
                1 => encode_actuator(&actuator(), &mut buf),
                _ => encode_config(&config(), &mut buf),
            }
            .unwrap();
            let good = decode_any(&buf[..n]).unwrap();
            for byte in 0..n - 1 {
                for bit in 0..8 {
                    let mut b = buf;
                    b[byte] ^= 1 << bit;
                    assert!(decode_any(&b[..n]).is_err(), "flip {byte}.{bit} accepted");
                }
            }
            for cut in 0..n - 1 {
                assert!(decode_any(&buf[..cut]).is_err(), "cut at {cut} accepted");
            }
            assert_eq!(decode_any(&buf[..n]).unwrap(), good);
        }
    }

    #[test]
    fn receiver_splits_a_stream_and_resyncs_after_garbage() {
        let mut stream = std::vec::Vec::new();
        let mut buf = [0u8; FRAME_MAX];
        stream.extend_from_slice(&[0, 0]);
        let n = encode_sensor(&sensor(), &mut buf).unwrap();
        stream.extend_from_slice(&buf[..n]);
        stream.extend_from_slice(&[0x11; 300]); // garbage without terminator, longer than any frame
        stream.push(0);
        stream.extend_from_slice(&[0x42, 0x43, 0]); // short garbage
        let m = encode_config(&config(), &mut buf).unwrap();
        stream.extend_from_slice(&buf[..m]);
        let mut rx = FrameReceiver::new();
        let out: std::vec::Vec<_> = stream.iter().filter_map(|&b| rx.push(b)).collect();
        assert_eq!(out.len(), 4);
        assert_eq!(out[0], Ok(Frame::Sensor(sensor())));
        assert_eq!(out[1], Err(FrameError::TooLong));
        assert!(out[2].is_err());
        assert_eq!(out[3], Ok(Frame::Config(config())));
    }

    /// The fields of a parsed sensor frame as bits (NaN payloads compare too).
    /// seq, sensor_seq, law, mode, faults and the floats as their bits (NaN equals itself).
    type ActuatorBits = (u32, u32, u8, u8, u16, [u32; 5]);

    /// Every field of an actuator frame, comparable.
    fn actuator_bits(r: Result<ActuatorFrame, FrameError>) -> Result<ActuatorBits, FrameError> {
        r.map(|f| {
            let d = f.diag;
            let v = [f.current_cmd_a, d.rho_m2, d.s, d.q, d.demand_pa_s];
            (f.seq, f.sensor_seq, f.law as u8, f.mode as u8, f.faults.0, v.map(f32::to_bits))
        })
    }

    #[test]
    fn the_sensor_encoder_writes_postcards_bytes() {
        let edges = [(0u32, 0u64), (127, 127), (128, 128), (u32::MAX, u64::MAX), (0x1000_0000, 1 << 63)];
        for (k, (seq, time_us)) in edges.into_iter().enumerate() {
            let bits = (k as u32).wrapping_mul(2_654_435_761);
            let f = SensorFrame {
                seq,
                time_us,
                probes_m: [f32::NAN, -0.0, f32::INFINITY, f32::from_bits(bits)],
                coil_current_a: f32::from_bits(bits.rotate_left(9)),
                ..sensor()
            };
            let (mut a, mut b) = ([0u8; FRAME_MAX], [0u8; FRAME_MAX]);
            let n = encode_sensor(&f, &mut a).unwrap();
            let m = encode_frame(FrameKind::Sensor, &f, &mut b).unwrap();
            assert_eq!(a[..n], b[..m], "{f:?}");
            for short in [0, 1, SENSOR_FRAME_MAX - 1] {
                let mut c = [0u8; FRAME_MAX];
                let too_small = Err(FrameError::BufferTooSmall { needed: SENSOR_FRAME_MAX });
                assert_eq!(encode_sensor(&f, &mut c[..short]), too_small);
            }
        }
    }

    #[test]
    fn the_actuator_parser_is_postcards_on_the_edge_cases() {
        let mut good = [0u8; 64];
        for law in LawKind::ALL {
            for mode in Mode::ALL {
                for faults in [0u16, 0x7f, 0x80, 0x3fff, 0x4000, u16::MAX] {
                    let f = ActuatorFrame { law, mode, faults: Faults(faults), ..actuator() };
                    let n = postcard::to_slice(&f, &mut good).unwrap().len();
                    for len in [0, n - 1, n, n + 1] {
                        let p = &good[..len.min(good.len())];
                        assert_eq!(actuator_bits(parse_actuator(p)), actuator_bits(parse_payload(p)), "{f:?} {len}");
                    }
                }
            }
        }
        // past the last variant, over-long variant indices, a fault word past 16 bits
        let head = [0x01, 0x02, 0, 0, 0x80, 0x3f];
        for tail in [&[0x08, 0x00][..], &[0x00, 0x04], &[0x88, 0x80, 0x80, 0x80, 0x10], &[0x02, 0x01, 0xff, 0xff, 0x04]]
        {
            let mut p = std::vec::Vec::from(head);
            p.extend_from_slice(tail);
            p.extend_from_slice(&[0x00; 20]);
            assert_eq!(actuator_bits(parse_actuator(&p)), actuator_bits(parse_payload(&p)), "{tail:?}");
        }
    }

    fn sensor_bits(r: Result<SensorFrame, FrameError>) -> Result<(u32, u64, [u32; 7]), FrameError> {
        r.map(|f| {
            let [a, b, c, d] = f.probes_m;
            let v = [a, b, c, d, f.coil_current_a, f.speed_rad_s, f.keyphasor_phase_rad];
            (f.seq, f.time_us, v.map(f32::to_bits))
        })
    }

    #[test]
    fn the_sensor_parser_is_postcards_on_the_edge_cases() {
        let mut good = [0u8; 64];
        for (seq, t) in [(0u32, 0u64), (u32::MAX, u64::MAX), (0x7f, 0x80), (0x1000_0000, 1 << 63)] {
            let f = SensorFrame { seq, time_us: t, ..sensor() };
            let n = postcard::to_slice(&f, &mut good).unwrap().len();
            for len in 0..=n + 1 {
                let p = &good[..len];
                assert_eq!(sensor_bits(parse_sensor(p)), sensor_bits(parse_payload(p)), "{seq} {t} {len}");
            }
        }
        // over-long and overflowing varints
        for bad in [&[0xff, 0xff, 0xff, 0xff, 0x10][..], &[0xff, 0xff, 0xff, 0xff, 0x0f], &[0x80; 6], &[0x80, 0x00]] {
            let mut p = std::vec::Vec::from(bad);
            p.extend_from_slice(&[0x05; 40]);
            assert_eq!(sensor_bits(parse_sensor(&p)), sensor_bits(parse_payload(&p)), "{bad:?}");
            let mut q = std::vec![0x01];
            q.extend_from_slice(bad);
            q.extend_from_slice(&[0x05; 40]);
            assert_eq!(sensor_bits(parse_sensor(&q)), sensor_bits(parse_payload(&q)), "time {bad:?}");
        }
    }

    /// postcard's bytes of `v`.
    fn postcard_bytes<T: Serialize>(v: &T) -> std::vec::Vec<u8> {
        let mut buf = [0u8; 256];
        postcard::to_slice(v, &mut buf).expect("serialises").to_vec()
    }

    /// A parse result as postcard's bytes of the value (bit-exact, NaN included), or the error.
    fn reencoded<T: Serialize>(r: Result<T, FrameError>) -> Result<std::vec::Vec<u8>, FrameError> {
        r.map(|v| postcard_bytes(&v))
    }

    /// Every truncation (and one byte more) of each valid payload, and over-long or overflowing varints in each
    /// varint field of the link frames: the hand parsers give what postcard gives.
    #[test]
    fn the_link_frame_parsers_are_postcards_on_the_edge_cases() {
        let c = ConfigFrame {
            seq: u32::MAX,
            auth: ConfigAuth { link_id: 9, timestamp: u64::MAX, signature: [0xa5; 6] },
            ..config()
        };
        let d = |op| DesignFrame { seq: 0x4000, op };
        let designs = [
            d(DesignOp::Query),
            d(DesignOp::Hold),
            d(DesignOp::Begin { total_len: u32::MAX, crc: 0x8000_0000, fingerprint: [0xff; FINGERPRINT_LEN] }),
            d(DesignOp::Chunk { index: u16::MAX, len: 16, data: core::array::from_fn(|i| i as u8) }),
            d(DesignOp::Commit),
            d(DesignOp::Abort),
        ];
        let check = |p: &[u8]| {
            assert_eq!(reencoded(parse_config(p)), reencoded(parse_payload::<ConfigFrame>(p)), "config {p:?}");
            assert_eq!(reencoded(parse_design(p)), reencoded(parse_payload::<DesignFrame>(p)), "design {p:?}");
            assert_eq!(reencoded(parse_status_query(p)), reencoded(parse_payload::<StatusQuery>(p)), "query {p:?}");
        };
        let mut payloads = std::vec![postcard_bytes(&c), postcard_bytes(&StatusQuery { seq: 300 })];
        payloads.extend(designs.iter().map(postcard_bytes));
        for p in &payloads {
            for len in 0..=p.len() {
                check(&p[..len]);
            }
            let mut longer = p.clone();
            longer.push(0);
            check(&longer);
        }
        // a bad varint in place of each leading varint, and variant indices one past the last
        for bad in [
            &[0xff, 0xff, 0xff, 0xff, 0x10][..],
            &[0xff, 0xff, 0xff, 0xff, 0x0f],
            &[0x80; 6],
            &[0x80, 0x00],
            &[0x06],
            &[0x02],
            &[0x08],
        ] {
            for p in &payloads {
                for at in 0..3.min(p.len()) {
                    let mut q = p[..at].to_vec();
                    q.extend_from_slice(bad);
                    q.extend_from_slice(&p[at + 1..]);
                    check(&q);
                }
            }
        }
    }

    proptest! {
        #[test]
        fn the_actuator_parser_is_postcards_on_any_bytes(
            v in proptest::collection::vec(prop_oneof![Just(0u8), Just(0x80u8), Just(0xffu8), 0u8..9, any::<u8>()], 0..48)
        ) {
            prop_assert_eq!(actuator_bits(parse_actuator(&v)), actuator_bits(parse_payload(&v)));
        }

        #[test]
        fn the_sensor_encoder_is_postcards_on_any_frame(seq in any::<u32>(), time_us in any::<u64>(),
                                                         v in any::<[u32; 7]>()) {
            let [a, b, c, d, i, w, p] = v.map(f32::from_bits);
            let f = SensorFrame {
                seq, time_us, probes_m: [a, b, c, d], coil_current_a: i, speed_rad_s: w, keyphasor_phase_rad: p,
            };
            let (mut x, mut y) = ([0u8; FRAME_MAX], [0u8; FRAME_MAX]);
            let n = encode_sensor(&f, &mut x).unwrap();
            let m = encode_frame(FrameKind::Sensor, &f, &mut y).unwrap();
            prop_assert_eq!(&x[..n], &y[..m]);
        }

        #[test]
        fn the_link_frame_parsers_are_postcards_on_any_bytes(
            v in proptest::collection::vec(prop_oneof![Just(0u8), Just(0x80u8), Just(0xffu8), 0u8..9, any::<u8>()], 0..100)
        ) {
            prop_assert_eq!(reencoded(parse_config(&v)), reencoded(parse_payload::<ConfigFrame>(&v)));
            prop_assert_eq!(reencoded(parse_design(&v)), reencoded(parse_payload::<DesignFrame>(&v)));
            prop_assert_eq!(reencoded(parse_status_query(&v)), reencoded(parse_payload::<StatusQuery>(&v)));
        }

        #[test]
        fn the_sensor_parser_is_postcards_on_any_bytes(
            v in proptest::collection::vec(prop_oneof![Just(0u8), Just(0x80u8), Just(0xffu8), any::<u8>()], 0..48)
        ) {
            prop_assert_eq!(sensor_bits(parse_sensor(&v)), sensor_bits(parse_payload(&v)));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]

        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = decode_sensor(&bytes);
            let _ = decode_actuator(&bytes);
            let _ = decode_config(&bytes);
            let _ = decode_any(&bytes);
            let mut rx = FrameReceiver::new();
            for b in bytes {
                let _ = rx.push(b);
            }
        }

        #[test]
        fn short_frames_decode_as_through_the_full_buffer(seq in any::<u32>(), t in any::<u64>(),
                                                          p in any::<[f32; 4]>(), pos in 0usize..64,
                                                          mask in any::<u8>(), cut in 0usize..3,
                                                          junk in proptest::collection::vec(any::<u8>(), 0..60)) {
            let s = SensorFrame { seq, time_us: t, probes_m: p, ..sensor() };
            let mut buf = [0u8; SENSOR_FRAME_MAX];
            let n = encode_sensor(&s, &mut buf).unwrap();
            if let Some(b) = buf.get_mut(pos % n) {
                *b ^= mask;
            }
            for bytes in [&buf[..n - cut.min(n)], &junk[..]] {
                let mut full = [0u8; RAW_CAP];
                let through_full = unwrap_frame(bytes, &mut full).and_then(controller_frame);
                prop_assert_eq!(std::format!("{:?}", decode_to_controller(bytes)), std::format!("{:?}", through_full));
            }
        }

        #[test]
        fn random_corruption_is_caught(seq in any::<u32>(), t in any::<u64>(), p in any::<[f32; 4]>(),
                                       pos in 0usize..64, mask in 1u8..=255) {
            let s = SensorFrame { seq, time_us: t, probes_m: p, ..sensor() };
            let mut buf = [0u8; FRAME_MAX];
            let n = encode_sensor(&s, &mut buf).unwrap();
            let back = decode_sensor(&buf[..n]).unwrap();
            prop_assert_eq!(back.seq, s.seq);
            prop_assert_eq!(back.time_us, s.time_us);
            prop_assert!(back.probes_m.iter().zip(p.iter()).all(|(a, b)| a.to_bits() == b.to_bits()));
            let i = pos % (n - 1);
            buf[i] ^= mask;
            prop_assert!(decode_sensor(&buf[..n]).is_err());
        }
    }
}
