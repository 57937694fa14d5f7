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

    /// `y += A x + B z` for two matrices of the same shape and band, in one pass over both sets of diagonals (half
    /// the passes over `y` of two separate products; used for the Newmark right-hand side `M w1 + D w2`).
    pub fn mul_add_pair(&self, x: &[f64], other: &BandMatrix, z: &[f64], y: &mut [f64]) -> Result<(), BandError> {
        let n = self.n;
        if other.n != n || other.kl != self.kl || other.ku != self.ku || x.len() != n || z.len() != n || y.len() != n {
            return Err(BandError::ShapeMismatch);
        }
        for d in 0..(self.kl + self.ku + 1) {
            let off = d as isize - self.kl as isize;
            let (i0, i1) = if off >= 0 { (0, n.saturating_sub(off as usize)) } else { (((-off) as usize).min(n), n) };
            let (j0, j1) = ((i0 as isize + off) as usize, (i1 as isize + off) as usize);
            let da = &self.data[d * n + i0..d * n + i1];
            let db = &other.data[d * n + i0..d * n + i1];
            for ((((yi, &a), &b), &xv), &zv) in y[i0..i1].iter_mut().zip(da).zip(db).zip(&x[j0..j1]).zip(&z[j0..j1]) {
                *yi += a * xv + b * zv;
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
    fn pair_product_matches_two_products() {
        let n = 9;
        let mut a = BandMatrix::zeros(n, 2, 1);
        let mut b = a.clone();
        for i in 0..n {
            for j in i.saturating_sub(2)..(i + 2).min(n) {
                a.add(i, j, (i * 3 + j) as f64 * 0.5 - 2.0).unwrap();
                b.add(i, j, (i as f64 - 2.0 * j as f64).cos()).unwrap();
            }
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let z: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + i as f64)).collect();
        let mut y1 = vec![0.5; n];
        let mut y2 = y1.clone();
        a.mul_add_pair(&x, &b, &z, &mut y1).unwrap();
        a.mul_add(1.0, &x, &mut y2);
        b.mul_add(1.0, &z, &mut y2);
        for (p, q) in y1.iter().zip(&y2) {
            assert!((p - q).abs() < 1e-14);
        }
        assert_eq!(a.mul_add_pair(&x, &BandMatrix::zeros(n, 1, 1), &z, &mut y1), Err(BandError::ShapeMismatch));
    }

    #[test]
    fn access_errors() {
        let mut b = BandMatrix::zeros(4, 1, 1);
        assert_eq!(b.add(0, 2, 1.0), Err(BandError::OutsideBand { row: 0, col: 2, kl: 1, ku: 1 }));
        assert_eq!(b.get(0, 3), Ok(0.0));
        assert_eq!(b.get(4, 0), Err(BandError::OutOfRange { row: 4, col: 0, n: 4 }));
    }
}
