//! Small dense/banded linear-algebra helpers the reduction needs and nalgebra does not provide.
//!
//! The full FE rotor has 324 DOFs but a half-bandwidth of 7 (two-node beam elements, 4 DOFs per node). Frequency
//! responses of the full model need one complex solve of the dynamic stiffness per frequency; a banded LU with
//! partial pivoting makes each solve O(n kl (kl + ku)) instead of O(n^3), so a 0-50 Hz sweep of the full model takes
//! milliseconds and stays an exact reference (no modal truncation on the "full" side).

use nalgebra::{ComplexField, DMatrix, DVector};

/// Error of a banded factorisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum BandLuError {
    /// A zero pivot: the matrix is singular at this frequency/speed.
    #[error("singular matrix: zero pivot in column {0}")]
    Singular(usize),
    /// The matrix is not square.
    #[error("matrix is not square")]
    NotSquare,
}

/// LU factorisation with partial pivoting of a square matrix that is zero outside the band `[-kl, ku]`.
///
/// Stored densely (the matrices here are at most a few hundred rows) but every loop is limited to the band, which with
/// pivoting grows to `kl + ku` above the diagonal of U.
#[derive(Debug, Clone)]
pub struct BandLu<T: ComplexField> {
    lu: DMatrix<T>,
    piv: Vec<usize>,
    kl: usize,
    ku_fill: usize,
}

impl<T: ComplexField + Copy> BandLu<T> {
    /// Factorises `a`, which must be zero outside the band `[-kl, ku]` (entries outside are ignored in the update).
    pub fn new(mut a: DMatrix<T>, kl: usize, ku: usize) -> Result<Self, BandLuError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(BandLuError::NotSquare);
        }
        let ku_fill = kl + ku;
        let mut piv = vec![0usize; n];
        for j in 0..n {
            let last_row = (j + kl).min(n - 1);
            let mut p = j;
            let mut best = a[(j, j)].modulus();
            for i in j + 1..=last_row {
                let m = a[(i, j)].modulus();
                if m > best {
                    best = m;
                    p = i;
                }
            }
            if best == nalgebra::zero::<T::RealField>() {
                return Err(BandLuError::Singular(j));
            }
            piv[j] = p;
            let last_col = (j + ku_fill).min(n - 1);
            if p != j {
                for c in j..=last_col {
                    a.swap((j, c), (p, c));
                }
            }
            let pivot = a[(j, j)];
            for i in j + 1..=last_row {
                let f = a[(i, j)] / pivot;
                a[(i, j)] = f;
                if f != T::zero() {
                    for c in j + 1..=last_col {
                        let u = a[(j, c)];
                        a[(i, c)] -= f * u;
                    }
                }
            }
        }
        Ok(BandLu { lu: a, piv, kl, ku_fill })
    }

    /// Solves `A x = b` in place.
    pub fn solve_mut(&self, b: &mut DVector<T>) {
        let n = self.lu.nrows();
        for j in 0..n {
            let p = self.piv[j];
            if p != j {
                b.swap_rows(j, p);
            }
            let bj = b[j];
            for i in j + 1..=(j + self.kl).min(n - 1) {
                let l = self.lu[(i, j)];
                b[i] -= l * bj;
            }
        }
        for j in (0..n).rev() {
            let mut s = b[j];
            for c in j + 1..=(j + self.ku_fill).min(n - 1) {
                s -= self.lu[(j, c)] * b[c];
            }
            b[j] = s / self.lu[(j, j)];
        }
    }
}

/// Largest `|lambda|` of a real square matrix (via the real Schur form).
pub fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    a.clone().complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// Half-bandwidth `max |i - j|` over the non-zero entries of `a`.
pub fn half_bandwidth(a: &DMatrix<f64>) -> usize {
    let mut bw = 0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            if a[(i, j)] != 0.0 {
                bw = bw.max(i.abs_diff(j));
            }
        }
    }
    bw
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    #[test]
    fn band_lu_matches_dense_solve_with_pivoting() {
        // Tridiagonal-plus band matrix with a tiny diagonal so that pivoting is required.
        let n = 30;
        let (kl, ku) = (2, 3);
        let mut a = DMatrix::<Complex<f64>>::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let v = ((i * 7 + j * 3) % 11) as f64 - 5.0;
                a[(i, j)] = Complex::new(v, 0.3 * (i as f64 - j as f64));
            }
            a[(i, i)] = Complex::new(1e-3, 0.0);
        }
        let b = DVector::from_fn(n, |i, _| Complex::new(i as f64, 1.0));
        let mut x = b.clone();
        BandLu::new(a.clone(), kl, ku).unwrap().solve_mut(&mut x);
        let r = &a * &x - &b;
        assert!(r.norm() < 1e-9 * b.norm(), "residual {}", r.norm());
    }

    #[test]
    fn singular_matrix_is_reported() {
        let a = DMatrix::<f64>::zeros(3, 3);
        assert_eq!(BandLu::new(a, 1, 1).unwrap_err(), BandLuError::Singular(0));
    }
}
