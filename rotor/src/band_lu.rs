//! Banded LU factorisation (no pivoting) with twisted substitution chains, for the Newmark effective matrix.
//!
//! Why no pivoting: the effective matrix `K_eff = K + a1 (C + Omega G) + a0 M` has the symmetric part
//! `K + a1 C + a0 M`, which is positive definite (M positive definite, K and C positive semi-definite, a0, a1 > 0), and
//! the skew part `a1 Omega G`. Every leading principal block of a matrix with positive definite symmetric part has a
//! positive definite symmetric part too, hence is nonsingular, so Gaussian elimination without row exchanges never
//! meets a zero pivot (Golub & Van Loan, "positive definite nonsymmetric systems"); the same holds for any symmetric
//! reordering of the rows and columns. Its growth is bounded in terms of `||S T^-1||` (S skew, T symmetric part); for
//! a rotor `a1 Omega G` is tiny next to `a0 M` (gyroscopic coupling of the disc's tilt is about 1 % of its inertia
//! term at 100 us steps), so elimination is as stable as Cholesky. Not pivoting keeps the factors inside the band,
//! with no fill. The factorisation still checks every pivot and records the element growth, and returns an error on
//! a breakdown instead of garbage.
//!
//! Why twisted: a substitution is a serial recurrence, each unknown waiting for the previous one, so its speed is set
//! by the latency of one multiply-add, not by the arithmetic. Ordering the rows so that elimination proceeds from both
//! ends of the band towards the middle ([`BandLu`]) gives two independent recurrences of half the length, which the
//! processor advances side by side in the two lanes of one vector register.

use crate::band::{madd, BandMatrix};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BandLuError {
    /// Pivot `index` is zero, not finite, or negligible against the matrix scale (the matrix is singular to working
    /// precision or needs pivoting).
    Breakdown { index: usize, pivot: f64 },
    /// Right-hand side of the wrong length.
    Length { expected: usize, got: usize },
    /// The band is wider than the solver's register window.
    Band { kl: usize, ku: usize, max: usize },
}

impl core::fmt::Display for BandLuError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            BandLuError::Breakdown { index, pivot } => {
                write!(f, "banded LU breakdown at pivot {index} (value {pivot:e}): matrix singular or indefinite")
            }
            BandLuError::Length { expected, got } => write!(f, "vector of length {got}, expected {expected}"),
            BandLuError::Band { kl, ku, max } => {
                write!(f, "band with {kl} sub- and {ku} super-diagonals: at most {max} each supported")
            }
        }
    }
}
impl std::error::Error for BandLuError {}
/// LU without row exchanges, in place, of an `n x n` band held row-major with row stride `kl + ku + 1` (entry
/// `(i, j)` at `i * (kl + ku + 1) + j + kl - i`): afterwards the strict lower band holds L (unit diagonal implied) and
/// the rest U. A pivot that is not finite or not above `tiny` in magnitude is a breakdown. Returns `max |U|`.
fn eliminate(work: &mut [f64], n: usize, kl: usize, ku: usize, tiny: f64) -> Result<f64, BandLuError> {
    let wb = kl + ku + 1;
    let mut umax: f64 = 0.0;
    for k in 0..n {
        let i_end = (k + kl + 1).min(n);
        let len = (k + ku + 1).min(n) - k;
        let (head, tail) = work.split_at_mut((k + 1) * wb);
        // Row k of U from its diagonal on, and below it the rows i whose column k is inside the band.
        let prow = &head[k * wb + kl..k * wb + kl + len];
        let piv = prow[0];
        if !piv.is_finite() || piv.abs() <= tiny {
            return Err(BandLuError::Breakdown { index: k, pivot: piv });
        }
        for (d, row) in tail.chunks_exact_mut(wb).take(i_end - k - 1).enumerate() {
            // Row i = k + 1 + d holds column k at offset k + kl - i = kl - 1 - d.
            let ri = &mut row[kl - 1 - d..kl - 1 - d + len];
            let lik = ri[0] / piv;
            ri[0] = lik;
            if lik != 0.0 {
                for (x, &p) in ri[1..].iter_mut().zip(&prow[1..]) {
                    *x -= lik * p;
                }
            }
        }
        umax = prow.iter().fold(umax, |q, v| q.max(v.abs()));
    }
    Ok(umax)
}

