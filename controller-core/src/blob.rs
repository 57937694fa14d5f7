//! Binary blobs for model data loaded at run time (reduced model, Takagi-Sugeno model).
//!
//! Layout, which is exactly what postcard produces for the tuple `(header, f32, f32, ...)` followed by postcard's
//! CRC-32 flavour: the postcard header `BlobHeader { magic: [u8; 4], format: u8, dim: u16 (varint) }`, then every
//! float as 4 little-endian bytes in the field order documented by the data type, then the CRC-32 (ISO-HDLC, the
//! common "CRC-32") of all preceding bytes, little-endian. Floats are written by hand because serde has no impl for
//! arrays of a const-generic length; the bytes are the same.

use serde::{Deserialize, Serialize};

pub(crate) use mrsfd_protocol::CRC32;

pub(crate) use mrsfd_protocol::CRC_LEN;

/// Why a blob was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum BlobError {
    /// The output buffer is shorter than the blob.
    BufferTooSmall { needed: usize },
    /// The input is not exactly the blob length for this type and dimension.
    Length { expected: usize, found: usize },
    /// The CRC-32 over the blob does not match its trailer.
    Crc,
    /// The header could not be read or names another kind of blob.
    Magic,
    /// The blob format version is not the one this build reads.
    Format { expected: u8, found: u8 },
    /// The blob was written for another dimension (states or rules).
    Dimension { expected: usize, found: usize },
    /// The blob's dimension is outside what this build can hold (`min..=max` states or rules).
    Capacity { min: usize, max: usize, found: usize },
}

impl core::fmt::Display for BlobError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BlobError::BufferTooSmall { needed } => write!(f, "buffer too small: {needed} bytes needed"),
            BlobError::Length { expected, found } => write!(f, "blob length {found}, expected {expected}"),
            BlobError::Crc => write!(f, "blob CRC-32 mismatch"),
            BlobError::Magic => write!(f, "not a blob of this kind"),
            BlobError::Format { expected, found } => write!(f, "blob format {found}, expected {expected}"),
            BlobError::Dimension { expected, found } => write!(f, "blob dimension {found}, expected {expected}"),
            BlobError::Capacity { min, max, found } => {
                write!(f, "blob dimension {found}, this build holds {min} ..= {max}")
            }
        }
    }
}

/// Current blob format version.
pub(crate) const FORMAT: u8 = 1;

#[derive(Serialize, Deserialize, PartialEq, Debug)]
struct BlobHeader {
    magic: [u8; 4],
    format: u8,
    dim: u16,
}

/// Largest postcard encoding of the header: 4 + 1 + 3 (u16 varint).
const HEADER_MAX: usize = 8;

/// A data type made of `f32` fields only, visited in a fixed order (the blob's field order).
pub(crate) trait FloatFields {
    /// Four magic bytes naming the blob kind.
    const MAGIC: [u8; 4];
    /// Number of floats.
    const COUNT: usize;
    /// The dimension recorded in the header (states, rules).
    const DIM: usize;
    fn visit(&self, f: &mut dyn FnMut(f32));
    fn visit_mut(&mut self, f: &mut dyn FnMut(&mut f32));
}

/// Exact length of a blob for `T`, given the header length for its dimension.
pub(crate) fn blob_len<T: FloatFields>() -> usize {
    header_len(T::DIM) + 4 * T::COUNT + CRC_LEN
}

fn header_len(dim: usize) -> usize {
    // varint u16: 1 byte below 128, 2 below 16384, else 3
    5 + if dim < 0x80 {
        1
    } else if dim < 0x4000 {
        2
    } else {
        3
    }
}

fn dim_u16<T: FloatFields>() -> u16 {
    u16::try_from(T::DIM).unwrap_or(u16::MAX)
}

/// Writes the blob of `data` into `buf`, returns the length used.
pub(crate) fn encode<T: FloatFields>(data: &T, buf: &mut [u8]) -> Result<usize, BlobError> {
    let needed = blob_len::<T>();
    let out = buf.get_mut(..needed).ok_or(BlobError::BufferTooSmall { needed })?;
    let header = BlobHeader { magic: T::MAGIC, format: FORMAT, dim: dim_u16::<T>() };
    let head_len = postcard::to_slice(&header, out).map_err(|_| BlobError::BufferTooSmall { needed })?.len();
    let (body, crc_out) = out.split_at_mut(needed - CRC_LEN);
    let mut chunks = body.get_mut(head_len..).unwrap_or_default().chunks_exact_mut(4);
    data.visit(&mut |v| {
        if let Some(c) = chunks.next() {
            c.copy_from_slice(&v.to_le_bytes());
        }
    });
    crc_out.copy_from_slice(&CRC32.checksum(body).to_le_bytes());
    Ok(needed)
}

