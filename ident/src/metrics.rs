//! Table-1 style figures of a fit: RMSE, RMSE relative to the target range, error bounds and the regression line
//! of output on target (the paper's "Output ~ 1 * Target + 6.8e-05", Fig. 4).
//!
//! The error is target - output (the sign convention of MATLAB's fitting plots, which the paper's figures come from).

use crate::error::IdentError;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitMetrics {
    pub rmse: f64,
    /// RMSE divided by (max - min) of the target on the same set.
    pub rmse_rel: f64,
    pub err_min: f64,
    pub err_max: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Regression {
    pub slope: f64,
    pub intercept: f64,
}

fn check_pair(target: &[f64], output: &[f64]) -> Result<(), IdentError> {
    if target.len() != output.len() {
        return Err(IdentError::LengthMismatch { field: "metrics.output", len: output.len(), expected: target.len() });
    }
    if target.len() < 2 {
        return Err(IdentError::TooFewSamples { field: "metrics.target", len: target.len(), min: 2 });
    }
    Ok(())
}

pub fn fit_metrics(target: &[f64], output: &[f64]) -> Result<FitMetrics, IdentError> {
    check_pair(target, output)?;
    let errs: Vec<f64> = target.iter().zip(output).map(|(t, o)| t - o).collect();
    let rmse = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
    let (lo, hi) = min_max(target);
    if hi <= lo {
        return Err(IdentError::OutOfRange { field: "metrics.target (range)", value: hi - lo, expected: "> 0" });
    }
    let (err_min, err_max) = min_max(&errs);
    Ok(FitMetrics { rmse, rmse_rel: rmse / (hi - lo), err_min, err_max })
}

/// Least-squares line output = slope * target + intercept.
pub fn regression(target: &[f64], output: &[f64]) -> Result<Regression, IdentError> {
    check_pair(target, output)?;
    let n = target.len() as f64;
    let mt = target.iter().sum::<f64>() / n;
    let mo = output.iter().sum::<f64>() / n;
    let sto: f64 = target.iter().zip(output).map(|(t, o)| (t - mt) * (o - mo)).sum();
    let stt: f64 = target.iter().map(|t| (t - mt) * (t - mt)).sum();
    if stt <= 0.0 {
        return Err(IdentError::OutOfRange { field: "regression.target (variance)", value: stt, expected: "> 0" });
    }
    let slope = sto / stt;
    Ok(Regression { slope, intercept: mo - slope * mt })
}

pub fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}
