//! Reduced discrete-time rotor model and its steady-state observer.
//!
//! The model has `N` states; the last two are the synchronous unbalance force at the disc node in the fixed frame,
//! `[F_ux, F_uy]` in N, a disturbance that rotates with the spin. The exported `a_d` holds that 2x2 block at the
//! design speed; each step the core replaces it by the rotation `exp(J Omega T)` at the *measured* speed, so the
//! model tracks speed changes without being regenerated. (Any coupling of other states into the two unbalance rows
//! is kept as exported.)
//!
//! The input is the damper force `[F_x, F_y]` in N at the damper node **in excess of the linear film damping
//! `c0 v_damper` at the field-off viscosity `mu_f` that `a_d` already contains**, `f = f_film + c0(mu_f) v_damper`
//! (the exporter's convention: with the field off and a small orbit `f ~ 0`, and the model alone is the uncontrolled
//! rotor). Accordingly `disc_acc` is the acceleration at zero *input*, which includes `-c0 v_damper`; the
//! [`crate::Controller`] adds `c0 v_damper` to the input and to the law's `P`. A model without film damping in
//! `a_d` is the special case `mu_f = 0` of this convention. The observer runs in current (filter) form:
//!
//! ```text
//! x_pred = A_d x + B_d f
//! x      = x_pred + L (y - C x_pred)
//! ```
//!
//! so `L` must be the filter-form (current-estimate) steady-state Kalman gain. `y` are the four probes in the order
//! `[disc x, disc y, damper x, damper y]`, m. State scaling is the generator's choice: the core only uses the
//! SI output rows (`disc_pos`, `disc_vel`, `disc_acc`, `damper_pos`, `damper_vel`).
//!
//! Per step the cost is `N^2 + 10 N` multiply-adds (prediction, innovation, gain) plus `10 N` for the projections
//! of [`Estimate`]; the unbalance rotation is recomputed only when the measured speed changes.

use nalgebra::{SMatrix, SVector};

use crate::blob::{self, BlobError, FloatFields, Floats};
use crate::ParamError;

/// Everything needed to build a [`ReducedModel`], as plain row-major arrays (what the generator writes).
///
/// Blob field order: `period_s, design_speed_rad_s, a_d, b_d, c_meas, l_gain, disc_pos, disc_vel, disc_acc,
/// disc_acc_per_force, damper_pos, damper_vel` (each matrix row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedModelData<const N: usize> {
    /// Sampling period the matrices were discretised for, s.
    pub period_s: f32,
    /// Spin speed at which `a_d`'s unbalance block was exported, rad/s.
    pub design_speed_rad_s: f32,
    /// Discrete state matrix (ZOH), N x N.
    pub a_d: [[f32; N]; N],
    /// Discrete input matrix (ZOH), input = damper force `[F_x, F_y]` N, N x 2.
    pub b_d: [[f32; 2]; N],
    /// Probe outputs `[disc x, disc y, damper x, damper y]` in m, 4 x N.
    pub c_meas: [[f32; N]; 4],
    /// Filter-form steady-state Kalman gain, N x 4.
    pub l_gain: [[f32; 4]; N],
    /// Disc displacement `[x, y]` in m, 2 x N.
    pub disc_pos: [[f32; N]; 2],
    /// Disc velocity in m/s, 2 x N.
    pub disc_vel: [[f32; N]; 2],
    /// Continuous-time disc acceleration with zero damper force (incl. unbalance), m/s^2, 2 x N.
    pub disc_acc: [[f32; N]; 2],
    /// Disc acceleration per unit damper force, (m/s^2)/N, 2 x 2.
    pub disc_acc_per_force: [[f32; 2]; 2],
    /// Damper journal displacement in m, 2 x N.
    pub damper_pos: [[f32; N]; 2],
    /// Damper journal velocity in m/s, 2 x N.
    pub damper_vel: [[f32; N]; 2],
}

impl<const N: usize> ReducedModelData<N> {
    /// All zeros (a start for filling from a blob).
    pub const fn zeroed() -> Self {
        ReducedModelData {
            period_s: 0.0,
            design_speed_rad_s: 0.0,
            a_d: [[0.0; N]; N],
            b_d: [[0.0; 2]; N],
            c_meas: [[0.0; N]; 4],
            l_gain: [[0.0; 4]; N],
            disc_pos: [[0.0; N]; 2],
            disc_vel: [[0.0; N]; 2],
            disc_acc: [[0.0; N]; 2],
            disc_acc_per_force: [[0.0; 2]; 2],
            damper_pos: [[0.0; N]; 2],
            damper_vel: [[0.0; N]; 2],
        }
    }

    blob::blob_methods!();
}