/// Checks the CRC trailer of `bytes` and returns the bytes before it.
pub(crate) fn check_crc(bytes: &[u8]) -> Result<&[u8], BlobError> {
    mrsfd_protocol::check_crc(bytes).ok_or(BlobError::Crc)
}

/// The floats of a checked blob, in field order.
pub(crate) struct Floats<'a>(core::slice::ChunksExact<'a, u8>);

impl Iterator for Floats<'_> {
    type Item = f32;
    fn next(&mut self) -> Option<f32> {
        let b: [u8; 4] = self.0.next()?.try_into().ok()?;
        Some(f32::from_le_bytes(b))
    }
}

impl Floats<'_> {
    /// The next float; 0 past the end (cannot happen once the length was checked).
    pub(crate) fn take_f32(&mut self) -> f32 {
        self.next().unwrap_or(0.0)
    }
}

/// Reads the header of a blob of kind `magic` whose dimension must lie in `dims`, checks its exact length for
/// `count(dim)` floats and its CRC; returns the dimension and the floats. The header is read first, so that a blob
/// of another kind or dimension gets the precise error, not "length".
pub(crate) fn decode_dyn(
    bytes: &[u8],
    magic: [u8; 4],
    dims: core::ops::RangeInclusive<usize>,
    count: fn(usize) -> usize,
) -> Result<(usize, Floats<'_>), BlobError> {
    let (header, _) = postcard::take_from_bytes::<BlobHeader>(bytes.get(..HEADER_MAX.min(bytes.len())).unwrap_or(&[]))
        .map_err(|_| BlobError::Magic)?;
    if header.magic != magic {
        return Err(BlobError::Magic);
    }
    if header.format != FORMAT {
        return Err(BlobError::Format { expected: FORMAT, found: header.format });
    }
    let dim = usize::from(header.dim);
    if !dims.contains(&dim) {
        return Err(if dims.start() == dims.end() {
            BlobError::Dimension { expected: *dims.start(), found: dim }
        } else {
            BlobError::Capacity { min: *dims.start(), max: *dims.end(), found: dim }
        });
    }
    let expected = header_len(dim) + 4 * count(dim) + CRC_LEN;
    if bytes.len() != expected {
        return Err(BlobError::Length { expected, found: bytes.len() });
    }
    let body = check_crc(bytes)?;
    Ok((dim, Floats(body.get(header_len(dim)..).unwrap_or_default().chunks_exact(4))))
}

/// Reads a blob into `data` (whose previous contents are overwritten). Finiteness is the caller's check.
pub(crate) fn decode_into<T: FloatFields>(bytes: &[u8], data: &mut T) -> Result<(), BlobError> {
    let (_, mut floats) = decode_dyn(bytes, T::MAGIC, T::DIM..=T::DIM, |_| T::COUNT)?;
    data.visit_mut(&mut |v| *v = floats.take_f32());
    Ok(())
}

/// The inherent blob methods of a [`FloatFields`] type that has a `const fn zeroed()`: written once here.
macro_rules! blob_methods {
    () => {
        /// Exact blob length of this type.
        pub fn blob_len() -> usize {
            crate::blob::blob_len::<Self>()
        }

        /// Writes the blob (layout: the `blob` module doc) into `buf`; returns the length used.
        pub fn to_blob(&self, buf: &mut [u8]) -> Result<usize, crate::BlobError> {
            crate::blob::encode(self, buf)
        }

        /// Reads a blob written by `to_blob` for the same dimension. Values are not range-checked here: the
        /// checked constructor (`from_data`) does that.
        pub fn from_blob(bytes: &[u8]) -> Result<Self, crate::BlobError> {
            let mut d = Self::zeroed();
            crate::blob::decode_into(bytes, &mut d)?;
            Ok(d)
        }
    };
}
pub(crate) use blob_methods;

/// Visits every element of a row-major 2-D array.
pub(crate) fn visit_rows<const C: usize>(rows: &[[f32; C]], f: &mut dyn FnMut(f32)) {
    rows.iter().flatten().for_each(|&v| f(v));
}

/// Visits every element of a row-major 2-D array mutably.
pub(crate) fn visit_rows_mut<const C: usize>(rows: &mut [[f32; C]], f: &mut dyn FnMut(&mut f32)) {
    rows.iter_mut().flatten().for_each(f);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_length_matches_postcard() {
        for dim in [0u16, 1, 6, 127, 128, 300, 16383, 16384, u16::MAX] {
            let mut buf = [0u8; 16];
            let h = BlobHeader { magic: *b"ABCD", format: FORMAT, dim };
            let n = postcard::to_slice(&h, &mut buf).unwrap().len();
            assert_eq!(n, header_len(dim as usize), "dim {dim}");
            assert!(n <= HEADER_MAX);
        }
    }
}
