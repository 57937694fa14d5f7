//! Identification data: the corrected film coefficients per unit viscosity and per unit whirl rate, sampled from
//! `controller-core`'s damper model (the same f32 code the controller runs), and the seeded train/validation/test
//! split.
//!
//! Speed normalisation: B_r and B_t are proportional to the whirl rate omega (errata section 2), so the targets are
//! B/omega = `radial_tangential_per_viscosity(geom, eps, 1 rad/s)`, functions of eps alone, in N/(Pa s) per rad/s
//! (= m^2). Multiplying by omega gives N/(Pa s) at any whirl rate; the paper's figures are presumably at its
//! 1000 rpm operating speed.

use crate::error::{check_range, IdentError};
use controller_core::damper::{radial_tangential_per_viscosity, SfdGeometry, EPS_MAX};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The sampled targets on a uniform eps grid.
#[derive(Debug, Clone, PartialEq)]
pub struct DamperSamples {
    /// Eccentricity ratios, exactly the f32 values the damper model was evaluated at.
    pub eps: Vec<f64>,
    /// B_r / omega per unit viscosity, N/(Pa s) per rad/s.
    pub br: Vec<f64>,
    /// B_t / omega per unit viscosity, N/(Pa s) per rad/s.
    pub bt: Vec<f64>,
}

/// `count` samples of (B_r, B_t)/omega on eps = eps_max k/(count-1), k = 0..count-1.
pub fn sample_damper(geom: &SfdGeometry, eps_max: f64, count: usize) -> Result<DamperSamples, IdentError> {
    check_range("sampling.eps_max", eps_max, 1e-3, EPS_MAX as f64, "0.001 <= eps_max <= 0.95 (the core's EPS_MAX)")?;
    check_range("sampling.count", count as f64, 10.0, 1e7, "10 <= count <= 1e7")?;
    geom.validate().map_err(|e| IdentError::Invalid { field: e.field, expected: e.expected })?;
    let mut s =
        DamperSamples { eps: Vec::with_capacity(count), br: Vec::with_capacity(count), bt: Vec::with_capacity(count) };
    for k in 0..count {
        let eps = (eps_max * k as f64 / (count - 1) as f64) as f32;
        let (br, bt) = radial_tangential_per_viscosity(geom, eps, 1.0);
        s.eps.push(eps as f64);
        s.br.push(br as f64);
        s.bt.push(bt as f64);
    }
    Ok(s)
}

/// Index sets of the split: `fit` and `validation` together are the training set (the paper's 70 %); `test` is never
/// seen by the learning.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Split {
    pub fit: Vec<usize>,
    pub validation: Vec<usize>,
    pub test: Vec<usize>,
}

impl Split {
    /// Fit and validation indices together, sorted.
    pub fn train(&self) -> Vec<usize> {
        let mut t: Vec<usize> = self.fit.iter().chain(&self.validation).copied().collect();
        t.sort_unstable();
        t
    }
}

/// Seeded random split of `n` samples: a fraction `train_fraction` for training, of which `validation_fraction` is
/// held out for the stopping rule. Each index set is sorted (so plots draw in eps order).
pub fn split(n: usize, train_fraction: f64, validation_fraction: f64, seed: u64) -> Result<Split, IdentError> {
    check_range("split.train_fraction", train_fraction, 0.05, 0.95, "0.05 <= fraction <= 0.95")?;
    check_range("split.validation_fraction", validation_fraction, 0.05, 0.5, "0.05 <= fraction <= 0.5")?;
    let mut idx: Vec<usize> = (0..n).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    idx.shuffle(&mut rng);
    let n_train = (train_fraction * n as f64).round() as usize;
    let n_val = (validation_fraction * n_train as f64).round() as usize;
    let (train, test) = idx.split_at(n_train);
    let (validation, fit) = train.split_at(n_val);
    let sorted = |s: &[usize]| {
        let mut v = s.to_vec();
        v.sort_unstable();
        v
    };
    let out = Split { fit: sorted(fit), validation: sorted(validation), test: sorted(test) };
    for (field, set) in [("split.fit", &out.fit), ("split.validation", &out.validation), ("split.test", &out.test)] {
        if set.is_empty() {
            return Err(IdentError::TooFewSamples { field, len: 0, min: 1 });
        }
    }
    Ok(out)
}

/// The entries of `v` at `idx`.
pub fn pick(v: &[f64], idx: &[usize]) -> Vec<f64> {
    idx.iter().map(|&i| v[i]).collect()
}