impl<const N: usize> FloatFields for ReducedModelData<N> {
    const MAGIC: [u8; 4] = *b"MRRM";
    const COUNT: usize = 2 + N * N + 2 * N + 4 * N + 4 * N + 2 * N * 5 + 4; // = blob_count(N)
    const DIM: usize = N;

    fn visit(&self, f: &mut dyn FnMut(f32)) {
        f(self.period_s);
        f(self.design_speed_rad_s);
        blob::visit_rows(&self.a_d, f);
        blob::visit_rows(&self.b_d, f);
        blob::visit_rows(&self.c_meas, f);
        blob::visit_rows(&self.l_gain, f);
        blob::visit_rows(&self.disc_pos, f);
        blob::visit_rows(&self.disc_vel, f);
        blob::visit_rows(&self.disc_acc, f);
        blob::visit_rows(&self.disc_acc_per_force, f);
        blob::visit_rows(&self.damper_pos, f);
        blob::visit_rows(&self.damper_vel, f);
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&mut f32)) {
        f(&mut self.period_s);
        f(&mut self.design_speed_rad_s);
        blob::visit_rows_mut(&mut self.a_d, f);
        blob::visit_rows_mut(&mut self.b_d, f);
        blob::visit_rows_mut(&mut self.c_meas, f);
        blob::visit_rows_mut(&mut self.l_gain, f);
        blob::visit_rows_mut(&mut self.disc_pos, f);
        blob::visit_rows_mut(&mut self.disc_vel, f);
        blob::visit_rows_mut(&mut self.disc_acc, f);
        blob::visit_rows_mut(&mut self.disc_acc_per_force, f);
        blob::visit_rows_mut(&mut self.damper_pos, f);
        blob::visit_rows_mut(&mut self.damper_vel, f);
    }
}

/// Why model data was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ModelError {
    /// A field is out of range (non-finite entry, non-positive period...).
    Param(ParamError),
    /// The blob could not be read.
    Blob(BlobError),
}

impl From<ParamError> for ModelError {
    fn from(e: ParamError) -> Self {
        ModelError::Param(e)
    }
}

impl From<BlobError> for ModelError {
    fn from(e: BlobError) -> Self {
        ModelError::Blob(e)
    }
}

impl ModelError {
    /// The offending field, when the error is about a field's value.
    pub fn field(&self) -> Option<&'static str> {
        match self {
            ModelError::Param(p) => Some(p.field),
            ModelError::Blob(_) => None,
        }
    }
}

impl core::fmt::Display for ModelError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ModelError::Param(e) => e.fmt(f),
            ModelError::Blob(e) => e.fmt(f),
        }
    }
}

/// The model in the form the observer and the laws use (nalgebra fixed-size matrices of capacity `N`, SI outputs).
///
/// A model of `states() <= N` states fills the top-left of every matrix; the rest is zero, so the unused states stay
/// exactly zero and a product over the whole capacity equals the product over the active block. The per-period
/// products run over the active block only, so a small design costs what its size costs.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedModel<const N: usize> {
    pub period_s: f32,
    pub design_speed_rad_s: f32,
    /// As exported (unbalance block at the design speed).
    pub a_d: SMatrix<f32, N, N>,
    pub b_d: SMatrix<f32, N, 2>,
    pub c_meas: SMatrix<f32, 4, N>,
    pub l_gain: SMatrix<f32, N, 4>,
    pub disc_pos: SMatrix<f32, 2, N>,
    pub disc_vel: SMatrix<f32, 2, N>,
    pub disc_acc: SMatrix<f32, 2, N>,
    pub disc_acc_per_force: SMatrix<f32, 2, 2>,
    pub damper_pos: SMatrix<f32, 2, N>,
    pub damper_vel: SMatrix<f32, 2, N>,
    /// Active states; the last two are the unbalance force.
    states: usize,
    /// `a_d` with its unbalance block zeroed (the rotation at the measured speed is added per step) and, where the
    /// capacity has room, `b_d` in the two columns after the active ones: the prediction is then one product over
    /// `[x, f]`, in the same order of sums as `A x` followed by `B f`.
    a_plant: SMatrix<f32, N, N>,
    /// The output rows the laws use, stacked (disc position, velocity, acceleration, damper position, velocity):
    /// one pass over the state per period.
    outputs: SMatrix<f32, 10, N>,
}

/// The `R x C` top-left of a capacity matrix filled from row-major rows (the rest zero).
fn embed<const R: usize, const C: usize, const RR: usize, const CC: usize>(
    rows: &[[f32; CC]; RR],
) -> SMatrix<f32, R, C> {
    SMatrix::from_fn(|i, j| rows.get(i).and_then(|r| r.get(j)).copied().unwrap_or(0.0))
}

