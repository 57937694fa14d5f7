//! One-input Takagi-Sugeno system with Gaussian memberships and first-order (linear) consequents, in f64.
//!
//! y(x) = sum_i w_i(x) (slope_i x + offset_i) / sum_i w_i(x), w_i(x) = exp(-(x - center_i)^2 / (2 sigma_i^2)).
//! This is the structure of the paper's Eqs. (31)-(32) and of `controller_core::fuzzy::TsModel`; the identification
//! works in f64 and only the export rounds to f32.

use crate::error::{check_finite, check_range, IdentError};

/// One rule: "IF x is Gauss(center, sigma) THEN y = slope x + offset".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rule {
    pub center: f64,
    pub sigma: f64,
    pub slope: f64,
    pub offset: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct TsSystem {
    pub rules: Vec<Rule>,
}

impl TsSystem {
    /// Rules from Gaussian premises with zero consequents (to be filled by least squares).
    pub fn from_premises(premises: &[(f64, f64)]) -> Result<Self, IdentError> {
        let rules = premises.iter().map(|&(center, sigma)| Rule { center, sigma, slope: 0.0, offset: 0.0 }).collect();
        let ts = Self { rules };
        ts.validate()?;
        Ok(ts)
    }

    pub fn validate(&self) -> Result<(), IdentError> {
        if self.rules.is_empty() {
            return Err(IdentError::TooFewSamples { field: "ts.rules", len: 0, min: 1 });
        }
        for r in &self.rules {
            check_finite("ts.rules[i].center", &[r.center])?;
            check_range("ts.rules[i].sigma", r.sigma, f64::MIN_POSITIVE, f64::MAX, "a finite sigma > 0")?;
            check_finite("ts.rules[i].slope", &[r.slope])?;
            check_finite("ts.rules[i].offset", &[r.offset])?;
        }
        Ok(())
    }

    /// Normalised firing strengths w_i / sum_k w_k at `x`, written into `out` (length = number of rules).
    ///
    /// Computed from the log-memberships shifted by their maximum, so the result stays finite far from every centre
    /// (plain exp() would underflow all w_i to 0 and give 0/0).
    pub fn normalized_firing(&self, x: f64, out: &mut [f64]) {
        let mut max_log = f64::NEG_INFINITY;
        for (o, r) in out.iter_mut().zip(&self.rules) {
            *o = -(x - r.center).powi(2) / (2.0 * r.sigma * r.sigma);
            max_log = max_log.max(*o);
        }
        let mut sum = 0.0;
        for o in out.iter_mut() {
            *o = (*o - max_log).exp();
            sum += *o;
        }
        out.iter_mut().for_each(|o| *o /= sum);
    }

    /// Output at `x`, using `firing` as scratch space (length = number of rules).
    pub fn eval_with(&self, x: f64, firing: &mut [f64]) -> f64 {
        self.normalized_firing(x, firing);
        firing.iter().zip(&self.rules).map(|(w, r)| w * (r.slope * x + r.offset)).sum()
    }

    pub fn eval(&self, x: f64) -> f64 {
        let mut firing = vec![0.0; self.rules.len()];
        self.eval_with(x, &mut firing)
    }

    /// Raw (un-normalised) membership of rule `i` at `x`, as drawn in a membership-function plot.
    pub fn membership(&self, i: usize, x: f64) -> f64 {
        let r = &self.rules[i];
        (-(x - r.center).powi(2) / (2.0 * r.sigma * r.sigma)).exp()
    }
}
