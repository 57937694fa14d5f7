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