/// A capacity matrix whose top-left `rows x cols` block is read row-major from `floats` (the rest zero).
fn read_rows<const R: usize, const C: usize>(floats: &mut Floats<'_>, rows: usize, cols: usize) -> SMatrix<f32, R, C> {
    let mut m = SMatrix::<f32, R, C>::zeros();
    read_block(floats, m.as_mut_slice(), R, rows, cols);
    m
}

/// Row-major `rows x cols` floats into the column-major `dst` (columns `stride` apart). Not generic: one copy of
/// the code for every matrix shape.
#[inline(never)]
fn read_block(floats: &mut Floats<'_>, dst: &mut [f32], stride: usize, rows: usize, cols: usize) {
    for i in 0..rows {
        for j in 0..cols {
            let v = floats.take_f32();
            if let Some(e) = dst.get_mut(j * stride + i) {
                *e = v;
            }
        }
    }
}

/// `y[..rows] += M[..rows, ..x.len()] x` for a column-major capacity matrix: the active block only.
fn gemv_add<const R: usize, const C: usize>(m: &SMatrix<f32, R, C>, x: &[f32], rows: usize, y: &mut [f32]) {
    axpy_columns(m.as_slice(), R, x, rows, y);
}

/// The one kernel behind every per-period product: column `j` of the column-major `m` (columns `stride` apart)
/// times `x[j]`, added to `y[..rows]`. Not generic and not inlined, so the capacity does not multiply the code
/// (fully unrolled per matrix shape, the observer alone took 9 KB of flash).
#[inline(never)]
fn axpy_columns(m: &[f32], stride: usize, x: &[f32], rows: usize, y: &mut [f32]) {
    // slices of the exact active length, so the inner loops are plain counted loops
    let (Some(y), true) = (y.get_mut(..rows), stride >= rows && stride > 0) else { return };
    // four columns per pass: one load and store of y per four products. The sums keep the column order of the
    // one-column loop (y + a0 x0, then + a1 x1, ...), so the result is bit-identical to it. Rows go four at a
    // time and then one at a time over slices cut once per pass (no address arithmetic per row).
    let quads = x.len() / 4;
    for (block, xs) in m.chunks_exact(4 * stride).zip(x.chunks_exact(4)) {
        let (c01, c23) = block.split_at(2 * stride);
        let (c0, c1) = c01.split_at(stride);
        let (c2, c3) = c23.split_at(stride);
        let &[x0, x1, x2, x3] = xs else { continue };
        let (Some(c0), Some(c1), Some(c2), Some(c3)) = (c0.get(..rows), c1.get(..rows), c2.get(..rows), c3.get(..rows))
        else {
            continue;
        };
        let mut y4 = y.chunks_exact_mut(4);
        let (mut k0, mut k1, mut k2, mut k3) =
            (c0.chunks_exact(4), c1.chunks_exact(4), c2.chunks_exact(4), c3.chunks_exact(4));
        for (yq, ((a0, a1), (a2, a3))) in (&mut y4).zip((&mut k0).zip(&mut k1).zip((&mut k2).zip(&mut k3))) {
            for (yi, ((a0, a1), (a2, a3))) in yq.iter_mut().zip(a0.iter().zip(a1).zip(a2.iter().zip(a3))) {
                let mut v = *yi;
                v += a0 * x0;
                v += a1 * x1;
                v += a2 * x2;
                v += a3 * x3;
                *yi = v;
            }
        }
        let tail = k0.remainder().iter().zip(k1.remainder()).zip(k2.remainder().iter().zip(k3.remainder()));
        for (yi, ((a0, a1), (a2, a3))) in y4.into_remainder().iter_mut().zip(tail) {
            let mut v = *yi;
            v += a0 * x0;
            v += a1 * x1;
            v += a2 * x2;
            v += a3 * x3;
            *yi = v;
        }
    }
    let done = 4 * quads;
    for (col, &xj) in
        m.get(done * stride..).unwrap_or_default().chunks_exact(stride).zip(x.get(done..).unwrap_or_default())
    {
        for (yi, &a) in y.iter_mut().zip(col) {
            *yi += a * xj;
        }
    }
}

/// `M[.., ..x.len()] x` of a matrix with few rows (the output projections): the row count is a constant, so the
/// accumulators stay in registers; not inlined, so there is one copy per row count.
#[inline(never)]
fn few_rows<const ROWS: usize, const C: usize>(m: &SMatrix<f32, ROWS, C>, x: &[f32]) -> [f32; ROWS] {
    let mut y = [0.0f32; ROWS];
    // Opaque to the optimiser: the firmware's one controller lives in a static, and with its address known at
    // link time LTO spelled every element's address out in two instructions (506 instructions per period for
    // 100 products, `cargo xtask pil`) instead of loading at offsets from one register.
    let m = core::hint::black_box(m.as_slice());
    for (col, &xj) in m.chunks_exact(ROWS).zip(x) {
        for (yi, &a) in y.iter_mut().zip(col) {
            *yi += a * xj;
        }
    }
    y
}