/// Register window of [`BandLu`]: the widest band (sub- or super-diagonals) it takes. 7 is the band of any model of
/// 2-node elements with 4 DOFs per node; a wider window would lengthen every step of the chains.
pub const MAX_BAND: usize = 7;
const TW: usize = MAX_BAND;

/// One row of a pair of substitution chains: `x = r + sum_k c_k win_k` per lane, the newest unknown (`win[0]`)
/// added last so that only one multiply-add lies between consecutive unknowns of a chain; then `x` enters the window.
#[inline(always)]
fn chain_step<const FMA: bool>(c: &[[f64; 2]; TW], win: &mut [[f64; 2]; TW], r: [f64; 2]) -> [f64; 2] {
    // The four oldest terms (unknowns 4 to 7 steps back) in two short sums, then the three newest one after the
    // other: the newest stays one multiply-add from the result while the work in flight per step is shorter than
    // one chain of seven (measured: 2 % faster per plant step).
    const _: () = assert!(TW == 7, "the split below is written for a window of 7");
    let mut acc = r;
    let mut far = [0.0; 2];
    for l in 0..2 {
        acc[l] = madd::<FMA>(c[6][l], win[6][l], acc[l]);
        acc[l] = madd::<FMA>(c[5][l], win[5][l], acc[l]);
        far[l] = c[4][l] * win[4][l];
        far[l] = madd::<FMA>(c[3][l], win[3][l], far[l]);
        acc[l] += far[l];
    }
    for k in (1..3).rev() {
        for l in 0..2 {
            acc[l] = madd::<FMA>(c[k][l], win[k][l], acc[l]);
        }
    }
    let x = [madd::<FMA>(c[0][0], win[0][0], acc[0]), madd::<FMA>(c[0][1], win[0][1], acc[1])];
    for k in (1..TW).rev() {
        win[k] = win[k - 1];
    }
    win[0] = x;
    x
}

/// Twisted banded LU without pivoting: the factors of `P A P^T` with `P` taking the top rows `0..m` in order and the bottom rows
/// `m..n` reversed, so that forward and back substitution are two independent chains (one from each end of the
/// band) that advance side by side, two unknowns per multiply-add latency instead of one.
///
/// With `T = 0..m`, `B` the reversed rest and `J` the reversal, the block factors are `A_TT = L1 U1`,
/// `L21 = J A_BT U1^-1`, `U12 = L1^-1 A_TB J` and `J A_BB J - L21 U12 = L2 U2`. The coupling `A_TB` lives in the last
/// `kc = max(kl, ku)` rows of `T` and the last `kc` columns of `B` (its rows/columns next to the split), so `L21`
/// and `U12` are `kc x kc` blocks and `L21 U12` only changes the last `kc x kc` corner of `B`, inside its band: no
/// fill. Both diagonal blocks have positive definite symmetric parts when `A` has (a Schur complement inherits it),
/// so no pivoting is needed (see the module doc). `m = (n - kc) / 2` makes the chains equally long apart from `kc`
/// rows of `B` next to the split, which run alone (the end of the forward chain, the start of the backward one).
///
/// Each row's coefficients of both chains are stored side by side (`[top, bottom]`), negated, so a step is `TW`
/// two-lane multiply-adds from registers; the unknowns of both chains stay in a register window.
#[derive(Debug, Clone)]
pub struct BandLu {
    n: usize,
    /// Rows of the top chain.
    m: usize,
    /// Size of the coupling blocks (0 when the matrix is too small to split).
    kc: usize,
    /// `fwd[s][k - 1] = [-L1[s, s - k], -L2[s, s - k]]` (zero where absent; the top lane is zero for `s >= m`).
    fwd: Vec<[[f64; 2]; TW]>,
    /// `bwd[s][k - 1] = [-U1[s, s + k] / U1[s, s], -U2[s, s + k] / U2[s, s]]`.
    bwd: Vec<[[f64; 2]; TW]>,
    /// `[1 / U1[s, s], 1 / U2[s, s]]` (top lane zero for `s >= m`, which keeps its window at zero).
    dinv: Vec<[f64; 2]>,
    /// `kc x kc` row-major: `l21[r * kc + c] = L21[nb - kc + r, m - kc + c]` (rows of B, columns of T).
    l21: Vec<f64>,
    /// `kc x kc` row-major: `u12[r * kc + c] = U12[m - kc + r, nb - kc + c]` (rows of T, columns of B).
    u12: Vec<f64>,
    /// Forward results of both chains, `[top, bottom]` per step.
    y: Vec<[f64; 2]>,
    growth: f64,
}

