//! Takagi-Sugeno model of the damper force coefficients (the paper's section 6, Eqs. 31-32), used by the fuzzy law.
//!
//! Two single-input TS systems on the eccentricity ratio `eps`, one for `B_r` and one for `B_t`, each with `R`
//! Gaussian memberships `w_i = exp(-(eps - center_i)^2 / (2 sigma_i^2))` and linear consequents
//! `slope_i eps + offset_i`; the output is `sum(w_i (slope_i eps + offset_i)) / sum(w_i)`.
//!
//! Normalisation (the paper is silent; the identification tool follows this): the outputs are the **signed**
//! coefficients per unit viscosity **and per unit whirl rate**, i.e. they approximate
//! `damper::radial_tangential_per_viscosity(geom, eps, 1.0)` (negative for `eps > 0`, N/(Pa s)/(rad/s)) at unit
//! *forward* whirl; the law multiplies `B_r` by `|omega|` and `B_t` by `omega` (the film is always centring). The paper's Eqs. 31-32 give magnitudes for its own (uncorrected)
//! forces and are not used.
//!
//! The weights are powers of two, `2^(k_i (eps - c_i)^2)` with `k_i = -log2(e) / (2 sigma_i^2)`, in one pass over
//! the rules. Far outside every membership, where their sum underflows (to 0/0 at worst), they are evaluated again
//! relative to the largest one, whose weight is 1, so the division is always safe.

use crate::blob::{self, BlobError, FloatFields};
use crate::ParamError;

/// One TS system as plain arrays (`R` rules).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TsSystemData<const R: usize> {
    /// Membership centres on `eps`.
    pub center: [f32; R],
    /// Membership widths (> 0).
    pub sigma: [f32; R],
    /// Consequent slopes.
    pub slope: [f32; R],
    /// Consequent offsets.
    pub offset: [f32; R],
}

impl<const R: usize> TsSystemData<R> {
    const fn zeroed() -> Self {
        TsSystemData { center: [0.0; R], sigma: [0.0; R], slope: [0.0; R], offset: [0.0; R] }
    }

    fn visit(&self, f: &mut dyn FnMut(f32)) {
        blob::visit_rows(&[self.center, self.sigma, self.slope, self.offset], f);
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&mut f32)) {
        for row in [&mut self.center, &mut self.sigma, &mut self.slope, &mut self.offset] {
            row.iter_mut().for_each(&mut *f);
        }
    }
}

/// The two TS systems, `B_r / omega` and `B_t / omega` per unit viscosity, as plain arrays.
///
/// Blob field order: `br.center, br.sigma, br.slope, br.offset, bt.center, bt.sigma, bt.slope, bt.offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TsModelData<const R: usize> {
    pub br: TsSystemData<R>,
    pub bt: TsSystemData<R>,
}

impl<const R: usize> TsModelData<R> {
    /// All zeros (a start for filling from a blob).
    pub const fn zeroed() -> Self {
        TsModelData { br: TsSystemData::zeroed(), bt: TsSystemData::zeroed() }
    }

    blob::blob_methods!();
}

impl<const R: usize> FloatFields for TsModelData<R> {
    const MAGIC: [u8; 4] = *b"MRTS";
    const COUNT: usize = 8 * R;
    const DIM: usize = R;

    fn visit(&self, f: &mut dyn FnMut(f32)) {
        self.br.visit(f);
        self.bt.visit(f);
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&mut f32)) {
        self.br.visit_mut(f);
        self.bt.visit_mut(f);
    }
}

/// Why TS data was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TsError {
    Param(ParamError),
    Blob(BlobError),
}

impl From<BlobError> for TsError {
    fn from(e: BlobError) -> Self {
        TsError::Blob(e)
    }
}

impl core::fmt::Display for TsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            TsError::Param(e) => e.fmt(f),
            TsError::Blob(e) => e.fmt(f),
        }
    }
}