fn check_finite<const R: usize, const C: usize>(field: &'static str, m: &SMatrix<f32, R, C>) -> Result<(), ParamError> {
    all_finite(field, m.as_slice())
}

#[inline(never)]
fn all_finite(field: &'static str, v: &[f32]) -> Result<(), ParamError> {
    if v.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ParamError { field, expected: "all entries finite" })
    }
}

/// Floats in a reduced-model blob of `m` states.
fn blob_count(m: usize) -> usize {
    2 + m * m + 2 * m + 4 * m + 4 * m + 2 * m * 5 + 4
}

/// Rotation `[[cos, -sin], [sin, cos]]` of the unbalance force over one period at `speed_rad_s`, as `[c, s]`.
fn unbalance_rotation(speed_rad_s: f32, period_s: f32) -> [f32; 2] {
    let (s, c) = crate::fmath::sincos(speed_rad_s * period_s);
    if s.is_finite() && c.is_finite() {
        [c, s]
    } else {
        [1.0, 0.0]
    }
}

static ZERO_STATES: [f32; crate::MAX_STATES] = [0.0; crate::MAX_STATES];

/// Observer state: the estimate and the cached unbalance rotation.
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverState<const N: usize> {
    /// The state estimate `x` (scaling as exported).
    pub x: SVector<f32, N>,
    /// The innovation `y - C x_pred` of the last correction, per probe, m.
    pub innovation_m: [f32; 4],
    rot_speed_rad_s: f32,
    rot: [f32; 2],
}

impl<const N: usize> Default for ObserverState<N> {
    fn default() -> Self {
        ObserverState { x: SVector::zeros(), innovation_m: [0.0; 4], rot_speed_rad_s: 0.0, rot: [1.0, 0.0] }
    }
}

impl<const N: usize> ObserverState<N> {
    /// Back to the zero estimate (after a fault or on start-up).
    pub fn reset(&mut self) {
        self.x = SVector::zeros();
    }
}

/// The observer step found a non-finite estimate; the state was reset to zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ObserverDiverged;

/// The estimate projected on what the laws need, in SI (independent of `N`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Estimate {
    pub disc_pos_m: [f32; 2],
    pub disc_vel_m_s: [f32; 2],
    /// Disc acceleration with zero damper force, m/s^2.
    pub disc_acc_m_s2: [f32; 2],
    /// Disc acceleration per unit damper force, row-major, (m/s^2)/N.
    pub disc_acc_per_force: [[f32; 2]; 2],
    pub damper_pos_m: [f32; 2],
    pub damper_vel_m_s: [f32; 2],
}

impl<const N: usize> ReducedModel<N> {
    /// The smallest model: one plant mode pair is not required, but one plant state and the two unbalance states are.
    pub const MIN_STATES: usize = 3;

    /// Builds the model from data of exactly the capacity `N` (see [`Self::from_data_of`]).
    pub fn from_data(d: &ReducedModelData<N>) -> Result<Self, ModelError> {
        Self::from_data_of(d)
    }

    /// Builds the model from data of `M <= N` states, checking that the period is positive, the design speed
    /// finite and every entry finite.
    #[inline(never)]
    #[cold]
    pub fn from_data_of<const M: usize>(d: &ReducedModelData<M>) -> Result<Self, ModelError> {
        check_states::<N>(M)?;
        Self::checked(Self {
            period_s: d.period_s,
            design_speed_rad_s: d.design_speed_rad_s,
            a_d: embed(&d.a_d),
            b_d: embed(&d.b_d),
            c_meas: embed(&d.c_meas),
            l_gain: embed(&d.l_gain),
            disc_pos: embed(&d.disc_pos),
            disc_vel: embed(&d.disc_vel),
            disc_acc: embed(&d.disc_acc),
            disc_acc_per_force: embed(&d.disc_acc_per_force),
            damper_pos: embed(&d.damper_pos),
            damper_vel: embed(&d.damper_vel),
            states: M,
            a_plant: SMatrix::zeros(),
            outputs: SMatrix::zeros(),
        })
    }

