//! Errors of the identification: bad configuration or data, named by field with the expected range.

use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum IdentError {
    /// A configuration value or a data value outside its admissible range.
    #[error("`{field}` = {value} is out of range: expected {expected}")]
    OutOfRange { field: &'static str, value: f64, expected: &'static str },
    /// A data set too small for the requested operation.
    #[error("`{field}` has {len} entries: expected at least {min}")]
    TooFewSamples { field: &'static str, len: usize, min: usize },
    /// Two slices that must pair up element by element have different lengths.
    #[error("`{field}` has {len} entries but {expected} were expected")]
    LengthMismatch { field: &'static str, len: usize, expected: usize },
    /// A value rejected by a check that has no single number to report (e.g. the damper geometry).
    #[error("`{field}` is invalid: expected {expected}")]
    Invalid { field: &'static str, expected: &'static str },
    /// A numerical step failed (non-finite intermediate values, no singular value decomposition).
    #[error("numerical failure in {0}")]
    Numerical(&'static str),
}

/// Reject NaN / infinity and values outside `[lo, hi]` with an error naming `field`.
pub fn check_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<(), IdentError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(IdentError::OutOfRange { field, value, expected })
    }
}

/// Reject any non-finite entry of a data slice.
pub fn check_finite(field: &'static str, values: &[f64]) -> Result<(), IdentError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(IdentError::OutOfRange { field, value, expected: "a finite number" }),
        None => Ok(()),
    }
}
