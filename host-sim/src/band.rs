//! Banded matrix storage for the FE rotor (LAPACK-style general band).
//!
//! A 2-node beam element with 4 DOFs per node couples each DOF only with DOFs of its own and the neighbouring nodes,
//! so every assembled matrix (M, K, C, G and the Newmark effective matrix) has at most 7 sub- and 7 super-diagonals.
//! Storing the band instead of the dense 324x324 block makes assembly, products and solves O(n) instead of O(n^2).
//!
//! Storage is diagonal-major: diagonal `d` (offset `j - i`, from `-kl` to `ku`) is a contiguous vector of length `n`
//! indexed by row, so a product walks each diagonal contiguously and vectorises.

use nalgebra::DMatrix;

/// Error of an out-of-band or out-of-range access.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandError {
    /// `(row, col)` is outside the `n x n` matrix.
    OutOfRange { row: usize, col: usize, n: usize },
    /// `(row, col)` lies outside the stored band `[-kl, ku]`.
    OutsideBand { row: usize, col: usize, kl: usize, ku: usize },
    /// Two operands of different shape or band.
    ShapeMismatch,
}

impl core::fmt::Display for BandError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            BandError::OutOfRange { row, col, n } => write!(f, "entry ({row}, {col}) outside a {n}x{n} matrix"),
            BandError::OutsideBand { row, col, kl, ku } => {
                write!(f, "entry ({row}, {col}) outside the band (kl = {kl}, ku = {ku})")
            }
            BandError::ShapeMismatch => write!(f, "band matrices of different shape"),
        }
    }
}
impl std::error::Error for BandError {}

/// Square general band matrix with `kl` sub- and `ku` super-diagonals.
#[derive(Debug, Clone, PartialEq)]
pub struct BandMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    /// `(kl + ku + 1)` diagonals of length `n`; diagonal `d = j - i + kl`, element at index `i`.
    data: Vec<f64>,
}