    /// Loads a model of any state count from 3 to `N` from a blob (see [`ReducedModelData::to_blob`]) and checks it.
    #[inline(never)]
    #[cold]
    pub fn from_blob(bytes: &[u8]) -> Result<Self, ModelError> {
        let (m, mut f) = blob::decode_dyn(bytes, ReducedModelData::<N>::MAGIC, Self::MIN_STATES..=N, blob_count)?;
        let period_s = f.take_f32();
        let design_speed_rad_s = f.take_f32();
        let a_d = read_rows(&mut f, m, m);
        let b_d = read_rows(&mut f, m, 2);
        let c_meas = read_rows(&mut f, 4, m);
        let l_gain = read_rows(&mut f, m, 4);
        let disc_pos = read_rows(&mut f, 2, m);
        let disc_vel = read_rows(&mut f, 2, m);
        let disc_acc = read_rows(&mut f, 2, m);
        let disc_acc_per_force = read_rows(&mut f, 2, 2);
        let damper_pos = read_rows(&mut f, 2, m);
        let damper_vel = read_rows(&mut f, 2, m);
        Self::checked(Self {
            period_s,
            design_speed_rad_s,
            a_d,
            b_d,
            c_meas,
            l_gain,
            disc_pos,
            disc_vel,
            disc_acc,
            disc_acc_per_force,
            damper_pos,
            damper_vel,
            states: m,
            a_plant: SMatrix::zeros(),
            outputs: SMatrix::zeros(),
        })
    }

    #[inline(never)]
    #[cold]
    fn checked(mut m: Self) -> Result<Self, ModelError> {
        crate::check_positive("period_s", m.period_s)?;
        if !m.design_speed_rad_s.is_finite() {
            return Err(ParamError { field: "design_speed_rad_s", expected: "finite" }.into());
        }
        check_finite("a_d", &m.a_d)?;
        check_finite("b_d", &m.b_d)?;
        check_finite("c_meas", &m.c_meas)?;
        check_finite("l_gain", &m.l_gain)?;
        check_finite("disc_pos", &m.disc_pos)?;
        check_finite("disc_vel", &m.disc_vel)?;
        check_finite("disc_acc", &m.disc_acc)?;
        check_finite("disc_acc_per_force", &m.disc_acc_per_force)?;
        check_finite("damper_pos", &m.damper_pos)?;
        check_finite("damper_vel", &m.damper_vel)?;
        for (k, rows) in [m.disc_pos, m.disc_vel, m.disc_acc, m.damper_pos, m.damper_vel].iter().enumerate() {
            m.outputs.fixed_rows_mut::<2>(2 * k).copy_from(rows);
        }
        m.a_plant = m.a_d;
        let u = m.unbalance_index();
        for i in u..u + 2 {
            for j in u..u + 2 {
                if let Some(v) = m.a_plant.get_mut((i, j)) {
                    *v = 0.0;
                }
            }
        }
        if m.states + 2 <= N {
            // whole columns (padding rows zero in both); nalgebra's `copy_from` linked a 1.5 KB `memmove`
            let n = m.states;
            let dst = m.a_plant.as_mut_slice().get_mut(n * N..(n + 2) * N).unwrap_or_default();
            if dst.len() == m.b_d.len() {
                dst.copy_from_slice(m.b_d.as_slice());
            }
        }
        Ok(m)
    }

    /// Active states (at most `N`).
    pub fn states(&self) -> usize {
        self.states
    }

    /// Index of the unbalance force's x state (`y` follows).
    pub fn unbalance_index(&self) -> usize {
        self.states.saturating_sub(2)
    }

    /// Prediction only (no measurement this period): `x = A_d x + B_d f` with the unbalance block rotated at the
    /// measured speed. A non-finite result resets the estimate to zero.
    pub fn predict(
        &self,
        st: &mut ObserverState<N>,
        force_n: [f32; 2],
        speed_rad_s: f32,
    ) -> Result<(), ObserverDiverged> {
        let x_pred = self.predicted(st, force_n, speed_rad_s);
        Self::accept(st, &x_pred)
    }

    /// One observer period: predicts with the damper force `force_n` applied over the last period and the measured
    /// speed, then corrects with the probe readings `y_m`. A non-finite result resets the estimate to zero.
    pub fn observer_step(
        &self,
        st: &mut ObserverState<N>,
        y_m: [f32; 4],
        force_n: [f32; 2],
        speed_rad_s: f32,
    ) -> Result<(), ObserverDiverged> {
        let mut x = self.predicted(st, force_n, speed_rad_s);
        let n = self.states;
        let y_pred = self.probes_m(&x);
        let mut innovation = y_m;
        for (v, p) in innovation.iter_mut().zip(y_pred) {
            *v -= p;
        }
        gemv_add(&self.l_gain, &innovation, n, x.as_mut_slice());
        st.innovation_m = innovation;
        Self::accept(st, &x)
    }