/// One rule of one TS system ready to evaluate. The width is stored as `k = -log2(e) / (2 sigma^2)`, so that the
/// membership is a power of two, `w = 2^(k (eps - c)^2)`, and needs no change of base when it is evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rule {
    center: f32,
    neg_log2e_inv_two_sigma2: f32,
    slope: f32,
    offset: f32,
}

impl Rule {
    /// The membership's base-2 exponent `k (eps - c)^2` (`<= 0`).
    #[inline(always)]
    fn exponent(&self, eps: f32) -> f32 {
        let d = eps - self.center;
        d * d * self.neg_log2e_inv_two_sigma2
    }

    #[inline(always)]
    fn weight(&self, eps: f32) -> f32 {
        crate::fmath::exp2(self.exponent(eps))
    }

    #[inline(always)]
    fn consequent(&self, eps: f32) -> f32 {
        self.slope * eps + self.offset
    }
}

/// Below this sum of the plain weights, [`TsModel::per_whirl`] hands over to [`TsModel::relative_to_largest`]. A
/// weight that flushes to zero is below `2^-126`, so above this sum the flushed ones change it by less than
/// `R 2^-30` relative: below f32 rounding for any capacity up to 16 rules.
const DEN_MIN: f32 = 1.262_177_4e-29; // 2^-96

/// `num / den` of one system, or its cold path when `den` is too small or NaN.
#[inline(always)]
fn quotient(num: f32, den: f32, far: impl FnOnce() -> f32) -> f32 {
    // false for a NaN sum as well
    if den >= DEN_MIN {
        finite_or_zero(num / den)
    } else {
        far()
    }
}

fn finite_or_zero(v: f32) -> f32 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// Checks one system's arrays (`[center, sigma, slope, offset]`, the first `rules` entries of `sigma`) and writes
/// `-log2(e) / (2 sigma^2)`. Not generic: one copy of the code whatever the capacity.
#[inline(never)]
fn check_system(
    arrays: [&[f32]; 4],
    rules: usize,
    names: [&'static str; 4],
    neg_log2e_inv_two_sigma2: &mut [f32],
) -> Result<(), ParamError> {
    let [center, sigma, slope, offset] = arrays;
    for (a, field) in [(center, names[0]), (slope, names[2]), (offset, names[3])] {
        if !a.iter().all(|v| v.is_finite()) {
            return Err(ParamError { field, expected: "all entries finite" });
        }
    }
    for (n, &s) in neg_log2e_inv_two_sigma2.iter_mut().zip(sigma).take(rules) {
        let v = -core::f32::consts::LOG2_E / (2.0 * s * s);
        if !(s.is_finite() && s > 0.0 && v.is_finite()) {
            return Err(ParamError { field: names[1], expected: "all entries finite and > 0 (>= 1e-19)" });
        }
        *n = v;
    }
    Ok(())
}

/// Reads `n` floats into the start of `dst`.
#[inline(never)]
fn read_floats(f: &mut blob::Floats<'_>, dst: &mut [f32], n: usize) {
    dst.iter_mut().take(n).for_each(|v| *v = f.take_f32());
}

/// `B_r / omega` and `B_t / omega` per unit viscosity as TS systems, rule by rule: `[br, bt]` of one rule lie
/// together in the order [`Self::per_whirl`] reads them, so both systems go through one loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TsModel<const R: usize> {
    /// Active rules (the first `rules` entries; at most `R`).
    rules: usize,
    rule: [[Rule; 2]; R],
}

impl<const R: usize> TsModel<R> {
    /// Checks that every entry is finite and every width positive (data of exactly `R` rules).
    pub fn from_data(d: &TsModelData<R>) -> Result<Self, TsError> {
        Self::from_data_of(d)
    }

