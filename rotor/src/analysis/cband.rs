//! Complex banded LU with partial pivoting, for the frequency-domain dynamic stiffness
//! `Z(s) = s^2 M + s (C + Omega G) + K` of the FE rotor.
//!
//! The rotor matrices have 7 sub- and super-diagonals; a dense complex LU of the 324-DOF system costs ~1e8 flops,
//! the banded one ~1e5, which makes unbalance sweeps and eigenpair refinement (nonlinear inverse iteration near a
//! singular `Z`) essentially free. Row pivoting widens the upper band to `kl + ku` (LINPACK `gbfa` layout: row `i`
//! stores columns `i - kl ..= i + kl + ku`).

use crate::band::BandMatrix;
use nalgebra::{Complex, DVector};

pub type C64 = Complex<f64>;

/// LU factors of a complex band matrix.
#[derive(Debug, Clone)]
pub struct ComplexBandLu {
    n: usize,
    kl: usize,
    ku: usize,
    width: usize,
    /// Row-major windows: row `i`, column `j` at `i * width + (j + kl - i)`.
    a: Vec<C64>,
    /// Multipliers of step `k` for rows `k + 1 ..= k + kl` (in their positions at step `k`).
    l: Vec<C64>,
    piv: Vec<usize>,
}

/// A zero pivot: the matrix is exactly singular to working precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SingularPivot(pub usize);

impl ComplexBandLu {
    /// Factor `sum_i coef_i * mats_i` (all with the same band shape) without forming it densely.
    pub fn factor_combination(terms: &[(C64, &BandMatrix)]) -> Result<Self, SingularPivot> {
        let (n, kl, ku) = match terms.first() {
            Some((_, m)) => (m.n(), m.kl(), m.ku()),
            None => (0, 0, 0),
        };
        let width = 2 * kl + ku + 1;
        let mut a = vec![C64::new(0.0, 0.0); n * width];
        for (coef, m) in terms {
            debug_assert!(m.n() == n && m.kl() == kl && m.ku() == ku, "band shapes differ");
            for i in 0..n {
                for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                    let v = m.get(i, j).unwrap_or(0.0);
                    if v != 0.0 {
                        a[i * width + (j + kl - i)] += coef * v;
                    }
                }
            }
        }
        let mut lu = ComplexBandLu { n, kl, ku, width, a, l: vec![C64::new(0.0, 0.0); n * kl], piv: vec![0; n] };
        lu.factor()?;
        Ok(lu)
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> usize {
        i * self.width + (j + self.kl - i)
    }

    fn factor(&mut self) -> Result<(), SingularPivot> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        for k in 0..n {
            let last_row = (k + kl).min(n - 1);
            let last_col = (k + kl + ku).min(n - 1);
            let mut p = k;
            // |z| (not |z|^2) and a division per multiplier below: the operations of the dense-stored band LU the
            // committed design was generated with, so its receptances stay bit-identical
            let mut best = self.a[self.at(k, k)].norm();
            for i in k + 1..=last_row {
                let v = self.a[self.at(i, k)].norm();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            self.piv[k] = p;
            if best == 0.0 || !best.is_finite() {
                return Err(SingularPivot(k));
            }
            if p != k {
                for j in k..=last_col {
                    let (ik, ip) = (self.at(k, j), self.at(p, j));
                    self.a.swap(ik, ip);
                }
            }
            let pivot = self.a[self.at(k, k)];
            for i in k + 1..=last_row {
                let ik = self.at(i, k);
                let m = self.a[ik] / pivot;
                self.a[ik] = C64::new(0.0, 0.0);
                self.l[k * kl + (i - k - 1)] = m;
                if m != C64::new(0.0, 0.0) {
                    for j in k + 1..=last_col {
                        let (ij, kj) = (self.at(i, j), self.at(k, j));
                        let akj = self.a[kj];
                        self.a[ij] -= m * akj;
                    }
                }
            }
        }
        Ok(())
    }

    /// Solve `A x = b` in place.
    pub fn solve_in_place(&self, b: &mut DVector<C64>) {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        assert_eq!(b.len(), n, "band LU solve: rhs length != n");
        for k in 0..n {
            let p = self.piv[k];
            if p != k {
                b.swap_rows(k, p);
            }
            let bk = b[k];
            for i in k + 1..=(k + kl).min(n.saturating_sub(1)) {
                b[i] -= self.l[k * kl + (i - k - 1)] * bk;
            }
        }
        for k in (0..n).rev() {
            let mut s = b[k];
            for j in k + 1..=(k + kl + ku).min(n - 1) {
                s -= self.a[self.at(k, j)] * b[j];
            }
            b[k] = s / self.a[self.at(k, k)];
        }
    }

    pub fn solve(&self, b: &DVector<C64>) -> DVector<C64> {
        let mut x = b.clone();
        self.solve_in_place(&mut x);
        x
    }
}

/// `y = sum_i coef_i * mats_i * x` for complex `x`.
pub fn combination_mul(terms: &[(C64, &BandMatrix)], x: &DVector<C64>) -> DVector<C64> {
    let n = x.len();
    let (xr, xi): (Vec<f64>, Vec<f64>) = x.iter().map(|c| (c.re, c.im)).unzip();
    let mut y = DVector::from_element(n, C64::new(0.0, 0.0));
    for (coef, m) in terms {
        let mut ar = vec![0.0; n];
        let mut ai = vec![0.0; n];
        m.mul_add(1.0, &xr, &mut ar);
        m.mul_add(1.0, &xi, &mut ai);
        for i in 0..n {
            y[i] += coef * C64::new(ar[i], ai[i]);
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_dense_solve_with_pivoting() {
        let n = 40;
        let (kl, ku) = (3, 2);
        let mut a = BandMatrix::zeros(n, kl, ku);
        let mut b = BandMatrix::zeros(n, kl, ku);
        let mut s: u64 = 7;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for i in 0..n {
            for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                // small diagonal forces row exchanges
                a.add(i, j, if i == j { 1e-3 * rnd() } else { rnd() }).unwrap();
                b.add(i, j, rnd()).unwrap();
            }
        }
        let ca = C64::new(0.3, -1.2);
        let cb = C64::new(-0.7, 0.4);
        let terms = [(ca, &a), (cb, &b)];
        let lu = ComplexBandLu::factor_combination(&terms).unwrap();
        let rhs = DVector::from_fn(n, |i, _| C64::new(rnd(), i as f64 * 0.1));
        let x = lu.solve(&rhs);
        let dense = a.to_dense().map(|v| ca * v) + b.to_dense().map(|v| cb * v);
        let r = &dense * &x - &rhs;
        assert!(r.norm() < 1e-11 * rhs.norm(), "residual {}", r.norm());
        let y = combination_mul(&terms, &x);
        assert!((y - &rhs).norm() < 1e-11 * rhs.norm());
        assert!(lu.piv.iter().enumerate().any(|(k, &p)| p != k), "test must exercise pivoting");
    }

    #[test]
    fn singular_matrix_is_reported() {
        let a = BandMatrix::zeros(5, 1, 1);
        assert_eq!(ComplexBandLu::factor_combination(&[(C64::new(1.0, 0.0), &a)]).unwrap_err(), SingularPivot(0));
    }
}
