//! Banded LU factorisation (no pivoting) and fast triangular solves for the Newmark effective matrix.
//!
//! Why no pivoting: the effective matrix `K_eff = K + a1 (C + Omega G) + a0 M` has the symmetric part
//! `K + a1 C + a0 M`, which is positive definite (M positive definite, K and C positive semi-definite, a0, a1 > 0), and
//! the skew part `a1 Omega G`. Every leading principal block of a matrix with positive definite symmetric part has a
//! positive definite symmetric part too, hence is nonsingular, so Gaussian elimination without row exchanges never
//! meets a zero pivot (Golub & Van Loan, "positive definite nonsymmetric systems"). Its growth is bounded in terms of
//! `||S T^-1||` (S skew, T symmetric part); for a rotor `a1 Omega G` is tiny next to `a0 M` (gyroscopic coupling of
//! the disc's tilt is about 1 % of its inertia term at 100 us steps), so elimination is as stable as Cholesky. Not
//! pivoting keeps the factors inside the original band (`kl` below, `ku` above), with no fill. The factorisation
//! still checks every pivot and records the element growth, and returns an error on a breakdown instead of garbage.
//!
//! Storage is row-major with a fixed row stride `w` (a multiple of 8 covering the bandwidth): row `i` of L holds
//! `L[i, i-w .. i-1]` and row `i` of U holds `U[i, i+1 .. i+w]`, zero-padded. Each substitution step is then a
//! fixed-length dot product of contiguous memory against a zero-padded work vector: no bounds logic in the inner
//! loop, and it vectorises.

use crate::band::BandMatrix;

/// Why a factorisation failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BandLuError {
    /// Pivot `index` is zero, not finite, or negligible against the matrix scale (the matrix is singular to working
    /// precision or needs pivoting).
    Breakdown { index: usize, pivot: f64 },
    /// Right-hand side of the wrong length.
    Length { expected: usize, got: usize },
}

impl core::fmt::Display for BandLuError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            BandLuError::Breakdown { index, pivot } => {
                write!(f, "banded LU breakdown at pivot {index} (value {pivot:e}): matrix singular or indefinite")
            }
            BandLuError::Length { expected, got } => write!(f, "vector of length {got}, expected {expected}"),
        }
    }
}
impl std::error::Error for BandLuError {}

const CHUNK: usize = 8;

/// LU factors of a band matrix, with a work vector for allocation-free solves.
#[derive(Debug, Clone)]
pub struct BandLu {
    n: usize,
    w: usize,
    /// `l[i*w + t] = L[i, i - w + t]` (unit diagonal not stored).
    l: Vec<f64>,
    /// `u[i*w + t] = U[i, i + 1 + t]`.
    u: Vec<f64>,
    /// `1 / U[i, i]`.
    dinv: Vec<f64>,
    /// Work vector `[w zeros | n values | w zeros]`.
    pad: Vec<f64>,
    growth: f64,
}