    /// As [`Self::from_data`] for data of `M` rules, `1 <= M <= R`, held in this capacity.
    #[inline(never)]
    #[cold]
    pub fn from_data_of<const M: usize>(d: &TsModelData<M>) -> Result<Self, TsError> {
        if !(1..=R).contains(&M) {
            return Err(TsError::Blob(BlobError::Capacity { min: 1, max: R, found: M }));
        }
        let widen = |s: &TsSystemData<M>| {
            let w = |a: &[f32; M]| core::array::from_fn(|i| a.get(i).copied().unwrap_or(1.0));
            TsSystemData::<R> { center: w(&s.center), sigma: w(&s.sigma), slope: w(&s.slope), offset: w(&s.offset) }
        };
        Self::checked(&widen(&d.br), &widen(&d.bt), M)
    }

    #[inline(never)]
    #[cold]
    fn checked(br: &TsSystemData<R>, bt: &TsSystemData<R>, rules: usize) -> Result<Self, TsError> {
        let (mut k_r, mut k_t) = ([0.0f32; R], [0.0f32; R]);
        check_system([&br.center, &br.sigma, &br.slope, &br.offset], rules, BR_NAMES, &mut k_r)
            .map_err(TsError::Param)?;
        check_system([&bt.center, &bt.sigma, &bt.slope, &bt.offset], rules, BT_NAMES, &mut k_t)
            .map_err(TsError::Param)?;
        let rule = |d: &TsSystemData<R>, k: &[f32; R], i: usize| Rule {
            center: d.center[i],
            neg_log2e_inv_two_sigma2: k[i],
            slope: d.slope[i],
            offset: d.offset[i],
        };
        Ok(TsModel { rules, rule: core::array::from_fn(|i| [rule(br, &k_r, i), rule(bt, &k_t, i)]) })
    }

    /// Loads and checks a blob of any rule count from 1 to `R`.
    #[inline(never)]
    #[cold]
    pub fn from_blob(bytes: &[u8]) -> Result<Self, TsError> {
        let (m, mut f) = blob::decode_dyn(bytes, TsModelData::<R>::MAGIC, 1..=R, |m| 8 * m)?;
        let mut read = || {
            let mut s = TsSystemData::<R> { center: [0.0; R], sigma: [1.0; R], slope: [0.0; R], offset: [0.0; R] };
            for row in [&mut s.center, &mut s.sigma, &mut s.slope, &mut s.offset] {
                read_floats(&mut f, row, m);
            }
            s
        };
        let br = read();
        let bt = read();
        Self::checked(&br, &bt, m)
    }

    /// Active rules.
    pub fn rules(&self) -> usize {
        self.rules
    }

    /// `(B_r, B_t)` per unit viscosity and unit whirl rate at `eps` (signed; see the module doc); `(0, 0)` for a
    /// non-finite `eps`.
    ///
    /// One pass over the rules with the plain weights, each `<= 1`: near at least one membership their sum is far
    /// from underflow. Otherwise (and for a non-finite `eps`, whose weights are NaN or 0) the cold path evaluates
    /// them relative to the largest. Not inlined: one copy for every caller.
    #[inline(never)]
    pub fn per_whirl(&self, eps: f32) -> (f32, f32) {
        let (mut num_r, mut den_r, mut num_t, mut den_t) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
        for [r, t] in self.rule.get(..self.rules).unwrap_or_default() {
            let (w_r, w_t) = (r.weight(eps), t.weight(eps));
            num_r += w_r * r.consequent(eps);
            den_r += w_r;
            num_t += w_t * t.consequent(eps);
            den_t += w_t;
        }
        (
            quotient(num_r, den_r, || self.relative_to_largest(eps, 0)),
            quotient(num_t, den_t, || self.relative_to_largest(eps, 1)),
        )
    }

