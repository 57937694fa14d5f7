//! COBS (consistent overhead byte stuffing) for the frames: the same bytes as the `cobs` 0.3 crate's `try_encode`,
//! and the same outcome of `decode` for any input without a zero byte, which the tests check against.
//!
//! Hand-written because the crate's byte-at-a-time state machines cost about 25 instructions per decoded byte on
//! the Cortex-M4 (1100 of a control period's instructions went into decoding the sensor frame, 480 into each
//! actuator frame's encode; `cargo xtask pil`), and each frame type's encoder carried its own copy.

/// Largest encoding of `source_len` bytes, without the terminator: one code byte per started run of 254 bytes.
pub const fn max_encoding_length(source_len: usize) -> usize {
    source_len + source_len.div_ceil(254)
}

/// COBS-encodes `buf[1..]` where it lies (`buf[0]` is the first code byte's slot); returns the encoded length,
/// `buf.len()`. `None` for no data or 254 data bytes or more, where a run may need a code byte of its own.
///
/// Below that every run is shorter than 254 bytes, so each data byte keeps its place and each zero becomes the
/// code byte of the run after it. Not inlined: one copy for every frame type.
///
/// The zeros are found a word at a time (`zero_bytes`): a frame has a few zeros among 30-40 bytes, and the byte
/// loop cost 7 instructions per byte on the M4 (`cargo xtask pil`). A word is a `usize`: 4 bytes on the MCU, 8 on
/// the host, whose SIL loop stuffs a frame each way every period.
#[inline(never)]
pub fn stuff_in_place(buf: &mut [u8]) -> Option<usize> {
    let len = buf.len();
    if len <= 1 || len > 254 {
        return None;
    }
    let mut code_at = 0usize;
    let mut k = 1usize;
    while k + WORD <= len {
        let word = buf.get(k..k + WORD).and_then(|w| <[u8; WORD]>::try_from(w).ok())?;
        // each zero of the word in turn, lowest address first
        let mut zeros = zero_bytes(usize::from_le_bytes(word));
        while zeros != 0 {
            let j = k + (zeros.trailing_zeros() / 8) as usize;
            *buf.get_mut(code_at)? = (j - code_at) as u8;
            code_at = j;
            zeros &= zeros - 1;
        }
        k += WORD;
    }
    for j in k..len {
        if buf.get(j) == Some(&0) {
            *buf.get_mut(code_at)? = (j - code_at) as u8;
            code_at = j;
        }
    }
    *buf.get_mut(code_at)? = (len - code_at) as u8;
    Some(len)
}

/// Bytes of the word the loops scan at a time.
const WORD: usize = core::mem::size_of::<usize>();
/// 0x01, 0x7F and 0x80 in every byte of a word.
const ONES: usize = usize::MAX / 0xFF;
const LOW7: usize = ONES * 0x7F;
const HIGH: usize = ONES * 0x80;

/// The top bit of each zero byte of `w`, and no other bit: `(b & 0x7F) + 0x7F` reaches the top bit for any
/// non-zero low bits without carrying into the next byte, and `| w` adds the bytes whose own top bit is set.
#[inline(always)]
fn zero_bytes(w: usize) -> usize {
    !(((w & LOW7) + LOW7) | w | LOW7)
}

/// True when a byte of `w` is zero (exact: the borrow of `w - 0x01..01` reaches a byte's top bit through a zero
/// byte only, and `!w` drops the bytes whose own top bit was set).
#[inline(always)]
fn has_zero_byte(w: usize) -> bool {
    w.wrapping_sub(ONES) & !w & HIGH != 0
}

/// Why a byte string does not decode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// The decoded bytes do not fit the destination.
    TooLong,
    /// Not a COBS encoding: a run announced by a code byte ends early (or the input is empty).
    Invalid,
}