    // one copy for `predict` and `observer_step` (with the unbalance rotation's sincos inside)
    #[inline(never)]
    fn predicted(&self, st: &mut ObserverState<N>, force_n: [f32; 2], speed_rad_s: f32) -> SVector<f32, N> {
        if speed_rad_s != st.rot_speed_rad_s {
            st.rot = unbalance_rotation(speed_rad_s, self.period_s);
            st.rot_speed_rad_s = speed_rad_s;
        }
        let n = self.states;
        // copied from zeros the optimiser cannot see (word loads and stores), not a zero literal: that becomes a
        // call to clear the vector (45 instructions per period at 16 states, `cargo xtask pil`)
        let zeros = core::hint::black_box(&ZERO_STATES);
        let mut x_pred = SVector::<f32, N>::from_fn(|i, _| zeros.get(i).copied().unwrap_or(0.0));
        if n + 2 <= N {
            // `b_d` is in `a_plant`'s columns n, n+1 (see `checked`). The force goes into the state's zero padding
            // for the product and out again: no copy of the state per period.
            let xs = st.x.as_mut_slice();
            if let Some([fx, fy]) = xs.get_mut(n..n + 2) {
                (*fx, *fy) = (force_n[0], force_n[1]);
            }
            gemv_add(&self.a_plant, xs.get(..n + 2).unwrap_or_default(), n, x_pred.as_mut_slice());
            if let Some(pad) = xs.get_mut(n..n + 2) {
                pad.fill(0.0);
            }
        } else {
            gemv_add(&self.a_plant, st.x.as_slice().get(..n).unwrap_or_default(), n, x_pred.as_mut_slice());
            gemv_add(&self.b_d, &force_n, n, x_pred.as_mut_slice());
        }
        let [c, s] = st.rot;
        let u = self.unbalance_index();
        let fu = |i: usize| st.x.get(i).copied().unwrap_or(0.0);
        let (fu_x, fu_y) = (fu(u), fu(u + 1));
        if let Some(v) = x_pred.get_mut(u) {
            *v += c * fu_x - s * fu_y;
        }
        if let Some(v) = x_pred.get_mut(u + 1) {
            *v += s * fu_x + c * fu_y;
        }
        x_pred
    }

    // Not inlined: one copy for both callers, with `st` in a register (inlined, each store to the firmware's
    // static observer state spelled its absolute address out in two instructions).
    #[inline(never)]
    fn accept(st: &mut ObserverState<N>, x_new: &SVector<f32, N>) -> Result<(), ObserverDiverged> {
        // `v * 0` is +-0 for a finite `v` and NaN for an infinite or NaN one, and a NaN stays NaN through the sum:
        // the sum is 0 exactly when every entry is finite (a multiply-add per entry, no test and branch per entry)
        let nan_if_any = x_new.iter().fold(0.0f32, |acc, &v| acc + v * 0.0);
        if nan_if_any == 0.0 {
            st.x = *x_new;
            Ok(())
        } else {
            st.reset();
            Err(ObserverDiverged)
        }
    }

    /// The SI quantities of the state `x` the laws use.
    pub fn estimate(&self, x: &SVector<f32, N>) -> Estimate {
        let g = self.disc_acc_per_force;
        let [px, py, vx, vy, ax, ay, dpx, dpy, dvx, dvy] =
            few_rows(&self.outputs, x.as_slice().get(..self.states).unwrap_or_default());
        Estimate {
            disc_pos_m: [px, py],
            disc_vel_m_s: [vx, vy],
            disc_acc_m_s2: [ax, ay],
            disc_acc_per_force: [[g.m11, g.m12], [g.m21, g.m22]],
            damper_pos_m: [dpx, dpy],
            damper_vel_m_s: [dvx, dvy],
        }
    }

    /// Predicted probe readings for the state `x`, m.
    pub fn probes_m(&self, x: &SVector<f32, N>) -> [f32; 4] {
        // four rows: the sums in registers (`few_rows`), the same column order as `gemv_add` into zeros
        few_rows(&self.c_meas, x.as_slice().get(..self.states).unwrap_or_default())
    }
}