impl BandMatrix {
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        BandMatrix { n, kl, ku, data: vec![0.0; (kl + ku + 1) * n] }
    }

    pub fn n(&self) -> usize {
        self.n
    }
    pub fn kl(&self) -> usize {
        self.kl
    }
    pub fn ku(&self) -> usize {
        self.ku
    }

    #[inline]
    fn index(&self, row: usize, col: usize) -> Result<usize, BandError> {
        if row >= self.n || col >= self.n {
            return Err(BandError::OutOfRange { row, col, n: self.n });
        }
        let off = col as isize - row as isize;
        if off < -(self.kl as isize) || off > self.ku as isize {
            return Err(BandError::OutsideBand { row, col, kl: self.kl, ku: self.ku });
        }
        Ok((off + self.kl as isize) as usize * self.n + row)
    }

    /// Entry `(row, col)`; zero outside the band (that is what the band means), error outside the matrix.
    pub fn get(&self, row: usize, col: usize) -> Result<f64, BandError> {
        match self.index(row, col) {
            Ok(k) => Ok(self.data[k]),
            Err(BandError::OutsideBand { .. }) => Ok(0.0),
            Err(e) => Err(e),
        }
    }

    /// `A[row, col] += v`.
    pub fn add(&mut self, row: usize, col: usize, v: f64) -> Result<(), BandError> {
        let k = self.index(row, col)?;
        self.data[k] += v;
        Ok(())
    }

    /// Add a dense block `blk` with its top-left corner at `(r0, c0)`.
    pub fn add_block<const R: usize, const C: usize>(
        &mut self,
        r0: usize,
        c0: usize,
        blk: &[[f64; C]; R],
    ) -> Result<(), BandError> {
        for (i, row) in blk.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                if v != 0.0 {
                    self.add(r0 + i, c0 + j, v)?;
                }
            }
        }
        Ok(())
    }

    /// `y += alpha * A x`, walking diagonals so the inner loop is a contiguous axpy.
    pub fn mul_add(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        assert!(x.len() == self.n && y.len() == self.n, "band product: vector length != n");
        let n = self.n;
        for d in 0..(self.kl + self.ku + 1) {
            let off = d as isize - self.kl as isize;
            let diag = &self.data[d * n..(d + 1) * n];
            // rows i with 0 <= i + off < n
            let (i0, i1) = if off >= 0 { (0, n - off as usize) } else { ((-off) as usize, n) };
            let xo = &x[(i0 as isize + off) as usize..(i1 as isize + off) as usize];
            for ((yi, &a), &xv) in y[i0..i1].iter_mut().zip(&diag[i0..i1]).zip(xo) {
                *yi += alpha * a * xv;
            }
        }
    }

    /// Indices `d` (offset `d - kl`) of the diagonals holding any nonzero: FE matrices have structurally empty
    /// diagonals (the mass matrix never couples the two bending planes, the gyroscopic matrix only couples them).
    pub fn nonzero_diagonals(&self) -> Vec<usize> {
        (0..(self.kl + self.ku + 1))
            .filter(|&d| self.data[d * self.n..(d + 1) * self.n].iter().any(|&v| v != 0.0))
            .collect()
    }

    /// `y += A x` over the listed diagonals only, with `x` given zero-padded: `xp[kl + j] = x_j`, `kl` zeros before
    /// and `ku` after. The padding removes every bounds case, so rows are processed in blocks of 8 whose partial sums
    /// stay in registers across all diagonals (one load and store of `y` per block instead of one per diagonal).
    /// `diags` must come from [`Self::nonzero_diagonals`] of this matrix (or be any subset of `0..=kl+ku`).
    #[inline(always)]
    pub fn mul_add_padded(&self, diags: &[usize], xp: &[f64], y: &mut [f64]) -> Result<(), BandError> {
        const R: usize = 8;
        let n = self.n;
        let nd = self.kl + self.ku + 1;
        if xp.len() != n + nd - 1 || y.len() != n || diags.iter().any(|&d| d >= nd) {
            return Err(BandError::ShapeMismatch);
        }
        let full = n / R * R;
        for (b, yb) in y[..full].chunks_exact_mut(R).enumerate() {
            let i0 = b * R;
            let mut acc = [0.0; R];
            for &d in diags {
                // Row i, diagonal d multiplies x_{i + d - kl} = xp[i + d].
                let a = &self.data[d * n + i0..d * n + i0 + R];
                let xs = &xp[i0 + d..i0 + d + R];
                for k in 0..R {
                    acc[k] += a[k] * xs[k];
                }
            }
            for k in 0..R {
                yb[k] += acc[k];
            }
        }
        for (i, yi) in y.iter_mut().enumerate().skip(full) {
            for &d in diags {
                *yi += self.data[d * n + i] * xp[i + d];
            }
        }
        Ok(())
    }

    /// `self += alpha * other` (same shape and band).
    pub fn axpy(&mut self, alpha: f64, other: &BandMatrix) -> Result<(), BandError> {
        if self.n != other.n || self.kl != other.kl || self.ku != other.ku {
            return Err(BandError::ShapeMismatch);
        }
        for (a, b) in self.data.iter_mut().zip(&other.data) {
            *a += alpha * b;
        }
        Ok(())
    }

    pub fn to_dense(&self) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.n, self.n);
        for i in 0..self.n {
            let j0 = i.saturating_sub(self.kl);
            let j1 = (i + self.ku + 1).min(self.n);
            for j in j0..j1 {
                m[(i, j)] = self.data[self.index(i, j).expect("inside band by construction")];
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_matches_dense() {
        let n = 11;
        let mut b = BandMatrix::zeros(n, 2, 3);
        for i in 0..n {
            for j in i.saturating_sub(2)..(i + 4).min(n) {
                b.add(i, j, (1 + i * 7 + j * 3) as f64 * 0.1).unwrap();
            }
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut y = vec![1.0; n];
        b.mul_add(2.0, &x, &mut y);
        let d = b.to_dense();
        for i in 0..n {
            let want = 1.0 + 2.0 * (0..n).map(|j| d[(i, j)] * x[j]).sum::<f64>();
            assert!((y[i] - want).abs() < 1e-12);
        }
    }

    #[test]
    fn padded_product_matches_plain_product() {
        for n in [3, 8, 21] {
            let mut a = BandMatrix::zeros(n, 3, 2);
            for i in 0..n {
                for j in i.saturating_sub(3)..(i + 3).min(n) {
                    if (j as isize - i as isize) != 1 {
                        a.add(i, j, 1.0 + (i * 5 + j * 11) as f64 * 0.01).unwrap();
                    }
                }
            }
            let diags = a.nonzero_diagonals();
            assert!(!diags.contains(&4), "offset +1 is empty");
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
            let mut xp = vec![0.0; 3];
            xp.extend(&x);
            xp.extend([0.0; 2]);
            let (mut y1, mut y2) = (vec![0.25; n], vec![0.25; n]);
            a.mul_add_padded(&diags, &xp, &mut y1).unwrap();
            a.mul_add(1.0, &x, &mut y2);
            for (p, q) in y1.iter().zip(&y2) {
                assert!((p - q).abs() < 1e-14);
            }
            assert_eq!(a.mul_add_padded(&diags, &x, &mut y1), Err(BandError::ShapeMismatch));
        }
    }

    #[test]
    fn access_errors() {
        let mut b = BandMatrix::zeros(4, 1, 1);
        assert_eq!(b.add(0, 2, 1.0), Err(BandError::OutsideBand { row: 0, col: 2, kl: 1, ku: 1 }));
        assert_eq!(b.get(0, 3), Ok(0.0));
        assert_eq!(b.get(4, 0), Err(BandError::OutOfRange { row: 4, col: 0, n: 4 }));
    }
}