/// Decodes `src` (one frame without its terminator) into `dest`; returns the decoded length. A zero byte anywhere
/// in `src` makes it [`DecodeError::Invalid`] (a terminator inside a frame; the crate would stop there instead).
///
/// The copy looks for that zero as it goes, a word at a time: one pass, where a search for zeros first and a
/// `memcpy` of each run after it took twice the instructions on the M4 (short runs, unaligned), and the byte loop
/// 9 instructions per byte.
#[inline(never)]
pub fn decode(src: &[u8], dest: &mut [u8]) -> Result<usize, DecodeError> {
    if src.is_empty() {
        return Err(DecodeError::Invalid);
    }
    let (mut r, mut w) = (0usize, 0usize);
    while let Some(&code) = src.get(r) {
        if code == 0 {
            return Err(DecodeError::Invalid);
        }
        r += 1;
        let run = usize::from(code) - 1;
        let data = src.get(r..).unwrap_or_default();
        let take = run.min(data.len());
        let out = dest.get_mut(w..w + take).ok_or(DecodeError::TooLong)?;
        let run_bytes = data.get(..take).unwrap_or_default();
        // a word per pass (an unaligned word load and store), then the rest one by one
        let (mut src_words, mut out_words) = (run_bytes.chunks_exact(WORD), out.chunks_exact_mut(WORD));
        for (o, s) in (&mut out_words).zip(&mut src_words) {
            let word: [u8; WORD] = s.try_into().map_err(|_| DecodeError::Invalid)?;
            if has_zero_byte(usize::from_le_bytes(word)) {
                return Err(DecodeError::Invalid);
            }
            o.copy_from_slice(&word);
        }
        for (o, &b) in out_words.into_remainder().iter_mut().zip(src_words.remainder()) {
            if b == 0 {
                return Err(DecodeError::Invalid);
            }
            *o = b;
        }
        r += take;
        w += take;
        if take < run {
            // the terminator came inside the run
            return Err(DecodeError::Invalid);
        }
        if code != 0xFF && r < src.len() {
            *dest.get_mut(w).ok_or(DecodeError::TooLong)? = 0;
            w += 1;
        }
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::vec::Vec;

    fn crate_decode(src: &[u8], cap: usize) -> Result<Vec<u8>, DecodeError> {
        let mut d = std::vec![0u8; cap];
        match ::cobs::decode(src, &mut d) {
            Ok(n) => Ok(d[..n].to_vec()),
            Err(::cobs::DecodeError::TargetBufTooSmall) => Err(DecodeError::TooLong),
            Err(_) => Err(DecodeError::Invalid),
        }
    }

    fn ours_decode(src: &[u8], cap: usize) -> Result<Vec<u8>, DecodeError> {
        let mut d = std::vec![0u8; cap];
        decode(src, &mut d).map(|n| d[..n].to_vec())
    }

    /// Bytes with many zeros and many long non-zero runs (the 254-byte boundary).
    fn bytes(max: usize) -> impl Strategy<Value = Vec<u8>> {
        prop_oneof![
            proptest::collection::vec(any::<u8>(), 0..max),
            proptest::collection::vec(prop_oneof![Just(0u8), 1u8..=255], 0..max),
            (0usize..max, 0usize..4).prop_map(|(n, z)| {
                let mut v: Vec<u8> = (0..n).map(|i| (i % 255 + 1) as u8).collect();
                for k in 0..z.min(n) {
                    v[(k * 97) % n] = 0;
                }
                v
            }),
        ]
    }

    fn crate_encode(v: &[u8]) -> Vec<u8> {
        let mut b = std::vec![0u8; ::cobs::max_encoding_length(v.len())];
        let n = ::cobs::try_encode(v, &mut b).unwrap();
        b[..n].to_vec()
    }

    fn stuffed(v: &[u8]) -> Option<Vec<u8>> {
        let mut buf = std::vec![0u8; v.len() + 1];
        buf[1..].copy_from_slice(v);
        stuff_in_place(&mut buf).map(|n| buf[..n].to_vec())
    }

    #[test]
    fn the_longest_one_run_frames_stuff_as_the_crate_encodes_them() {
        for n in [1usize, 2, 252, 253] {
            for zero_at in [None, Some(0), Some(n / 2), Some(n - 1)] {
                let mut v: Vec<u8> = (0..n).map(|i| (i % 250 + 1) as u8).collect();
                if let Some(z) = zero_at {
                    v[z] = 0;
                }
                assert_eq!(stuffed(&v), Some(crate_encode(&v)), "n {n} zero at {zero_at:?}");
                assert_eq!(max_encoding_length(n), ::cobs::max_encoding_length(n), "n {n}");
                assert_eq!(ours_decode(&crate_encode(&v), n), Ok(v.clone()), "n {n}");
            }
        }
        assert_eq!(stuffed(&[]), None);
        assert_eq!(stuffed(&[7u8; 254]), None);
        for n in [254usize, 255, 507, 508, 509] {
            assert_eq!(max_encoding_length(n), ::cobs::max_encoding_length(n), "n {n}");
            let v: Vec<u8> = (0..n).map(|i| (i % 250 + 1) as u8).collect();
            assert_eq!(ours_decode(&crate_encode(&v), n), Ok(v), "n {n}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        #[test]
        fn stuffing_in_place_equals_the_crate_and_round_trips(v in bytes(253)) {
            match stuffed(&v) {
                Some(enc) => {
                    prop_assert_eq!(&enc, &crate_encode(&v));
                    prop_assert!(!enc.contains(&0));
                    prop_assert_eq!(ours_decode(&enc, v.len()), Ok(v.clone()));
                }
                None => prop_assert!(v.is_empty()),
            }
        }

        #[test]
        fn decoding_any_zero_free_string_equals_the_crate(
            v in proptest::collection::vec(1u8..=255, 0..600),
            cap in 0usize..600,
        ) {
            prop_assert_eq!(ours_decode(&v, cap), crate_decode(&v, cap));
        }

        #[test]
        fn a_zero_byte_anywhere_is_invalid(mut v in proptest::collection::vec(1u8..=255, 1..300), at in any::<usize>()) {
            let k = at % v.len();
            v[k] = 0;
            prop_assert_eq!(ours_decode(&v, 600), Err(DecodeError::Invalid));
        }

        #[test]
        fn the_word_test_finds_exactly_the_words_with_a_zero_byte(
            w in any::<usize>(), zero_at in proptest::collection::vec(0usize..WORD + 1, 0..3)
        ) {
            let mut b = w.to_le_bytes();
            for z in zero_at {
                if let Some(x) = b.get_mut(z) {
                    *x = 0;
                }
            }
            prop_assert_eq!(has_zero_byte(usize::from_le_bytes(b)), b.contains(&0));
            let flags = b.map(|x| if x == 0 { 0x80u8 } else { 0 });
            prop_assert_eq!(zero_bytes(usize::from_le_bytes(b)), usize::from_le_bytes(flags));
        }

        #[test]
        fn decoding_short_codes_equals_the_crate(v in proptest::collection::vec(1u8..=6, 0..40), cap in 0usize..40) {
            prop_assert_eq!(ours_decode(&v, cap), crate_decode(&v, cap));
        }
    }
}
