//! ANFIS hybrid learning (Jang 1993) for the one-input TS system of [`crate::ts`].
//!
//! Each epoch: (1) forward pass, least squares for the linear consequents with the premises fixed ([`crate::lse`]);
//! (2) backward pass, one gradient step on the Gaussian centres and sigmas with the consequents fixed. The step has
//! length `step` in parameter space (Jang's eta = k / |grad E|); `step` grows by `step_increase` after four consecutive
//! reductions of the training error and shrinks by `step_decrease` after two consecutive increase/reduction pairs
//! (oscillation), the rule of Jang's paper and MATLAB's `anfis`.
//!
//! Stopping uses the validation error: the model returned is the one (premises + their least-squares consequents) of
//! the epoch with the smallest validation RMSE, and training stops once that has not improved by a relative
//! `min_improvement` for `patience` epochs (or at `max_epochs`, or when the training RMSE reaches `error_goal`).

use crate::error::{check_finite, check_range, IdentError};
use crate::lse::fit_consequents;
use crate::ts::TsSystem;

#[derive(Debug, Clone, PartialEq)]
pub struct AnfisConfig {
    pub max_epochs: usize,
    /// Initial step length k (MATLAB's default 0.01), in the units of the input.
    pub initial_step: f64,
    pub step_increase: f64,
    pub step_decrease: f64,
    pub patience: usize,
    pub min_improvement: f64,
    /// Lower bound on every sigma, so a Gaussian never collapses to a spike between samples.
    pub min_sigma: f64,
    /// Upper bound on every sigma (infinite: unbounded).
    pub max_sigma: f64,
    /// Interval the centres are projected back into after each step (`None`: unbounded, as in MATLAB's `anfis`).
    /// Keeping the centres on the data stops rules from migrating outside it, where their consequents are fitted
    /// only through the Gaussian tails and grow large (poorly conditioned in f32, erratic when extrapolating).
    pub center_range: Option<(f64, f64)>,
    /// Training RMSE at which to stop early (0 disables it).
    pub error_goal: f64,
}

impl Default for AnfisConfig {
    fn default() -> Self {
        Self {
            max_epochs: 20_000,
            initial_step: 0.01,
            step_increase: 1.1,
            step_decrease: 0.9,
            patience: 1_000,
            min_improvement: 1e-6,
            min_sigma: 1e-3,
            max_sigma: f64::INFINITY,
            center_range: None,
            error_goal: 0.0,
        }
    }
}