impl BandLu {
    /// Factorise (see the type doc); the band may have at most [`MAX_BAND`] sub- and super-diagonals.
    pub fn factor(a: &BandMatrix) -> Result<Self, BandLuError> {
        let (n, kb) = (a.n(), a.kl().max(a.ku()));
        if kb > TW {
            return Err(BandLuError::Band { kl: a.kl(), ku: a.ku(), max: TW });
        }
        let wb = 2 * kb + 1;
        let full = a.to_row_band(kb);
        let get = |i: usize, j: usize| if i.abs_diff(j) <= kb { full[i * wb + j + kb - i] } else { 0.0 };
        let amax = full.iter().fold(0.0_f64, |q, v| q.max(v.abs()));
        let tiny = amax * f64::EPSILON * n as f64;
        // Too small to split into two chains with their coupling blocks: everything in the bottom chain.
        let kc = if kb > 0 && n >= 4 * kb { kb } else { 0 };
        let m = if kc > 0 { (n - kc) / 2 } else { 0 };
        let nb = n - m;
        let at = |w: &[f64], i: usize, j: usize| w[i * wb + j + kb - i];
        // Top block in natural order: the first m rows, without their columns >= m.
        let mut top = full[..m * wb].to_vec();
        for i in m.saturating_sub(kb)..m {
            for j in m..i + kb + 1 {
                top[i * wb + j + kb - i] = 0.0;
            }
        }
        let umax_top = eliminate(&mut top, m, kb, kb, tiny)?;
        // Coupling blocks from the trailing kc x kc blocks of L1 and U1. Row r of B's last kc rows is original row
        // m + kc - 1 - r (B is reversed), row r of T's last kc rows is m - kc + r.
        let mut l21 = vec![0.0; kc * kc];
        let mut u12 = vec![0.0; kc * kc];
        let (t0, b_orig) = (m - kc, |r: usize| m + kc - 1 - r);
        for r in 0..kc {
            // L21[r, :] Ut = A[B row r, T cols]  (Ut upper triangular).
            for c in 0..kc {
                let mut v = get(b_orig(r), t0 + c);
                for q in 0..c {
                    v -= l21[r * kc + q] * at(&top, t0 + q, t0 + c);
                }
                l21[r * kc + c] = v / at(&top, t0 + c, t0 + c);
            }
        }
        for r in 0..kc {
            // Lt U12 = A[T rows, B cols]  (Lt unit lower triangular); rows in order so earlier ones are final.
            for c in 0..kc {
                let mut v = get(t0 + r, b_orig(c));
                for q in 0..r {
                    v -= at(&top, t0 + r, t0 + q) * u12[q * kc + c];
                }
                u12[r * kc + c] = v;
            }
        }
        // Bottom block reversed, minus L21 U12 in its last corner.
        // Row s of the reversed block is original row n - 1 - s read backwards, without the columns < m.
        let mut bot = vec![0.0; nb * wb];
        for (s, row) in bot.chunks_exact_mut(wb).enumerate() {
            let src = &full[(n - 1 - s) * wb..(n - s) * wb];
            for (dst, &v) in row.iter_mut().zip(src.iter().rev()) {
                *dst = v;
            }
            for t in (s + 1).max(nb)..s + kb + 1 {
                row[t + kb - s] = 0.0;
            }
        }
        for r in 0..kc {
            for c in 0..kc {
                let corr: f64 = (0..kc).map(|q| l21[r * kc + q] * u12[q * kc + c]).sum();
                let (s, t) = (nb - kc + r, nb - kc + c);
                bot[s * wb + t + kb - s] -= corr;
            }
        }
        let umax_bot = eliminate(&mut bot, nb, kb, kb, tiny).map_err(|e| match e {
            BandLuError::Breakdown { index, pivot } => BandLuError::Breakdown { index: n - 1 - index, pivot },
            other => other,
        })?;
        let umax_c = u12.iter().fold(0.0_f64, |q, v| q.max(v.abs()));
        let mut lu = BandLu {
            n,
            m,
            kc,
            fwd: vec![[[0.0; 2]; TW]; nb],
            bwd: vec![[[0.0; 2]; TW]; nb],
            dinv: vec![[0.0; 2]; nb],
            l21,
            u12,
            y: vec![[0.0; 2]; nb],
            growth: if amax > 0.0 { umax_top.max(umax_bot).max(umax_c) / amax } else { 1.0 },
        };
        for (lane, (w, len)) in [(&top, m), (&bot, nb)].into_iter().enumerate() {
            for s in 0..len {
                let d = 1.0 / at(w, s, s);
                lu.dinv[s][lane] = d;
                for k in 1..=kb {
                    if s >= k {
                        lu.fwd[s][k - 1][lane] = -at(w, s, s - k);
                    }
                    if s + k < len {
                        lu.bwd[s][k - 1][lane] = -at(w, s, s + k) * d;
                    }
                }
            }
        }
        Ok(lu)
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Element growth `max |U| / max |A|` over both chains and the coupling block.
    pub fn growth(&self) -> f64 {
        self.growth
    }

    /// Overwrite `b` with `A^-1 b`, multiply-adds fused. No allocation. Call with `FMA = true` only where the
    /// processor has fused multiply-add (inside a function compiled for it); `false` gives plain multiply and add.
    #[inline(always)]
    pub fn solve_in_place_with<const FMA: bool>(&mut self, b: &mut [f64]) -> Result<(), BandLuError> {
        let (n, m, kc) = (self.n, self.m, self.kc);
        if b.len() != n {
            return Err(BandLuError::Length { expected: n, got: b.len() });
        }
        let nb = n - m;
        let (fwd, bwd, dinv, y) = (&self.fwd[..nb], &self.bwd[..nb], &self.dinv[..nb], &mut self.y[..nb]);
        // Forward: top row s and bottom row n - 1 - s side by side (phase 1), the bottom chain alone (phase 2), and
        // its last kc rows, which also take the top chain's last kc results through L21 (phase 3).
        let mut win = [[0.0; 2]; TW];
        let (b_top, b_bot) = b.split_at(nb);
        // Blocks of TW rows: unrolled, the window's shift is a renaming of registers instead of TW - 1 moves per
        // row, which with the loop's own bookkeeping were as many instructions as the arithmetic. Same operations
        // in the same order as one row at a time.
        let full = m - m % TW;
        for (((c, ys), bt), bb) in fwd[..full]
            .chunks_exact(TW)
            .zip(y[..full].chunks_exact_mut(TW))
            .zip(b_top[..full].chunks_exact(TW))
            .zip(b_bot.rchunks_exact(TW))
        {
            // indexed: the unrolled block reads its rows forward and the bottom chain's right-hand side backward
            #[allow(clippy::needless_range_loop)]
            for t in 0..TW {
                ys[t] = chain_step::<FMA>(&c[t], &mut win, [bt[t], bb[TW - 1 - t]]);
            }
        }
        for s in full..m {
            y[s] = chain_step::<FMA>(&fwd[s], &mut win, [b_top[s], b_bot[m - 1 - s]]);
        }
        let (y_top, y_rest) = y.split_at_mut(m);
        let y_top_end = &y_top[m - kc..];
        let (y_alone, y_coupled) = y_rest.split_at_mut(nb - kc - m);
        for ((c, ys), &bb) in fwd[m..nb - kc].iter().zip(y_alone.iter_mut()).zip(b_top[m + kc..].iter().rev()) {
            *ys = chain_step::<FMA>(c, &mut win, [0.0, bb]);
        }
        for (((c, ys), &bb), lrow) in fwd[nb - kc..]
            .iter()
            .zip(y_coupled.iter_mut())
            .zip(b_top[m..m + kc].iter().rev())
            .zip(self.l21.chunks_exact(kc.max(1)))
        {
            let corr: f64 = lrow.iter().zip(y_top_end).map(|(l, yt)| l * yt[0]).sum();
            *ys = chain_step::<FMA>(c, &mut win, [0.0, bb - corr]);
        }
        // Backward: the bottom chain's first rows (B's last, next to the split) alone, the top lane idle at zero
        // (phase 1); U12 couples their results into the top chain's last rows; then both chains run to their ends.
        let mut win = [[0.0; 2]; TW];
        let (b_top, b_bot) = b.split_at_mut(nb);
        let (x_top, x_alone) = b_top.split_at_mut(m);
        // Bottom rows s = nb - 1 down to m are original rows m up to nb - 1.
        for (((c, ys), d), xb) in
            bwd[m..].iter().rev().zip(y[m..].iter().rev()).zip(dinv[m..].iter().rev()).zip(x_alone.iter_mut())
        {
            *xb = chain_step::<FMA>(c, &mut win, [0.0, ys[1] * d[1]])[1];
        }
        // Bottom rows nb - kc + c are original rows m + kc - 1 - c.
        for (urow, yt) in self.u12.chunks_exact(kc.max(1)).zip(y[m - kc..m].iter_mut()) {
            yt[0] -= urow.iter().zip(x_alone[..kc].iter().rev()).map(|(u, x)| u * x).sum::<f64>();
        }
        // Top rows s = m - 1 down to 0 beside bottom rows s, i.e. original rows nb up to n - 1; blocks of TW rows
        // from the end as in the forward pass, then the first m % TW rows.
        let rest = m % TW;
        for ((((c, ys), d), xt), xb) in bwd[..m]
            .rchunks_exact(TW)
            .zip(y[..m].rchunks_exact(TW))
            .zip(dinv[..m].rchunks_exact(TW))
            .zip(x_top.rchunks_exact_mut(TW))
            .zip(b_bot.chunks_exact_mut(TW))
        {
            // indexed: the top chain's rows run backward in the block, the bottom chain's forward
            #[allow(clippy::needless_range_loop)]
            for t in 0..TW {
                let e = TW - 1 - t;
                [xt[e], xb[t]] = chain_step::<FMA>(&c[e], &mut win, [ys[e][0] * d[e][0], ys[e][1] * d[e][1]]);
            }
        }
        for s in (0..rest).rev() {
            let (ys, d) = (y[s], dinv[s]);
            [x_top[s], b_bot[m - 1 - s]] = chain_step::<FMA>(&bwd[s], &mut win, [ys[0] * d[0], ys[1] * d[1]]);
        }
        Ok(())
    }

    /// [`Self::solve_in_place_with`] without fused multiply-adds (any processor).
    pub fn solve_in_place(&mut self, b: &mut [f64]) -> Result<(), BandLuError> {
        self.solve_in_place_with::<false>(b)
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

    /// Reference: the same elimination in natural order with a textbook substitution (no reordering, no lanes).
    fn plain_band_solve(a: &BandMatrix, b: &[f64]) -> Vec<f64> {
        let (n, kl, ku) = (a.n(), a.kl(), a.ku());
        let wb = kl + ku + 1;
        let mut w = vec![0.0; n * wb];
        for i in 0..n {
            for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                w[i * wb + j + kl - i] = a.get(i, j).unwrap();
            }
        }
        eliminate(&mut w, n, kl, ku, 0.0).unwrap();
        let at = |i: usize, j: usize| w[i * wb + j + kl - i];
        let mut x = b.to_vec();
        for i in 0..n {
            for j in i.saturating_sub(kl)..i {
                x[i] -= at(i, j) * x[j];
            }
        }
        for i in (0..n).rev() {
            for j in (i + 1)..(i + ku + 1).min(n) {
                x[i] -= at(i, j) * x[j];
            }
            x[i] /= at(i, i);
        }
        x
    }

    #[test]
    fn repeated_solves_give_the_same_result() {
        let a = rotor_like(40, 7, 0.1);
        let mut lu = BandLu::factor(&a).unwrap();
        let b1: Vec<f64> = (0..40).map(|i| i as f64).collect();
        let x1 = lu.solve(&b1).unwrap();
        let _ = lu.solve(&vec![5.0; 40]).unwrap();
        assert_eq!(lu.solve(&b1).unwrap(), x1);
    }

    fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max)
    }

    /// Random band matrix with a dominant diagonal and a skew part (both chains and the coupling blocks non-trivial).
    fn random_band(n: usize, kl: usize, ku: usize, seed: u64) -> BandMatrix {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut a = BandMatrix::zeros(n, kl, ku);
        for i in 0..n {
            for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                let v: f64 = rng.random_range(-1.0..1.0);
                a.add(i, j, if i == j { 3.0 * (kl + ku) as f64 + 1.0 + v } else { v }).unwrap();
            }
        }
        a
    }

    /// Twisted solve against the dense LU and the plain band LU (forward error relative to `max |x|` below `fwd_tol`),
    /// and its normwise backward error `|A x - b| / (|A| |x| + |b|)` (max norms) near the unit round-off.
    fn check_twin(a: &BandMatrix, what: &str) {
        check_twin_tol(a, what, 1e-12)
    }

    fn check_twin_tol(a: &BandMatrix, what: &str, fwd_tol: f64) {
        let n = a.n();
        let mut twin = BandLu::factor(a).unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).cos() - 0.2).collect();
        let xd = a.to_dense().lu().solve(&nalgebra::DVector::from_vec(b.clone())).unwrap();
        let xp = plain_band_solve(a, &b);
        let scale = xd.iter().fold(1e-300_f64, |q, v| q.max(v.abs()));
        let mut x = b.clone();
        twin.solve_in_place_with::<false>(&mut x).unwrap();
        let mut xf = b.clone();
        twin.solve_in_place_with::<true>(&mut xf).unwrap();
        let dense = a.to_dense();
        let anorm = (0..n).map(|i| dense.row(i).iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
        let bnorm = b.iter().fold(0.0_f64, |q, v| q.max(v.abs()));
        for (name, sol) in [("plain", &x), ("fused", &xf)] {
            let err = max_abs_diff(sol, xd.as_slice()) / scale;
            assert!(err < fwd_tol, "{what}, {name}: twin vs dense {err:e}");
            let errp = max_abs_diff(sol, &xp) / scale;
            assert!(errp < fwd_tol, "{what}, {name}: twin vs plain band LU {errp:e}");
            let mut r: Vec<f64> = b.iter().map(|v| -v).collect();
            a.mul_add(1.0, sol, &mut r);
            let xnorm = sol.iter().fold(0.0_f64, |q, v| q.max(v.abs()));
            let berr = r.iter().fold(0.0_f64, |q, v| q.max(v.abs())) / (anorm * xnorm + bnorm);
            assert!(berr < 1e-15, "{what}, {name}: backward error {berr:e}");
        }
        assert!(twin.growth() < 10.0, "{what}: growth {}", twin.growth());
    }

    #[test]
    fn twin_solve_matches_dense_and_plain_band_lu() {
        // Small sizes fall back to one chain; kl != ku exercises the reversed bands and the coupling blocks.
        for (n, kl, ku) in
            [(1, 0, 0), (2, 1, 1), (5, 2, 2), (27, 7, 7), (28, 7, 7), (29, 7, 7), (37, 7, 7), (324, 7, 7)]
        {
            check_twin(&rotor_like(n, kl, 0.3), &format!("rotor-like n={n}"));
            check_twin(&random_band(n, kl, ku, n as u64), &format!("random n={n} kl={kl} ku={ku}"));
        }
        for (n, kl, ku, seed) in [(324, 7, 7, 1), (100, 3, 5, 2), (101, 5, 3, 3), (40, 0, 4, 5)] {
            check_twin(&random_band(n, kl, ku, seed), &format!("random n={n} kl={kl} ku={ku}"));
        }
        assert!(matches!(BandLu::factor(&rotor_like(30, 8, 0.1)), Err(BandLuError::Band { kl: 8, ku: 8, .. })));
    }

    #[test]
    fn twin_solve_of_the_rotor_effective_matrix() {
        // The Newmark effective matrix of the default rotor at 1000 rpm and 100 us steps, as the integrator builds it.
        let model = crate::fe::FeModel::assemble(&crate::spec::RotorSpec::default()).unwrap();
        let omega = crate::spec::rpm_to_rad_s(1000.0);
        let keff = crate::integrate::newmark_effective_matrix(&model, 1e-4, omega).unwrap();
        check_twin(&keff, "rotor K_eff");
        // And a stiffness-dominated one (long step): the symmetric part's conditioning is much worse.
        let kslow = crate::integrate::newmark_effective_matrix(&model, 1.0, omega).unwrap();
        // Badly conditioned: the plain band LU is ~4e-10 from the dense LU too; the backward error stays tiny.
        check_twin_tol(&kslow, "rotor K_eff, 1 s step", 1e-8);
    }

    #[test]
    fn twin_breakdown_and_length_are_errors() {
        let mut a = BandMatrix::zeros(3, 1, 1);
        a.add(0, 0, 1.0).unwrap();
        a.add(2, 2, 1.0).unwrap();
        assert!(matches!(BandLu::factor(&a), Err(BandLuError::Breakdown { index: 1, .. })));
        let mut lu = BandLu::factor(&rotor_like(40, 7, 0.1)).unwrap();
        assert_eq!(lu.solve_in_place(&mut [0.0; 39]), Err(BandLuError::Length { expected: 40, got: 39 }));
        assert_eq!(lu.solve_in_place(&mut [0.0; 41]), Err(BandLuError::Length { expected: 40, got: 41 }));
    }
}
