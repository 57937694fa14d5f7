//! Banded matrix storage for the FE rotor (LAPACK-style general band).
//!
//! A 2-node beam element with 4 DOFs per node couples each DOF only with DOFs of its own and the neighbouring nodes,
//! so every assembled matrix (M, K, C, G and the Newmark effective matrix) has at most 7 sub- and 7 super-diagonals.
//! Storing the band instead of the dense 324x324 block makes assembly, products and solves O(n) instead of O(n^2).
//!
//! Storage is diagonal-major: diagonal `d` (offset `j - i`, from `-kl` to `ku`) is a contiguous vector of length `n`
//! indexed by row, so a product walks each diagonal contiguously and vectorises. The time step's own product uses
//! [`InPlanePair`], which stores the node blocks of stiffness and mass in the order a step reads them.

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

    /// The band row-major with `kb >= kl, ku` entries on each side: entry `(i, j)` at `i * (2 kb + 1) + j + kb - i`,
    /// zero outside the matrix and the band (one pass over the diagonals, for the factorisations).
    pub fn to_row_band(&self, kb: usize) -> Vec<f64> {
        let (n, wb) = (self.n, 2 * kb + 1);
        let mut w = vec![0.0; n * wb];
        for d in 0..(self.kl + self.ku + 1) {
            let off = d as isize - self.kl as isize;
            if off.unsigned_abs() > kb {
                continue;
            }
            let col = (off + kb as isize) as usize;
            let (i0, i1) = if off >= 0 { (0, n.saturating_sub(off as usize)) } else { (off.unsigned_abs().min(n), n) };
            for (i, &v) in self.data[d * n..(d + 1) * n].iter().enumerate().take(i1).skip(i0) {
                w[i * wb + col] = v;
            }
        }
        w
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

/// `a b + c`, fused where the caller knows the processor has FMA (a software `fma` would be far slower than the
/// two operations it replaces).
#[inline(always)]
pub(crate) fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// DOFs per node of the matrices [`InPlanePair`] takes: `[u_x, u_y, theta_x, theta_y]`.
const NODE: usize = 4;

/// Coefficients of one node row of an [`InPlanePair`]: `[neighbour][matrix] = [diagonal, anti-diagonal]` lanes.
type NodeCoef = [[[[f64; NODE]; 2]; 2]; 3];

/// One node row `alpha A x + beta B z` from the three neighbouring node blocks of `x` and `z`.
#[inline(always)]
fn node_row<const FMA: bool>(c: &NodeCoef, xs: [[f64; NODE]; 3], zs: [[f64; NODE]; 3]) -> [f64; NODE] {
    // One sum per matrix and pattern keeps the multiply-add chains short.
    let mut acc = [[0.0; NODE]; 4];
    for o in 0..3 {
        for (mat, xj) in [xs[o], zs[o]].into_iter().enumerate() {
            let [d, r] = &c[o][mat];
            for l in 0..NODE {
                acc[2 * mat][l] = madd::<FMA>(d[l], xj[l], acc[2 * mat][l]);
                acc[2 * mat + 1][l] = madd::<FMA>(r[l], xj[NODE - 1 - l], acc[2 * mat + 1][l]);
            }
        }
    }
    core::array::from_fn(|l| (acc[0][l] + acc[1][l]) + (acc[2][l] + acc[3][l]))
}

/// `y = alpha A x + beta B z` for two FE matrices that couple only the DOFs of neighbouring nodes and never the two
/// bending planes (stiffness and mass: the beam elements bend in each plane separately, the bearings are
/// orthotropic, the disc inertia is in-plane).
///
/// In the node order `[u_x, u_y, theta_x, theta_y]` the xz plane is `{0, 3}` and the yz plane `{1, 2}`, so a 4x4 node
/// block of such a matrix is its diagonal plus its anti-diagonal: `B x_j = d * x_j + r * reverse(x_j)` lane by lane.
/// Each node row is then 12 four-lane multiply-adds (3 neighbours, 2 matrices, 2 patterns) on coefficients stored
/// contiguously in the order they are used, with no zeros of the band visited (a diagonal-wise band product walks the
/// 11 nonzero diagonals, about half of whose entries are structural zeros) and no bounds logic.
#[derive(Debug, Clone, PartialEq)]
pub struct InPlanePair {
    nodes: usize,
    /// `coef[i][o][mat] = [diagonal, anti-diagonal]` lanes of block `(i, i + o - 1)` of matrix `mat`, scaled
    /// (zero for the missing neighbours of the end nodes).
    coef: Vec<NodeCoef>,
}

impl InPlanePair {
    /// The pair `(alpha A, beta B)`; both `n x n` with `n` a multiple of 4, every entry inside the neighbour blocks
    /// and in-plane (else [`BandError::ShapeMismatch`] or [`BandError::OutsideBand`] for the first offending entry).
    pub fn new(alpha: f64, a: &BandMatrix, beta: f64, b: &BandMatrix) -> Result<Self, BandError> {
        let n = a.n();
        if b.n() != n || !n.is_multiple_of(NODE) {
            return Err(BandError::ShapeMismatch);
        }
        let nodes = n / NODE;
        let mut coef = vec![[[[[0.0; NODE]; 2]; 2]; 3]; nodes];
        for (mat, (scale, m)) in [(alpha, a), (beta, b)].into_iter().enumerate() {
            let kb = m.kl.max(m.ku);
            let band = m.to_row_band(kb);
            for (row, vals) in band.chunks_exact(2 * kb + 1).enumerate() {
                for (t, &v) in vals.iter().enumerate() {
                    if v == 0.0 {
                        continue;
                    }
                    let col = row + t - kb;
                    let (i, j, r, c) = (row / NODE, col / NODE, row % NODE, col % NODE);
                    let pattern = match c {
                        _ if c == r => 0,
                        _ if c == NODE - 1 - r => 1,
                        _ => return Err(BandError::OutsideBand { row, col, kl: m.kl, ku: m.ku }),
                    };
                    if j + 1 < i || j > i + 1 {
                        return Err(BandError::OutsideBand { row, col, kl: m.kl, ku: m.ku });
                    }
                    coef[i][j + 1 - i][mat][pattern][r] = scale * v;
                }
            }
        }
        Ok(InPlanePair { nodes, coef })
    }

    pub fn n(&self) -> usize {
        self.nodes * NODE
    }

    /// `y = alpha A x + beta B z` (overwrites `y`); `FMA` as for [`madd`].
    #[inline(always)]
    pub fn apply_with<const FMA: bool>(&self, x: &[f64], z: &[f64], y: &mut [f64]) -> Result<(), BandError> {
        let n = self.n();
        if x.len() != n || z.len() != n || y.len() != n {
            return Err(BandError::ShapeMismatch);
        }
        let node = |v: &[f64], j: usize| -> [f64; NODE] {
            let s = &v[j * NODE..(j + 1) * NODE];
            [s[0], s[1], s[2], s[3]]
        };
        if self.nodes == 0 {
            return Ok(());
        }
        let last = self.nodes - 1;
        // The end nodes' missing neighbours have zero coefficients; any in-range node stands in for them.
        for i in [0, last] {
            let nb = [i.saturating_sub(1), i, (i + 1).min(last)];
            let row = node_row::<FMA>(&self.coef[i], nb.map(|j| node(x, j)), nb.map(|j| node(z, j)));
            y[i * NODE..(i + 1) * NODE].copy_from_slice(&row);
        }
        // Interior nodes walk three-node windows of both vectors: one length check per window instead of one per
        // neighbour and vector (the checks, not the multiply-adds, were most of the instructions of this product).
        let three = |w: &[f64]| -> [[f64; NODE]; 3] {
            let w: &[f64; 3 * NODE] = w.try_into().expect("windows of three nodes");
            core::array::from_fn(|o| core::array::from_fn(|l| w[o * NODE + l]))
        };
        let interior = self.coef.get(1..last).unwrap_or(&[]);
        let ys = y.get_mut(NODE..).unwrap_or(&mut []);
        for (((c, yi), xw), zw) in interior
            .iter()
            .zip(ys.chunks_exact_mut(NODE))
            .zip(x.windows(3 * NODE).step_by(NODE))
            .zip(z.windows(3 * NODE).step_by(NODE))
        {
            yi.copy_from_slice(&node_row::<FMA>(c, three(xw), three(zw)));
        }
        Ok(())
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
    fn row_band_matches_dense() {
        let mut b = BandMatrix::zeros(9, 1, 3);
        for i in 0..9_usize {
            for j in i.saturating_sub(1)..(i + 4).min(9) {
                b.add(i, j, (1 + i * 7 + j * 3) as f64 * 0.1).unwrap();
            }
        }
        let w = b.to_row_band(3);
        for i in 0..9_usize {
            for j in i.saturating_sub(3)..(i + 4).min(9) {
                assert_eq!(w[i * 7 + j + 3 - i], b.get(i, j).unwrap());
            }
        }
    }

    #[test]
    fn access_errors() {
        let mut b = BandMatrix::zeros(4, 1, 1);
        assert_eq!(b.add(0, 2, 1.0), Err(BandError::OutsideBand { row: 0, col: 2, kl: 1, ku: 1 }));
        assert_eq!(b.get(0, 3), Ok(0.0));
        assert_eq!(b.get(4, 0), Err(BandError::OutOfRange { row: 4, col: 0, n: 4 }));
    }
    #[test]
    fn in_plane_pair_matches_two_band_products() {
        let model = crate::fe::FeModel::assemble(&crate::spec::RotorSpec::default()).unwrap();
        let n = model.ndof;
        let (alpha, beta) = (-2.0, 4e4);
        let op = InPlanePair::new(alpha, &model.k, beta, &model.m).unwrap();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() * 1e-4).collect();
        let z: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos() * 1e-2).collect();
        let mut want = vec![0.0; n];
        model.k.mul_add(alpha, &x, &mut want);
        model.m.mul_add(beta, &z, &mut want);
        let scale = want.iter().fold(0.0_f64, |q, v| q.max(v.abs()));
        for fused in [false, true] {
            let mut y = vec![f64::NAN; n];
            if fused {
                op.apply_with::<true>(&x, &z, &mut y).unwrap();
            } else {
                op.apply_with::<false>(&x, &z, &mut y).unwrap();
            }
            for (p, q) in y.iter().zip(&want) {
                assert!((p - q).abs() <= 1e-13 * scale, "{p} vs {q}");
            }
        }
        assert_eq!(op.apply_with::<false>(&x[1..], &z, &mut vec![0.0; n]), Err(BandError::ShapeMismatch));
    }

    #[test]
    fn in_plane_pair_refuses_cross_plane_and_distant_entries() {
        let model = crate::fe::FeModel::assemble(&crate::spec::RotorSpec::default()).unwrap();
        // The gyroscopic matrix couples the planes only.
        assert!(matches!(InPlanePair::new(1.0, &model.k, 1.0, &model.g), Err(BandError::OutsideBand { .. })));
        let mut far = BandMatrix::zeros(12, 8, 8);
        far.add(0, 8, 1.0).unwrap();
        assert_eq!(
            InPlanePair::new(1.0, &far, 1.0, &far),
            Err(BandError::OutsideBand { row: 0, col: 8, kl: 8, ku: 8 })
        );
        assert_eq!(
            InPlanePair::new(1.0, &BandMatrix::zeros(6, 1, 1), 1.0, &BandMatrix::zeros(6, 1, 1)),
            Err(BandError::ShapeMismatch)
        );
    }
}
