//! Shared helpers of the controller-core fuzz targets.
//!
//! Random bytes almost never carry a valid CRC-32, so a target fed only raw bytes would test the CRC check and
//! little else. Each loader target therefore also takes a "repaired" path: the fuzzer's bytes become the body of a
//! blob (or frame) whose header and CRC are made valid here, so the value checks behind the CRC are reached too.

/// The CRC-32 of blobs and frames (ISO-HDLC), as documented by controller-core.
pub const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Length of the blob header for a dimension below 128 (4 magic bytes, format byte, one-byte varint).
pub const SMALL_HEADER_LEN: usize = 6;

/// Rebuilds `template` (a valid blob) with its float section replaced by `body` (cycled or cut to length) and the
/// CRC trailer recomputed. `template` must have a small header (dimension < 128).
pub fn repaired_blob(template: &[u8], body: &[u8]) -> Vec<u8> {
    let mut out = template.to_vec();
    let end = out.len().saturating_sub(4);
    if body.is_empty() || end <= SMALL_HEADER_LEN {
        return out;
    }
    for (dst, src) in out[SMALL_HEADER_LEN..end].iter_mut().zip(body.iter().cycle()) {
        *dst = *src;
    }
    let crc = CRC32.checksum(&out[..end]).to_le_bytes();
    out[end..].copy_from_slice(&crc);
    out
}

/// Reads little-endian `f32`s from `bytes` (4 per value, missing bytes as zero).
pub fn floats(bytes: &[u8], n: usize) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let mut b = [0u8; 4];
            for (k, v) in b.iter_mut().enumerate() {
                *v = bytes.get(4 * i + k).copied().unwrap_or(0);
            }
            f32::from_le_bytes(b)
        })
        .collect()
}

/// Maps an arbitrary `f32` to a finite one of moderate size (for inputs that the API requires finite).
pub fn tame(v: f32, scale: f32) -> f32 {
    if v.is_finite() {
        (v % 1.0) * scale
    } else {
        0.0
    }
}

/// Runs an encoder into a buffer of `len` bytes and returns the bytes written (the templates of the targets).
pub fn encoded<E: core::fmt::Debug>(len: usize, encode: impl FnOnce(&mut [u8]) -> Result<usize, E>) -> Vec<u8> {
    let mut buf = vec![0u8; len];
    let n = encode(&mut buf).expect("valid data encodes into a buffer of its exact length");
    buf.truncate(n);
    buf
}

/// Wraps `payload` as the protocol does (version byte, kind byte, payload, CRC-32, COBS, terminator), so the fuzzer's
/// bytes reach the payload parser with a valid CRC. `payload` is cut so the frame stays within the receive buffer.
pub fn framed(version: u8, kind: u8, payload: &[u8]) -> Vec<u8> {
    let cap = controller_core::protocol::FRAME_MAX.saturating_sub(8);
    let mut raw = vec![version, kind];
    raw.extend_from_slice(&payload[..payload.len().min(cap)]);
    let crc = CRC32.checksum(&raw).to_le_bytes();
    raw.extend_from_slice(&crc);
    let mut out = vec![0u8; cobs::max_encoding_length(raw.len()) + 1];
    let n = cobs::encode(&raw, &mut out);
    out.truncate(n);
    out.push(0);
    out
}

/// The invariants every frame decoder must keep, for one frame type: never panics; an accepted frame re-encodes
/// within the documented wire size, and that encoding decodes back to the bit-identical frame (compared through a
/// second encoding, since frames may hold NaN); `decode_any` agrees with the typed decoder.
pub fn check_frame<T: Copy>(
    bytes: &[u8],
    decode: fn(&[u8]) -> Result<T, controller_core::protocol::FrameError>,
    encode: fn(&T, &mut [u8]) -> Result<usize, controller_core::protocol::FrameError>,
    wire_max: usize,
) -> Option<T> {
    let typed = decode(bytes);
    let any = controller_core::protocol::decode_any(bytes);
    let Ok(frame) = typed else {
        // the typed decoder may refuse a valid frame of another kind, never a frame of its own kind
        return None;
    };
    assert!(any.is_ok(), "typed decoder accepted what decode_any refused: {any:?}");
    let once = encoded(wire_max, |b| encode(&frame, b));
    assert!(once.len() <= wire_max);
    let back = decode(&once).expect("a re-encoded frame decodes");
    let twice = encoded(wire_max, |b| encode(&back, b));
    assert_eq!(once, twice, "re-encoding is not stable");
    Some(frame)
}

/// The body of the three frame-decoder targets: arbitrary bytes, CRC-valid frames of the decoder's own `kind` with
/// the fuzzer's bytes as payload (through [`check_frame`]), and CRC-valid frames of `other_kind` or another protocol
/// version, which must be refused.
pub fn frame_target<T: Copy>(
    data: &[u8],
    kind: u8,
    other_kind: u8,
    decode: fn(&[u8]) -> Result<T, controller_core::protocol::FrameError>,
    encode: fn(&T, &mut [u8]) -> Result<usize, controller_core::protocol::FrameError>,
    wire_max: usize,
) {
    use controller_core::protocol::{FrameError, PROTOCOL_VERSION};
    check_frame(data, decode, encode, wire_max);
    check_frame(&framed(PROTOCOL_VERSION, kind, data), decode, encode, wire_max);
    let other = decode(&framed(PROTOCOL_VERSION, other_kind, data));
    assert!(other.is_err(), "a frame of kind {other_kind} decoded as kind {kind}");
    let version = decode(&framed(PROTOCOL_VERSION.wrapping_add(1), kind, data));
    assert!(matches!(version, Err(FrameError::Version { .. })), "another version gave {:?}", version.err());
}
