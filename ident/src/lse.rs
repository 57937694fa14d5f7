//! Least-squares step of the hybrid learning: with the premises fixed, the TS output is linear in the consequents,
//! y(x) = sum_i wbar_i(x) (slope_i x + offset_i), so [slope_1, offset_1, ..., slope_R, offset_R] solve a linear
//! least-squares problem A theta ~ y with the rows [wbar_1 x, wbar_1, ..., wbar_R x, wbar_R].
//!
//! Solved by a singular value decomposition (not the normal equations) because a rule that barely fires on the data
//! makes its two columns nearly zero: the SVD then returns the minimum-norm solution instead of amplifying noise.

use crate::error::{check_finite, IdentError};
use crate::ts::TsSystem;
use nalgebra::{DMatrix, DVector};

/// The regression matrix of the consequents for inputs `xs`: N rows, 2 R columns (slope, offset per rule).
pub fn design_matrix(ts: &TsSystem, xs: &[f64]) -> DMatrix<f64> {
    let r = ts.rules.len();
    let mut a = DMatrix::zeros(xs.len(), 2 * r);
    let mut firing = vec![0.0; r];
    for (row, &x) in xs.iter().enumerate() {
        ts.normalized_firing(x, &mut firing);
        for (i, &w) in firing.iter().enumerate() {
            a[(row, 2 * i)] = w * x;
            a[(row, 2 * i + 1)] = w;
        }
    }
    a
}

/// Minimum-norm least-squares solution of `a theta ~ b`; singular values below `rcond * sigma_max` count as zero.
pub fn solve_least_squares(a: &DMatrix<f64>, b: &DVector<f64>, rcond: f64) -> Result<DVector<f64>, IdentError> {
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let theta = svd.solve(b, rcond * smax).map_err(|_| IdentError::Numerical("least-squares SVD solve"))?;
    if theta.iter().all(|v| v.is_finite()) {
        Ok(theta)
    } else {
        Err(IdentError::Numerical("least-squares SVD solve"))
    }
}

/// Relative singular-value cut-off of the consequent solve: about 1e4 times machine precision, small enough that any
/// rule which fires measurably keeps its own consequent.
pub const RCOND: f64 = 1e-12;

/// Replace the consequents of `ts` by the least-squares fit to (xs, ys); returns the residual sum of squares.
pub fn fit_consequents(ts: &mut TsSystem, xs: &[f64], ys: &[f64]) -> Result<f64, IdentError> {
    if xs.len() != ys.len() {
        return Err(IdentError::LengthMismatch { field: "lse.ys", len: ys.len(), expected: xs.len() });
    }
    let unknowns = 2 * ts.rules.len();
    if xs.len() < unknowns {
        return Err(IdentError::TooFewSamples { field: "lse.xs", len: xs.len(), min: unknowns });
    }
    check_finite("lse.xs", xs)?;
    check_finite("lse.ys", ys)?;
    let a = design_matrix(ts, xs);
    let b = DVector::from_column_slice(ys);
    let theta = solve_least_squares(&a, &b, RCOND)?;
    for (i, rule) in ts.rules.iter_mut().enumerate() {
        rule.slope = theta[2 * i];
        rule.offset = theta[2 * i + 1];
    }
    Ok((a * theta - b).norm_squared())
}