impl AnfisConfig {
    pub fn validate(&self) -> Result<(), IdentError> {
        check_range("anfis.max_epochs", self.max_epochs as f64, 1.0, f64::MAX, ">= 1")?;
        check_range("anfis.initial_step", self.initial_step, f64::MIN_POSITIVE, f64::MAX, "> 0")?;
        check_range("anfis.step_increase", self.step_increase, 1.0, 10.0, "1 <= rate <= 10")?;
        check_range("anfis.step_decrease", self.step_decrease, 0.01, 1.0, "0.01 <= rate <= 1")?;
        check_range("anfis.patience", self.patience as f64, 1.0, f64::MAX, ">= 1")?;
        check_range("anfis.min_improvement", self.min_improvement, 0.0, 1.0, "0 <= value <= 1")?;
        check_range("anfis.min_sigma", self.min_sigma, f64::MIN_POSITIVE, f64::MAX, "> 0")?;
        if self.max_sigma.is_nan() || self.max_sigma < self.min_sigma {
            return Err(IdentError::OutOfRange {
                field: "anfis.max_sigma",
                value: self.max_sigma,
                expected: ">= min_sigma",
            });
        }
        if let Some((lo, hi)) = self.center_range {
            check_finite("anfis.center_range", &[lo, hi])?;
            if hi < lo {
                return Err(IdentError::OutOfRange {
                    field: "anfis.center_range.1",
                    value: hi,
                    expected: ">= center_range.0",
                });
            }
        }
        check_range("anfis.error_goal", self.error_goal, 0.0, f64::MAX, ">= 0")
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochRecord {
    pub train_rmse: f64,
    pub validation_rmse: f64,
    pub step: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    ValidationStalled,
    ErrorGoal,
    MaxEpochs,
    /// The premise gradient vanished: the premises are at a stationary point.
    ZeroGradient,
}

#[derive(Debug, Clone, PartialEq)]
pub struct AnfisResult {
    pub model: TsSystem,
    /// 0-based epoch whose model is returned.
    pub best_epoch: usize,
    pub best_validation_rmse: f64,
    pub history: Vec<EpochRecord>,
    pub stop: StopReason,
}

/// Root-mean-square error of `ts` on (xs, ys).
pub fn rmse(ts: &TsSystem, xs: &[f64], ys: &[f64]) -> f64 {
    let mut firing = vec![0.0; ts.rules.len()];
    let sse: f64 = xs.iter().zip(ys).map(|(&x, &y)| (ts.eval_with(x, &mut firing) - y).powi(2)).sum();
    (sse / xs.len().max(1) as f64).sqrt()
}

/// Gradient of E = 1/2 sum (y_hat - y)^2 with respect to the premises, ordered [dE/dc_1, dE/dsigma_1, ...].
///
/// With normalised firing wbar_i and rule outputs f_i: d y_hat / d c_i = wbar_i (f_i - y_hat) (x - c_i) / sigma_i^2 and
/// d y_hat / d sigma_i = wbar_i (f_i - y_hat) (x - c_i)^2 / sigma_i^3.
pub fn premise_gradient(ts: &TsSystem, xs: &[f64], ys: &[f64]) -> Vec<f64> {
    let r = ts.rules.len();
    let mut grad = vec![0.0; 2 * r];
    let mut firing = vec![0.0; r];
    for (&x, &y) in xs.iter().zip(ys) {
        let y_hat = ts.eval_with(x, &mut firing);
        let e = y_hat - y;
        for (i, (rule, &w)) in ts.rules.iter().zip(&firing).enumerate() {
            let f = rule.slope * x + rule.offset;
            let dx = x - rule.center;
            let common = e * w * (f - y_hat) / (rule.sigma * rule.sigma);
            grad[2 * i] += common * dx;
            grad[2 * i + 1] += common * dx * dx / rule.sigma;
        }
    }
    grad
}

/// Jang's step-size heuristic over the sequence of training errors.
struct StepRule {
    step: f64,
    last: Option<f64>,
    /// Signs of the most recent error changes: true = reduction.
    recent: Vec<bool>,
    consecutive_reductions: usize,
}

impl StepRule {
    fn update(&mut self, error: f64, cfg: &AnfisConfig) {
        if let Some(prev) = self.last {
            let reduced = error < prev;
            self.recent.push(reduced);
            if self.recent.len() > 4 {
                self.recent.remove(0);
            }
            self.consecutive_reductions = if reduced { self.consecutive_reductions + 1 } else { 0 };
            if self.consecutive_reductions == 4 {
                self.step *= cfg.step_increase;
                self.consecutive_reductions = 0;
            }
            // Two consecutive (increase, reduction) pairs: the step jumps across a valley.
            if self.recent == [false, true, false, true] {
                self.step *= cfg.step_decrease;
                self.recent.clear();
            }
        }
        self.last = Some(error);
    }
}

fn check_set(field_x: &'static str, field_y: &'static str, xs: &[f64], ys: &[f64]) -> Result<(), IdentError> {
    if xs.len() != ys.len() {
        return Err(IdentError::LengthMismatch { field: field_y, len: ys.len(), expected: xs.len() });
    }
    if xs.is_empty() {
        return Err(IdentError::TooFewSamples { field: field_x, len: 0, min: 1 });
    }
    check_finite(field_x, xs)?;
    check_finite(field_y, ys)
}

/// Train from `initial` premises on (train_x, train_y), stopping on the error over (val_x, val_y).
pub fn train(
    initial: &TsSystem,
    train_x: &[f64],
    train_y: &[f64],
    val_x: &[f64],
    val_y: &[f64],
    cfg: &AnfisConfig,
) -> Result<AnfisResult, IdentError> {
    cfg.validate()?;
    initial.validate()?;
    check_set("anfis.train_x", "anfis.train_y", train_x, train_y)?;
    check_set("anfis.validation_x", "anfis.validation_y", val_x, val_y)?;
    let mut ts = initial.clone();
    let mut best: Option<(TsSystem, usize, f64)> = None;
    let mut stall = 0usize;
    let mut rule = StepRule { step: cfg.initial_step, last: None, recent: Vec::new(), consecutive_reductions: 0 };
    let mut history = Vec::new();
    let mut stop = StopReason::MaxEpochs;
    for epoch in 0..cfg.max_epochs {
        fit_consequents(&mut ts, train_x, train_y)?;
        let train_rmse = rmse(&ts, train_x, train_y);
        let validation_rmse = rmse(&ts, val_x, val_y);
        if !train_rmse.is_finite() || !validation_rmse.is_finite() {
            return Err(IdentError::Numerical("anfis epoch error"));
        }
        history.push(EpochRecord { train_rmse, validation_rmse, step: rule.step });
        match &best {
            Some((_, _, b)) if validation_rmse >= *b => stall += 1,
            Some((_, _, b)) => {
                stall = if validation_rmse < b * (1.0 - cfg.min_improvement) { 0 } else { stall + 1 };
                best = Some((ts.clone(), epoch, validation_rmse));
            }
            None => best = Some((ts.clone(), epoch, validation_rmse)),
        }
        if train_rmse <= cfg.error_goal {
            stop = StopReason::ErrorGoal;
            break;
        }
        if stall >= cfg.patience {
            stop = StopReason::ValidationStalled;
            break;
        }
        rule.update(train_rmse, cfg);
        let grad = premise_gradient(&ts, train_x, train_y);
        let norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
        if norm == 0.0 || !norm.is_finite() {
            stop = StopReason::ZeroGradient;
            break;
        }
        for (i, r) in ts.rules.iter_mut().enumerate() {
            r.center -= rule.step * grad[2 * i] / norm;
            if let Some((lo, hi)) = cfg.center_range {
                r.center = r.center.clamp(lo, hi);
            }
            r.sigma = (r.sigma - rule.step * grad[2 * i + 1] / norm).clamp(cfg.min_sigma, cfg.max_sigma);
        }
    }
    let (model, best_epoch, best_validation_rmse) = best.ok_or(IdentError::Numerical("anfis produced no epoch"))?;
    Ok(AnfisResult { model, best_epoch, best_validation_rmse, history, stop })
}
