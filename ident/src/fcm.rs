//! Fuzzy C-means clustering (Bezdek) and the Gaussian memberships derived from its clusters.
//!
//! Deterministic: the initial centres are chosen by the maximin (farthest point) rule starting from the sample nearest
//! the data mean, so the same data always yield the same clusters. Convergence is declared when no membership grade
//! changes by more than `tolerance` between two iterations.

use crate::error::{check_finite, check_range, IdentError};

/// FCM settings. The paper's identification (and MATLAB's `fcm`) uses the fuzzifier m = 2.
#[derive(Debug, Clone, PartialEq)]
pub struct FcmConfig {
    pub clusters: usize,
    /// Fuzzifier m > 1 (m -> 1 is hard k-means; larger m blurs the partition).
    pub fuzzifier: f64,
    /// Largest admissible change of any membership grade between two iterations at convergence.
    pub tolerance: f64,
    pub max_iterations: usize,
}

impl Default for FcmConfig {
    fn default() -> Self {
        Self { clusters: 4, fuzzifier: 2.0, tolerance: 1e-9, max_iterations: 1000 }
    }
}

/// Result of a clustering run.
#[derive(Debug, Clone, PartialEq)]
pub struct FcmResult {
    /// One centre per cluster, each with the dimension of the points.
    pub centres: Vec<Vec<f64>>,
    /// `memberships[i][j]`: grade of point j in cluster i; each column sums to 1.
    pub memberships: Vec<Vec<f64>>,
    /// Objective J_m = sum_ij u_ij^m |x_j - c_i|^2 at the final partition.
    pub objective: f64,
    pub iterations: usize,
    pub converged: bool,
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

fn validate(points: &[Vec<f64>], cfg: &FcmConfig) -> Result<usize, IdentError> {
    check_range("fcm.clusters", cfg.clusters as f64, 1.0, f64::MAX, ">= 1")?;
    check_range("fcm.fuzzifier", cfg.fuzzifier, 1.0 + 1e-6, 1e3, "1 < m <= 1000")?;
    check_range("fcm.tolerance", cfg.tolerance, f64::MIN_POSITIVE, 1.0, "0 < tolerance <= 1")?;
    check_range("fcm.max_iterations", cfg.max_iterations as f64, 1.0, f64::MAX, ">= 1")?;
    if points.len() < cfg.clusters {
        return Err(IdentError::TooFewSamples { field: "fcm.points", len: points.len(), min: cfg.clusters });
    }
    let dim = points[0].len();
    if dim == 0 {
        return Err(IdentError::TooFewSamples { field: "fcm.points[0] (dimension)", len: 0, min: 1 });
    }
    for p in points {
        if p.len() != dim {
            return Err(IdentError::LengthMismatch { field: "fcm.points[j] (dimension)", len: p.len(), expected: dim });
        }
        check_finite("fcm.points", p)?;
    }
    Ok(dim)
}

/// Maximin initialisation: first the sample nearest the mean, then repeatedly the sample farthest from all chosen.
fn initial_centres(points: &[Vec<f64>], clusters: usize, dim: usize) -> Vec<Vec<f64>> {
    let n = points.len() as f64;
    let mean: Vec<f64> = (0..dim).map(|d| points.iter().map(|p| p[d]).sum::<f64>() / n).collect();
    let first = argmin(points.iter().map(|p| dist2(p, &mean)));
    let mut centres = vec![points[first].clone()];
    let mut nearest: Vec<f64> = points.iter().map(|p| dist2(p, &centres[0])).collect();
    while centres.len() < clusters {
        let next = argmin(nearest.iter().map(|d| -d));
        centres.push(points[next].clone());
        for (d, p) in nearest.iter_mut().zip(points) {
            *d = d.min(dist2(p, &points[next]));
        }
    }
    centres
}

/// Index of the smallest value; the first one on ties, which keeps the choice deterministic.
fn argmin(values: impl Iterator<Item = f64>) -> usize {
    let mut best = (0, f64::INFINITY);
    for (i, v) in values.enumerate() {
        if v < best.1 {
            best = (i, v);
        }
    }
    best.0
}

/// Membership grades for fixed centres: u_ij = 1 / sum_k (d_ij / d_kj)^(2/(m-1)).
/// A point that coincides with one or more centres belongs to them alone, shared equally.
fn update_memberships(points: &[Vec<f64>], centres: &[Vec<f64>], m: f64, u: &mut [Vec<f64>]) {
    let expo = 1.0 / (m - 1.0);
    let mut d2 = vec![0.0; centres.len()];
    for (j, p) in points.iter().enumerate() {
        for (d, c) in d2.iter_mut().zip(centres) {
            *d = dist2(p, c);
        }
        let zeros = d2.iter().filter(|&&d| d == 0.0).count();
        if zeros > 0 {
            for (i, &d) in d2.iter().enumerate() {
                u[i][j] = if d == 0.0 { 1.0 / zeros as f64 } else { 0.0 };
            }
            continue;
        }
        for i in 0..centres.len() {
            let s: f64 = d2.iter().map(|&dk| (d2[i] / dk).powf(expo)).sum();
            u[i][j] = 1.0 / s;
        }
    }
}

fn update_centres(points: &[Vec<f64>], u: &[Vec<f64>], m: f64, centres: &mut [Vec<f64>]) {
    for (c, ui) in centres.iter_mut().zip(u) {
        let mut wsum = 0.0;
        c.iter_mut().for_each(|v| *v = 0.0);
        for (p, &uij) in points.iter().zip(ui) {
            let w = uij.powf(m);
            wsum += w;
            for (cv, pv) in c.iter_mut().zip(p) {
                *cv += w * pv;
            }
        }
        // A cluster with zero total weight keeps a zero centre only if every grade underflowed; guard against 0/0.
        if wsum > 0.0 {
            c.iter_mut().for_each(|v| *v /= wsum);
        }
    }
}

fn objective(points: &[Vec<f64>], centres: &[Vec<f64>], u: &[Vec<f64>], m: f64) -> f64 {
    let mut j = 0.0;
    for (c, ui) in centres.iter().zip(u) {
        for (p, &uij) in points.iter().zip(ui) {
            j += uij.powf(m) * dist2(p, c);
        }
    }
    j
}

/// Cluster `points` (all of one dimension) into `cfg.clusters` fuzzy clusters.
pub fn fuzzy_c_means(points: &[Vec<f64>], cfg: &FcmConfig) -> Result<FcmResult, IdentError> {
    let dim = validate(points, cfg)?;
    let m = cfg.fuzzifier;
    let mut centres = initial_centres(points, cfg.clusters, dim);
    let mut u = vec![vec![0.0; points.len()]; cfg.clusters];
    update_memberships(points, &centres, m, &mut u);
    let mut u_prev = u.clone();
    let mut converged = false;
    let mut iterations = 0;
    while iterations < cfg.max_iterations {
        iterations += 1;
        update_centres(points, &u, m, &mut centres);
        update_memberships(points, &centres, m, &mut u);
        let change = u.iter().flatten().zip(u_prev.iter().flatten()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        if !change.is_finite() {
            return Err(IdentError::Numerical("fuzzy c-means membership update"));
        }
        if change < cfg.tolerance {
            converged = true;
            break;
        }
        u_prev.clone_from(&u);
    }
    let objective = objective(points, &centres, &u, m);
    Ok(FcmResult { centres, memberships: u, objective, iterations, converged })
}

/// Gaussian membership (centre, sigma) on input coordinate `input` for each cluster: the centre's coordinate and the
/// fuzzy standard deviation sqrt(sum_j u_ij^m (x_j - c_i)^2 / sum_j u_ij^m) of the points along that coordinate.
/// `min_sigma` keeps a degenerate (single-point) cluster from producing a zero width.
pub fn gaussians_from_clusters(
    points: &[Vec<f64>],
    result: &FcmResult,
    fuzzifier: f64,
    input: usize,
    min_sigma: f64,
) -> Result<Vec<(f64, f64)>, IdentError> {
    check_range("gaussians.min_sigma", min_sigma, f64::MIN_POSITIVE, f64::MAX, "> 0")?;
    if points.iter().any(|p| p.len() <= input) {
        return Err(IdentError::OutOfRange {
            field: "gaussians.input",
            value: input as f64,
            expected: "< point dimension",
        });
    }
    let mut out = Vec::with_capacity(result.centres.len());
    for (c, ui) in result.centres.iter().zip(&result.memberships) {
        let (mut num, mut den) = (0.0, 0.0);
        for (p, &uij) in points.iter().zip(ui) {
            let w = uij.powf(fuzzifier);
            num += w * (p[input] - c[input]).powi(2);
            den += w;
        }
        let sigma = if den > 0.0 { (num / den).sqrt() } else { 0.0 };
        out.push((c[input], sigma.max(min_sigma)));
    }
    Ok(out)
}