    /// System `sys`'s output (0: `B_r`, 1: `B_t`) with the weights relative to the largest one, so their sum is at
    /// least 1 and the division is safe even far outside every membership, where the plain weights underflow.
    #[cold]
    #[inline(never)]
    fn relative_to_largest(&self, eps: f32, sys: usize) -> f32 {
        if !eps.is_finite() {
            return 0.0;
        }
        let rules = || self.rule.get(..self.rules).unwrap_or_default().iter().filter_map(|p| p.get(sys));
        // Each exponent once, and their maximum by plain comparisons (`f32::max` is a call to `fmaxf` on the M4,
        // no VMAXNM); a +0/-0 tie of the maximum changes no weight.
        let mut exponents = [0.0f32; R];
        let mut top = f32::NEG_INFINITY;
        for (e, r) in exponents.iter_mut().zip(rules()) {
            *e = r.exponent(eps);
            if *e > top {
                top = *e;
            }
        }
        if !top.is_finite() {
            return 0.0;
        }
        let (mut num, mut den) = (0.0f32, 0.0f32);
        for (&e, r) in exponents.iter().zip(rules()) {
            let w = crate::fmath::exp2(e - top);
            num += w * r.consequent(eps);
            den += w;
        }
        // den >= 1: the largest weight is 2^0
        finite_or_zero(num / den)
    }
}

