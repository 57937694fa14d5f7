//! Authenticated config frames (feature `signing`): the [`ConfigAuth`] trailer's signature is the first 6 bytes of
//! SHA-256 over the 32-byte pre-shared key, the link id, the timestamp and the postcard encoding of the frame with
//! the signature zeroed. A receiver that requires it accepts a frame only with the right signature and a timestamp
//! above the last accepted one's (replays and reordering are refused), as MAVLink 2 does.

use postcard::experimental::max_size::MaxSize;
use sha2::{Digest, Sha256};

use crate::wire::{ConfigAuth, ConfigFrame};

/// Length of the pre-shared key, bytes.
pub const KEY_LEN: usize = 32;
/// Timestamps must stay below this (48 bits).
pub const TIMESTAMP_LIMIT: u64 = 1 << 48;

/// The signature of `c` (its `auth.signature` is ignored) under `key`.
pub fn signature(key: &[u8; KEY_LEN], c: &ConfigFrame) -> [u8; 6] {
    let unsigned = ConfigFrame { auth: ConfigAuth { signature: [0; 6], ..c.auth }, ..*c };
    let mut buf = [0u8; ConfigFrame::POSTCARD_MAX_SIZE];
    // the buffer holds the largest encoding by construction; an empty slice would only make the signature wrong
    let body = postcard::to_slice(&unsigned, &mut buf).map(|b| &*b).unwrap_or(&[]);
    let mut h = Sha256::new();
    h.update(key);
    h.update([c.auth.link_id]);
    h.update(c.auth.timestamp.to_le_bytes());
    h.update(body);
    let d = h.finalize();
    let mut out = [0u8; 6];
    out.copy_from_slice(&d[..6]);
    out
}

/// `c` signed under `key` by link `link_id` at `timestamp` (below [`TIMESTAMP_LIMIT`]).
pub fn sign(key: &[u8; KEY_LEN], c: &ConfigFrame, link_id: u8, timestamp: u64) -> ConfigFrame {
    let mut s = ConfigFrame { auth: ConfigAuth { link_id, timestamp, signature: [0; 6] }, ..*c };
    s.auth.signature = signature(key, &s);
    s
}

/// Why a frame is not authentic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AuthError {
    /// Missing or wrong signature.
    Signature,
    /// The timestamp does not grow past the last accepted one's, or is beyond 48 bits.
    Timestamp,
}

/// Checks `c` against `key` and the last accepted timestamp; on success returns the frame's timestamp (the new
/// last). The signature is compared in constant time.
pub fn verify(key: &[u8; KEY_LEN], c: &ConfigFrame, last_timestamp: Option<u64>) -> Result<u64, AuthError> {
    let want = signature(key, c);
    let diff = want.iter().zip(&c.auth.signature).fold(0u8, |acc, (a, b)| acc | (a ^ b));
    if diff != 0 {
        return Err(AuthError::Signature);
    }
    let t = c.auth.timestamp;
    if t >= TIMESTAMP_LIMIT || last_timestamp.is_some_and(|last| t <= last) {
        return Err(AuthError::Timestamp);
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::ConfigOp;

    const KEY: [u8; 32] = [7; 32];

    /// A frame signed under the key verifies; the same under another key, with any byte of the frame or of the
    /// signature changed, or replayed, does not.
    #[test]
    fn signatures_detect_forgery_and_replay() {
        let c = ConfigFrame { seq: 3, op: ConfigOp::Apply, safe_current_a: 1.0, ..Default::default() };
        let s = sign(&KEY, &c, 1, 1000);
        assert_eq!(verify(&KEY, &s, None), Ok(1000));
        assert_eq!(verify(&KEY, &s, Some(999)), Ok(1000));
        assert_eq!(verify(&KEY, &s, Some(1000)), Err(AuthError::Timestamp), "a replay");
        assert_eq!(verify(&[8; 32], &s, None), Err(AuthError::Signature), "another key");
        assert_eq!(verify(&KEY, &c, None), Err(AuthError::Signature), "unsigned");
        let tampered = ConfigFrame { safe_current_a: 0.5, ..s };
        assert_eq!(verify(&KEY, &tampered, None), Err(AuthError::Signature), "a changed field");
        let later = ConfigFrame { auth: ConfigAuth { timestamp: 2000, ..s.auth }, ..s };
        assert_eq!(verify(&KEY, &later, Some(1000)), Err(AuthError::Signature), "a moved timestamp");
        for k in 0..6 {
            let mut f = s;
            f.auth.signature[k] ^= 1;
            assert_eq!(verify(&KEY, &f, None), Err(AuthError::Signature), "signature byte {k}");
        }
        assert_eq!(verify(&KEY, &sign(&KEY, &c, 1, TIMESTAMP_LIMIT), None), Err(AuthError::Timestamp));
    }
}
