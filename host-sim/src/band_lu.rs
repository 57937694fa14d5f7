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
//! Storage is row-major with a fixed row stride `w` (a multiple of 8): the two entries nearest the diagonal of each
//! row of L and U are kept apart, and the rest of the row (`L[i, i-2-w .. i-3]`, `U[i, i+3 .. i+2+w]`, zero-padded)
//! is a fixed-length dot product of contiguous memory against a zero-padded work vector: no bounds logic in the inner
//! loop, it vectorises, and it stays off the serial dependency chain of the substitution. U is stored scaled by its
//! diagonal so that each back-substitution step ends with one multiply-subtract on that chain.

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
/// Sub/super-diagonal terms kept out of the padded rows and applied from registers (see [`BandLu::solve_in_place`]).
const NEAR: usize = 2;

/// LU factors of a band matrix, with a work vector for allocation-free solves.
#[derive(Debug, Clone)]
pub struct BandLu {
    n: usize,
    w: usize,
    /// `lf[i*w + t] = L[i, i - NEAR - w + t]` (the far part of row i of L; unit diagonal not stored).
    lf: Vec<f64>,
    /// `L[i, i-1]`, `L[i, i-2]`.
    l1: Vec<f64>,
    l2: Vec<f64>,
    /// `uf[i*w + t] = U[i, i + NEAR + 1 + t] / U[i, i]` (far part of row i of the unit-scaled U).
    uf: Vec<f64>,
    /// `U[i, i+1] / U[i, i]`, `U[i, i+2] / U[i, i]`.
    u1: Vec<f64>,
    u2: Vec<f64>,
    /// `1 / U[i, i]`.
    dinv: Vec<f64>,
    /// Work vector `[w + NEAR + 1 zeros | n values | w + NEAR + 1 zeros]`.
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
        let w = kl.max(ku).saturating_sub(NEAR).max(1).div_ceil(CHUNK) * CHUNK;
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
        let at = |i: usize, j: usize| work[i * wb + j + kl - i];
        let mut lu = BandLu {
            n,
            w,
            lf: vec![0.0; n * w],
            l1: vec![0.0; n],
            l2: vec![0.0; n],
            uf: vec![0.0; n * w],
            u1: vec![0.0; n],
            u2: vec![0.0; n],
            dinv: vec![0.0; n],
            pad: vec![0.0; n + 2 * (w + NEAR + 1)],
            growth: if amax > 0.0 { umax / amax } else { 1.0 },
        };
        for i in 0..n {
            let d = 1.0 / at(i, i);
            lu.dinv[i] = d;
            for j in i.saturating_sub(kl)..i {
                match i - j {
                    1 => lu.l1[i] = at(i, j),
                    2 => lu.l2[i] = at(i, j),
                    _ => lu.lf[i * w + (j + NEAR + w - i)] = at(i, j),
                }
            }
            for j in (i + 1)..(i + ku + 1).min(n) {
                match j - i {
                    1 => lu.u1[i] = at(i, j) * d,
                    2 => lu.u2[i] = at(i, j) * d,
                    _ => lu.uf[i * w + (j - i - NEAR - 1)] = at(i, j) * d,
                }
            }
        }
        Ok(lu)
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Element growth `max |U| / max |A|` of the elimination (1 for a diagonally dominant matrix).
    pub fn growth(&self) -> f64 {
        self.growth
    }

    /// Overwrite `b` with `A^-1 b`. No allocation.
    ///
    /// Substitution is a serial recurrence, so its speed is set by the latency of the chain from one unknown to the
    /// next. The two nearest terms are therefore applied from registers, and the rest of each row (which depends only
    /// on unknowns found at least three steps earlier) is a fixed-width dot product the processor overlaps with the
    /// chain.
    #[inline(always)]
    pub fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), BandLuError> {
        let (n, w) = (self.n, self.w);
        if b.len() != n {
            return Err(BandLuError::Length { expected: n, got: b.len() });
        }
        let off = w + NEAR + 1;
        let pad = &mut self.pad[..];
        // Forward: y_i = b_i - L[i, i-w-2..i-3] . y - L[i,i-2] y_{i-2} - L[i,i-1] y_{i-1}; pad[off + j] = y_j.
        let (mut y1, mut y2) = (0.0, 0.0);
        for (i, ((bi, (l1, l2)), lrow)) in
            b.iter().zip(self.l1.iter().zip(&self.l2)).zip(self.lf.chunks_exact(w)).enumerate()
        {
            let s = bi - dot(lrow, &pad[i + 1..i + 1 + w]);
            let y = (s - l2 * y2) - l1 * y1;
            pad[off + i] = y;
            y2 = y1;
            y1 = y;
        }
        // Backward on the unit-scaled U: x_i = y_i / U_ii - (far row) . x - u2 x_{i+2} - u1 x_{i+1}.
        let (mut x1, mut x2) = (0.0, 0.0);
        for (i, ((d, (u1, u2)), urow)) in
            self.dinv.iter().zip(self.u1.iter().zip(&self.u2)).zip(self.uf.chunks_exact(w)).enumerate().rev()
        {
            let s = pad[off + i] * d - dot(urow, &pad[off + i + NEAR + 1..off + i + NEAR + 1 + w]);
            let x = (s - u2 * x2) - u1 * x1;
            pad[off + i] = x;
            x2 = x1;
            x1 = x;
        }
        b.copy_from_slice(&pad[off..off + n]);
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