const BR_NAMES: [&str; 4] = ["br.center", "br.sigma", "br.slope", "br.offset"];
const BT_NAMES: [&str; 4] = ["bt.center", "bt.sigma", "bt.slope", "bt.offset"];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::damper::{radial_tangential_per_viscosity, SfdGeometry};
    use crate::testkit::tangent_fit;

    #[test]
    fn weighted_average_matches_hand_computation() {
        let mut d = TsModelData::<2>::zeroed();
        d.br = TsSystemData { center: [0.0, 1.0], sigma: [0.5, 0.5], slope: [1.0, -2.0], offset: [3.0, 0.5] };
        d.bt = d.br;
        let m = TsModel::from_data(&d).unwrap();
        let eps = 0.3f64;
        let w0 = (-(eps * eps) / 0.5).exp();
        let w1 = (-((eps - 1.0) * (eps - 1.0)) / 0.5).exp();
        let expect = (w0 * (eps + 3.0) + w1 * (-2.0 * eps + 0.5)) / (w0 + w1);
        let (br, bt) = m.per_whirl(eps as f32);
        assert!(((br as f64) - expect).abs() < 1e-6 && br == bt);
    }

    /// The TS output in f64 with the weights relative to the largest (no underflow anywhere).
    fn reference(s: &TsSystemData<5>, eps: f64) -> f64 {
        let e: [f64; 5] =
            core::array::from_fn(|i| -(eps - s.center[i] as f64).powi(2) / (2.0 * (s.sigma[i] as f64).powi(2)));
        let top = e.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let (mut num, mut den) = (0.0, 0.0);
        for (i, &e) in e.iter().enumerate() {
            let w = (e - top).exp();
            num += w * (s.slope[i] as f64 * eps + s.offset[i] as f64);
            den += w;
        }
        num / den
    }

    #[test]
    fn both_weightings_match_the_f64_model_inside_and_far_outside_the_memberships() {
        let d = tangent_fit();
        let m = TsModel::from_data(&d).unwrap();
        // eps from inside every membership to where the plain weights underflow (the cold path), and back
        let (mut cold, mut hot) = (0, 0);
        for i in 0..=4000 {
            let eps = -1.5 + 0.001 * i as f32;
            let (br, bt) = m.per_whirl(eps);
            for (got, sys, name) in [(br, &d.br, "br"), (bt, &d.bt, "bt")] {
                let want = reference(sys, eps as f64);
                // the consequents' scale at eps: an f32 weight error of a few ulp moves the output by this much
                let scale = (0..5).map(|k| (sys.slope[k] * eps + sys.offset[k]).abs() as f64).fold(0.0, f64::max);
                assert!(((got as f64) - want).abs() <= 2e-6 * scale, "{name} at eps {eps}: {got} vs {want}");
            }
            let den: f32 = m.rule.iter().take(m.rules).map(|p| p[1].weight(eps)).sum();
            if den >= DEN_MIN {
                hot += 1;
            } else {
                cold += 1;
            }
        }
        assert!(hot > 1000 && cold > 1000, "both paths exercised: {hot} plain, {cold} relative");
    }

    #[test]
    fn tangent_fit_tracks_the_film_coefficients() {
        let m = TsModel::from_data(&tangent_fit()).unwrap();
        let g = SfdGeometry::PAPER;
        for i in 0..5 {
            let c = 0.15 * i as f32;
            let (br, bt) = m.per_whirl(c);
            let (r, t) = radial_tangential_per_viscosity(&g, c, 1.0);
            assert!((br - r).abs() < 0.02 * t.abs().max(0.01), "eps {c}: {br} vs {r}");
            assert!((bt - t).abs() < 0.02 * t.abs().max(0.01), "eps {c}: {bt} vs {t}");
        }
    }

    #[test]
    fn far_outside_every_membership_is_finite() {
        let m = TsModel::from_data(&tangent_fit()).unwrap();
        for eps in [-1e30f32, -5.0, 3.0, 1e20, f32::MAX] {
            let (br, bt) = m.per_whirl(eps);
            assert!(br.is_finite() && bt.is_finite(), "eps {eps}");
        }
        // nearest rule dominates far away: at eps = 3 the last rule's line
        let d = tangent_fit();
        let (_, bt) = m.per_whirl(3.0);
        let last = d.bt.slope[4] * 3.0 + d.bt.offset[4];
        assert!((bt - last).abs() < 1e-3 * last.abs());
        assert_eq!(m.per_whirl(f32::NAN), (0.0, 0.0));
    }

    #[test]
    fn bad_data_names_the_field_and_blob_round_trips() {
        let mut d = tangent_fit();
        d.bt.sigma[2] = 0.0;
        match TsModel::from_data(&d).unwrap_err() {
            TsError::Param(p) => assert_eq!(p.field, "bt.sigma"),
            e => panic!("{e:?}"),
        }
        let d = tangent_fit();
        let mut buf = [0u8; 256];
        let n = d.to_blob(&mut buf).unwrap();
        assert_eq!(n, TsModelData::<5>::blob_len());
        assert_eq!(TsModelData::<5>::from_blob(&buf[..n]).unwrap(), d);
        assert!(TsModel::<5>::from_blob(&buf[..n]).is_ok());
        assert_eq!(TsModelData::<4>::from_blob(&buf[..n]).unwrap_err(), BlobError::Dimension { expected: 4, found: 5 });
        // fewer rules than the capacity: the same outputs
        let big = TsModel::<8>::from_blob(&buf[..n]).unwrap();
        let exact = TsModel::<5>::from_data(&d).unwrap();
        assert_eq!((big.rules(), TsModel::<8>::from_data_of(&d).unwrap().rules()), (5, 5));
        for i in 0..40 {
            let eps = -0.2 + 0.04 * i as f32;
            assert_eq!(big.per_whirl(eps), exact.per_whirl(eps), "eps {eps}");
        }
        assert_eq!(
            TsModel::<4>::from_blob(&buf[..n]).unwrap_err(),
            TsError::Blob(BlobError::Capacity { min: 1, max: 4, found: 5 })
        );
        buf[n / 2] ^= 0x10;
        assert_eq!(TsModelData::<5>::from_blob(&buf[..n]).unwrap_err(), BlobError::Crc);
        // a reduced-model blob is not a TS blob
        let rm = crate::testkit::Jeffcott::default().model_data();
        let mut big = [0u8; 1024];
        let n = rm.to_blob(&mut big).unwrap();
        assert_eq!(TsModelData::<6>::from_blob(&big[..n]).unwrap_err(), BlobError::Magic);
    }
}