#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    // Fixed 8-wide chunks with independent lanes: the compiler maps them onto SIMD registers.
    let mut acc = [0.0; CHUNK];
    for (ca, cb) in a.chunks_exact(CHUNK).zip(b.chunks_exact(CHUNK)) {
        for k in 0..CHUNK {
            acc[k] += ca[k] * cb[k];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

impl BandLu {
    /// Factorise `a = L U` without row exchanges (see the module doc for when that is safe).
    pub fn factor(a: &BandMatrix) -> Result<Self, BandLuError> {
        let (n, kl, ku) = (a.n(), a.kl(), a.ku());
        let w = kl.max(ku).max(1).div_ceil(CHUNK) * CHUNK;
        // Dense row-major working band: row i, column j at work[i * wb + (j + kl - i)].
        let wb = kl + ku + 1;
        let mut work = vec![0.0; n * wb];
        let mut amax: f64 = 0.0;
        for i in 0..n {
            for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                let v = a.get(i, j).expect("inside the matrix by construction");
                work[i * wb + j + kl - i] = v;
                amax = amax.max(v.abs());
            }
        }
        let tiny = amax * f64::EPSILON * n as f64;
        let mut umax: f64 = 0.0;
        for k in 0..n {
            let piv = work[k * wb + kl];
            if !piv.is_finite() || piv.abs() <= tiny {
                return Err(BandLuError::Breakdown { index: k, pivot: piv });
            }
            let i_end = (k + kl + 1).min(n);
            let j_end = (k + ku + 1).min(n);
            for i in (k + 1)..i_end {
                let lik = work[i * wb + k + kl - i] / piv;
                work[i * wb + k + kl - i] = lik;
                if lik != 0.0 {
                    for j in (k + 1)..j_end {
                        work[i * wb + j + kl - i] -= lik * work[k * wb + j + kl - k];
                    }
                }
            }
            for j in k..j_end {
                umax = umax.max(work[k * wb + j + kl - k].abs());
            }
        }
        let mut l = vec![0.0; n * w];
        let mut u = vec![0.0; n * w];
        let mut dinv = vec![0.0; n];
        for i in 0..n {
            for j in i.saturating_sub(kl)..i {
                l[i * w + (j + w - i)] = work[i * wb + j + kl - i];
            }
            dinv[i] = 1.0 / work[i * wb + kl];
            for j in (i + 1)..(i + ku + 1).min(n) {
                u[i * w + (j - i - 1)] = work[i * wb + j + kl - i];
            }
        }
        let growth = if amax > 0.0 { umax / amax } else { 1.0 };
        Ok(BandLu { n, w, l, u, dinv, pad: vec![0.0; n + 2 * w], growth })
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Element growth `max |U| / max |A|` of the elimination (1 for a diagonally dominant matrix).
    pub fn growth(&self) -> f64 {
        self.growth
    }

    /// Overwrite `b` with `A^-1 b`. No allocation.
    pub fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), BandLuError> {
        let (n, w) = (self.n, self.w);
        if b.len() != n {
            return Err(BandLuError::Length { expected: n, got: b.len() });
        }
        let pad = &mut self.pad;
        // Forward: y_i = b_i - L[i, i-w..i] . y[i-w..i]; pad[w + i] = y_i, pad[0..w] = 0.
        for i in 0..n {
            let s = dot(&self.l[i * w..(i + 1) * w], &pad[i..i + w]);
            pad[w + i] = b[i] - s;
        }
        // Backward: x_i = (y_i - U[i, i+1..i+w] . x[i+1..]) / U_ii; pad[w + n..] = 0.
        for i in (0..n).rev() {
            let s = dot(&self.u[i * w..(i + 1) * w], &pad[w + i + 1..2 * w + i + 1]);
            pad[w + i] = (pad[w + i] - s) * self.dinv[i];
        }
        b.copy_from_slice(&pad[w..w + n]);
        Ok(())
    }

    /// `A^-1 b` into a new vector.
    pub fn solve(&mut self, b: &[f64]) -> Result<Vec<f64>, BandLuError> {
        let mut x = b.to_vec();
        self.solve_in_place(&mut x)?;
        Ok(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A band matrix shaped like a rotor effective matrix: SPD symmetric part plus a small skew part.
    fn rotor_like(n: usize, kl: usize, skew: f64) -> BandMatrix {
        let mut a = BandMatrix::zeros(n, kl, kl);
        for i in 0..n {
            for j in i.saturating_sub(kl)..(i + kl + 1).min(n) {
                let sym = if i == j {
                    4.0 + (i % 5) as f64
                } else {
                    1.0 / (1.0 + (i + j) as f64 % 3.0 + (i as f64 - j as f64).abs())
                };
                let sk = if i == j { 0.0 } else { skew * (i as f64 - j as f64).signum() * (1.0 + (i * j % 7) as f64) };
                a.add(i, j, sym + sk).unwrap();
            }
        }
        a
    }

    #[test]
    fn solve_matches_dense_lu_and_residual_is_tiny() {
        for (n, kl) in [(1, 0), (5, 2), (37, 7), (324, 7), (50, 9)] {
            let a = rotor_like(n, kl, 0.3);
            let mut lu = BandLu::factor(&a).unwrap();
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.1).collect();
            let x = lu.solve(&b).unwrap();
            let d = a.to_dense();
            let xd = d.clone().lu().solve(&nalgebra::DVector::from_vec(b.clone())).unwrap();
            let mut r = vec![0.0; n];
            a.mul_add(1.0, &x, &mut r);
            let res = r.iter().zip(&b).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
            let err = x.iter().zip(xd.iter()).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
            assert!(res < 1e-13, "n={n}: residual {res:e}");
            assert!(err < 1e-12, "n={n}: vs dense {err:e}");
            assert!(lu.growth() < 10.0);
        }
    }

    #[test]
    fn repeated_solves_reuse_the_work_vector() {
        let a = rotor_like(40, 7, 0.1);
        let mut lu = BandLu::factor(&a).unwrap();
        let b1: Vec<f64> = (0..40).map(|i| i as f64).collect();
        let x1 = lu.solve(&b1).unwrap();
        let _ = lu.solve(&vec![5.0; 40]).unwrap();
        assert_eq!(lu.solve(&b1).unwrap(), x1);
    }

    #[test]
    fn breakdown_and_length_are_errors() {
        let mut a = BandMatrix::zeros(3, 1, 1);
        a.add(0, 0, 1.0).unwrap();
        a.add(0, 1, 1.0).unwrap();
        a.add(1, 0, 1.0).unwrap();
        a.add(1, 1, 1.0).unwrap();
        a.add(2, 2, 1.0).unwrap();
        assert!(matches!(BandLu::factor(&a), Err(BandLuError::Breakdown { index: 1, .. })));
        let mut lu = BandLu::factor(&rotor_like(4, 1, 0.0)).unwrap();
        assert_eq!(lu.solve_in_place(&mut [0.0; 3]), Err(BandLuError::Length { expected: 4, got: 3 }));
    }
}