/// `Ok` when a model of `m` states fits a capacity of `N`.
fn check_states<const N: usize>(m: usize) -> Result<(), ModelError> {
    if (ReducedModel::<N>::MIN_STATES..=N).contains(&m) {
        Ok(())
    } else {
        Err(BlobError::Capacity { min: ReducedModel::<N>::MIN_STATES, max: N, found: m }.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{self, Jeffcott};

    #[test]
    fn from_data_rejects_non_finite_and_bad_period() {
        let j = Jeffcott::default();
        let mut d = j.model_data();
        assert!(ReducedModel::from_data(&d).is_ok());
        d.l_gain[3][1] = f32::NAN;
        assert_eq!(
            ReducedModel::from_data(&d).unwrap_err(),
            ModelError::Param(ParamError { field: "l_gain", expected: "all entries finite" })
        );
        let mut d = j.model_data();
        d.period_s = 0.0;
        assert_eq!(ReducedModel::from_data(&d).unwrap_err().field(), Some("period_s"));
    }

    #[test]
    fn blob_round_trip_and_rejections() {
        let d = Jeffcott::default().model_data();
        let mut buf = [0u8; 1024];
        let n = d.to_blob(&mut buf).unwrap();
        assert_eq!(n, ReducedModelData::<{ testkit::N }>::blob_len());
        let back = ReducedModelData::<{ testkit::N }>::from_blob(&buf[..n]).unwrap();
        assert_eq!(back, d);
        assert!(ReducedModel::<{ testkit::N }>::from_blob(&buf[..n]).is_ok());
        // every single bit flip is caught (CRC or header)
        for byte in 0..n {
            for bit in 0..8 {
                let mut b = buf;
                b[byte] ^= 1 << bit;
                assert!(ReducedModelData::<{ testkit::N }>::from_blob(&b[..n]).is_err(), "flip {byte}.{bit}");
            }
        }
        for cut in 0..n {
            assert!(ReducedModelData::<{ testkit::N }>::from_blob(&buf[..cut]).is_err());
        }
        assert_eq!(
            ReducedModelData::<7>::from_blob(&buf[..n]).unwrap_err(),
            BlobError::Dimension { expected: 7, found: testkit::N }
        );
        assert_eq!(d.to_blob(&mut buf[..10]).unwrap_err(), BlobError::BufferTooSmall { needed: n });
        // a blob of the right layout but holding NaN is refused by from_data, naming the field
        let mut bad = d.clone();
        bad.disc_acc[1][0] = f32::INFINITY;
        let n = bad.to_blob(&mut buf).unwrap();
        assert_eq!(ReducedModel::<{ testkit::N }>::from_blob(&buf[..n]).unwrap_err().field(), Some("disc_acc"));
    }

    #[test]
    fn blob_bytes_equal_postcard_encoding_of_the_same_tuple() {
        // for a small N where serde has array impls, the hand-written blob is postcard's own encoding
        let d = Jeffcott::default().model_data();
        let mut ours = [0u8; 1024];
        let n = d.to_blob(&mut ours).unwrap();
        let tuple = (
            (*b"MRRM", blob::FORMAT, testkit::N as u16),
            (d.period_s, d.design_speed_rad_s, d.a_d, d.b_d, d.c_meas, d.l_gain),
            (d.disc_pos, d.disc_vel, d.disc_acc, d.disc_acc_per_force, d.damper_pos, d.damper_vel),
        );
        let mut theirs = [0u8; 1024];
        let m = postcard::to_slice_crc32(&tuple, &mut theirs, crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).digest())
            .unwrap()
            .len();
        assert_eq!(&ours[..n], &theirs[..m]);
    }

    #[test]
    fn observer_converges_on_the_jeffcott_rotor() {
        let j = Jeffcott::default();
        let model = ReducedModel::from_data(&j.model_data()).unwrap();
        let mut plant = j.plant();
        let mut st = ObserverState::default();
        let mu = 0.2f32;
        let steps = (0.5 / j.period_s) as usize;
        let mut f_prev = [0.0f32; 2];
        let (mut err_early, mut err_late, mut amp) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..steps {
            model.observer_step(&mut st, plant.probes_m(), f_prev, j.speed_rad_s).unwrap();
            let e = model.estimate(&st.x);
            let (p, v) = (plant.pos_m(), plant.vel_m_s());
            let err_pos = (e.disc_pos_m[0] as f64 - p[0]).abs().max((e.disc_pos_m[1] as f64 - p[1]).abs());
            let err_vel = (e.disc_vel_m_s[0] as f64 - v[0]).abs().max((e.disc_vel_m_s[1] as f64 - v[1]).abs());
            let err_unb = (st.x[4] as f64 - plant.x[4]).abs().max((st.x[5] as f64 - plant.x[5]).abs());
            if k == 10 {
                err_early = err_unb;
            }
            if k > steps * 3 / 4 {
                amp = amp.max(plant.radius_m());
                err_late = err_late.max(err_pos / 1e-4).max(err_vel / 1e-2).max(err_unb / 1.0);
            }
            // model input: the film force in excess of the c0 damping already in a_d
            let film = plant.damper_force_n(mu);
            let c0 = j.film_c0_ns_m();
            f_prev = [film[0] + (c0 * v[0]) as f32, film[1] + (c0 * v[1]) as f32];
            plant.step(film);
        }
        assert!(amp > 5e-5, "orbit {amp}");
        // relative to orbit scale (1e-4 m, 1e-2 m/s, 1 N): under 0.1 %, and far better than at the start
        assert!(err_late < 1e-3, "late estimate error {err_late}");
        assert!(err_early > 0.1, "the test must start from a wrong estimate ({err_early})");
    }

    #[test]
    fn a_blob_of_fewer_states_loads_into_a_larger_capacity() {
        let d = Jeffcott::default().model_data();
        let mut buf = [0u8; 1024];
        let n = d.to_blob(&mut buf).unwrap();
        let exact = ReducedModel::<{ testkit::N }>::from_blob(&buf[..n]).unwrap();
        let big = ReducedModel::<16>::from_blob(&buf[..n]).unwrap();
        assert_eq!((exact.states(), big.states()), (testkit::N, testkit::N));
        assert_eq!(big.unbalance_index(), testkit::N - 2);
        assert_eq!(ReducedModel::<16>::from_data_of(&d).unwrap(), big);
        let (mut a, mut b) = (ObserverState::default(), ObserverState::<16>::default());
        for k in 0..200 {
            let y = [1e-5 * (k as f32 * 0.1).sin(), 2e-6, -3e-6, 1e-6];
            exact.observer_step(&mut a, y, [0.1, -0.2], 100.0).unwrap();
            big.observer_step(&mut b, y, [0.1, -0.2], 100.0).unwrap();
            assert_eq!(a.x.as_slice(), &b.x.as_slice()[..testkit::N]);
            assert!(b.x.as_slice()[testkit::N..].iter().all(|v| *v == 0.0), "padding stays zero");
            assert_eq!(exact.estimate(&a.x), big.estimate(&b.x));
        }
        assert_eq!(
            ReducedModel::<4>::from_blob(&buf[..n]).unwrap_err(),
            ModelError::Blob(BlobError::Capacity { min: 3, max: 4, found: testkit::N })
        );
    }

    #[test]
    fn four_column_kernel_is_bit_identical_to_one_column_axpy() {
        // pseudo-random values over several decades, every column count 0..=9 and row count 1..=stride
        let mut seed = 0x1234_5678u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            ((seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5) * [1e-6, 1.0, 1e4][(seed % 3) as usize]
        };
        let stride = 7;
        for cols in 0..=9 {
            let m: std::vec::Vec<f32> = (0..stride * 9).map(|_| rnd()).collect();
            let x: std::vec::Vec<f32> = (0..cols).map(|_| rnd()).collect();
            for rows in 1..=stride {
                let y0: std::vec::Vec<f32> = (0..stride).map(|_| rnd()).collect();
                let mut naive = y0.clone();
                for (j, &xj) in x.iter().enumerate() {
                    for i in 0..rows {
                        naive[i] += m[j * stride + i] * xj;
                    }
                }
                let mut fast = y0.clone();
                axpy_columns(&m, stride, &x, rows, &mut fast);
                assert_eq!(
                    fast.iter().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>(),
                    naive.iter().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>(),
                    "cols {cols} rows {rows}"
                );
            }
        }
    }

    #[test]
    fn unbalance_rotation_follows_measured_speed() {
        let j = Jeffcott::default();
        let model = ReducedModel::from_data(&j.model_data()).unwrap();
        let mut st = ObserverState::<{ testkit::N }>::default();
        st.x[testkit::N - 2] = 1.0;
        // zero gain: pure prediction of the disturbance states
        let mut m = model.clone();
        m.l_gain = SMatrix::zeros();
        let speed = 2.0 * j.speed_rad_s;
        let steps = 1000;
        for _ in 0..steps {
            m.observer_step(&mut st, [0.0; 4], [0.0; 2], speed).unwrap();
        }
        let angle = speed as f64 * j.period_s as f64 * steps as f64;
        let (fx, fy) = (st.x[testkit::N - 2] as f64, st.x[testkit::N - 1] as f64);
        assert!((fx - angle.cos()).abs() < 1e-3 && (fy - angle.sin()).abs() < 1e-3, "{fx} {fy} vs {angle}");
    }

    #[test]
    fn non_finite_measurement_resets_instead_of_poisoning() {
        let j = Jeffcott::default();
        let model = ReducedModel::from_data(&j.model_data()).unwrap();
        let mut st = ObserverState::default();
        st.x[0] = 1e-4;
        assert_eq!(model.observer_step(&mut st, [f32::NAN, 0.0, 0.0, 0.0], [0.0; 2], 100.0), Err(ObserverDiverged));
        assert!(st.x.iter().all(|v| *v == 0.0));
    }
}
