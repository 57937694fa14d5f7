//! Implicit time integration of the full FE rotor with its local nonlinear forces: the [`Plant`].
//!
//! Scheme: Newmark average acceleration (beta = 1/4, gamma = 1/2), unconditionally stable and, for a linear
//! undamped system (gyroscopic terms included, they do no work), exactly energy-conserving. With
//! `a0 = 4/dt^2`, `a1 = 2/dt`, `a2 = 4/dt` and `D = C + Omega G`, a step solves
//!
//! `K_eff u1 = M (a0 u0 + a2 v0 + acc0) + D (a1 u0 + v0) + f_ext(t1) + f_nl(u1, v1)`,  `K_eff = K + a0 M + a1 D`,
//! then `v1 = a1 (u1 - u0) - v0`, `acc1 = a0 (u1 - u0) - a2 v0 - acc0`. Subtracting `K_eff u0` and using the equation
//! of motion at t0 (`M acc0 = F0 - D v0 - K u0`, which `acc0` satisfies: the previous step solved it, or
//! [`Plant::set_state`] made it so) gives the same step in increment form,
//!
//! `K_eff (u1 - u0) = F0 + F1 - 2 K u0 + a2 M v0`,  `F = f_ext + f_nl` (F0 known from the previous step),
//!
//! which is what is computed: one pass over two in-plane matrices ([`InPlanePair`]) instead of two band products,
//! no `acc0` in the right-hand side, and `u1 - u0` directly (no cancellation of `a0 M u0` against `K_eff u0`).
//!
//! `K_eff` is factorised once per (step, speed) ([`BandLu`], no pivoting: its symmetric part is positive definite).
//! The nonlinear forces (cubic foundation at the bearing nodes, MRSFD at the damper node) act on a few translational
//! DOFs only, so `u1 - u0 = d + Z f` with `d` the linear increment (the solve with `f_nl(u1)` left out) and `Z` the
//! columns `z_j = K_eff^-1 e_j` of those DOFs, precomputed at factorisation; at those DOFs `u1 = b + S f` with `b`
//! the linear predictor and `S` the block of `Z` there. One banded solve gives `d` (and `b`); once the forces are
//! known, `Z f` is a few vector multiply-adds folded into the Newmark update, no second solve. (The rows of
//! `K_eff^-1` at the local DOFs would give `b` without the solve, but then the whole increment needs the solve
//! after the forces are known: the same solve plus one dot product over all DOFs per local DOF; that order cost
//! ~2 000 instructions per step more, callgrind of `rotor/examples/plant_steps.rs`.) The forces are then
//! found by Newton's method on those few DOFs alone: `x = b + S f(x, v(x))`, `S` the influence block,
//! `v(x) = a1 (x - u0) - v0`. The Newton matrix uses the exact velocity Jacobian of the damper (the dominant term,
//! scaled by `a1`), the exact foundation stiffness and the damper's position derivative
//! ([`crate::sfd::pi_film_position_jacobian`], smaller by a factor of order `dt * omega`). Without that last term
//! the iteration converged linearly, with a ratio ~1e-5 to 1e-4 that grew with the viscosity, and a step took three
//! force evaluations at high viscosity; with it, two (the start and one correction). A step therefore costs one
//! pass of node-block products (`-2 K u0 + a2 M v0`), one banded solve and the Newmark update with the forces'
//! influence, with no allocation.
//!
//! Speed: constant or any piecewise-linear profile (run-up, run-down). The spin angle is the exact integral of the
//! profile; the unbalance includes the tangential inertia term `m r Omega'`. The gyroscopic matrix enters through
//! `K_eff`, so it is evaluated at the speed of the last factorisation, and the matrix is refactorised when the speed
//! has moved by more than [`PlantOptions::refactor_tol_rad_s`] (default 0.1 rad/s, about 1 rpm: with the rotor's
//! 0.3 % gyroscopic frequency split at 1000 rpm this perturbs frequencies by ~3e-6 relative); on the first step after
//! a refactorisation the increment form gains `(Omega - Omega0) G v0`, `Omega0` the speed the equation at t0 was
//! solved with. A factorisation (with the columns `z_j` from solves of unit vectors) costs about 25 constant-speed steps
//! (~85 us, `cargo bench -p host-sim --bench plant`), so a 200 rpm/s run-up, refactorised every ~50 steps, runs at
//! about 1.5 times the cost of a constant-speed step. The viscosity is an input of every step.

use crate::analysis::unbalance::{solve_steady, unbalance_force};
use crate::band::{madd, BandError, BandMatrix, InPlanePair};
use crate::band_lu::{BandLu, BandLuError};
use crate::fe::FeModel;
use crate::forces::{xy_dofs, RotorForces};
use crate::sfd::{PiFilmEval, SfdError};
use crate::spec::{rpm_to_rad_s, RotorSpec, SpecError};
use nalgebra::{Complex, DVector};

/// Why a plant could not be built or a step could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// An input argument out of range.
    #[error("invalid `{field}` = {value}: expected {expected}")]
    Input { field: &'static str, value: f64, expected: &'static str },
    #[error("effective matrix: {0}")]
    Factor(#[from] BandLuError),
    #[error("band matrix: {0}")]
    Band(#[from] BandError),
    /// The damper force could not be evaluated (journal reached the clearance, non-finite state).
    #[error("damper at t = {t_s} s: {source}")]
    Damper { t_s: f64, source: SfdError },
    /// The local Newton iteration on the nonlinear DOFs did not converge.
    #[error(
        "nonlinear forces did not converge at t = {t_s} s after {iterations} iterations (residual {residual_m:e} m)"
    )]
    NoConvergence { t_s: f64, iterations: usize, residual_m: f64 },
    /// The linear steady state could not be solved (singular dynamic stiffness, e.g. an undamped resonance).
    #[error("linear steady state at {speed_rad_s} rad/s: singular dynamic stiffness")]
    SteadyState { speed_rad_s: f64 },
}

fn input(field: &'static str, value: f64, ok: bool, expected: &'static str) -> Result<(), PlantError> {
    if ok {
        Ok(())
    } else {
        Err(PlantError::Input { field, value, expected })
    }
}

/// Shaft speed as a function of time: piecewise linear through `(t_s, speed_rad_s)` points, constant outside them.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedProfile {
    points: Vec<(f64, f64)>,
    /// `int_0^{t_k} Omega dt` at each point.
    cum_rad: Vec<f64>,
}

impl SpeedProfile {
    /// Piecewise-linear profile; times strictly increasing, speeds finite and `>= 0`.
    pub fn piecewise_linear_rad_s(points: Vec<(f64, f64)>) -> Result<Self, PlantError> {
        input("speed profile points", points.len() as f64, !points.is_empty(), "at least one (t_s, speed) point")?;
        for (k, &(t, w)) in points.iter().enumerate() {
            input("speed profile time", t, t.is_finite() && t >= 0.0, "a finite time >= 0 s")?;
            input("speed profile speed", w, w.is_finite() && w >= 0.0, "a finite speed >= 0 rad/s")?;
            if k > 0 {
                input("speed profile time", t, t > points[k - 1].0, "strictly increasing times")?;
            }
        }
        let mut cum_rad = Vec::with_capacity(points.len());
        cum_rad.push(points[0].0 * points[0].1);
        for k in 1..points.len() {
            let ((t0, w0), (t1, w1)) = (points[k - 1], points[k]);
            cum_rad.push(cum_rad[k - 1] + 0.5 * (w0 + w1) * (t1 - t0));
        }
        Ok(SpeedProfile { points, cum_rad })
    }

    pub fn constant_rad_s(speed_rad_s: f64) -> Result<Self, PlantError> {
        Self::piecewise_linear_rad_s(vec![(0.0, speed_rad_s)])
    }

    pub fn constant_rpm(speed_rpm: f64) -> Result<Self, PlantError> {
        Self::constant_rad_s(rpm_to_rad_s(speed_rpm))
    }

    /// Linear run-up (or run-down) from `from_rpm` at t = 0 to `to_rpm` at `duration_s`, constant afterwards.
    pub fn ramp_rpm(from_rpm: f64, to_rpm: f64, duration_s: f64) -> Result<Self, PlantError> {
        input("ramp duration_s", duration_s, duration_s.is_finite() && duration_s > 0.0, "a duration > 0 s")?;
        Self::piecewise_linear_rad_s(vec![(0.0, rpm_to_rad_s(from_rpm)), (duration_s, rpm_to_rad_s(to_rpm))])
    }

    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// Index of the segment `[t_k, t_k+1)` holding `t`, or `None` outside the points.
    fn segment(&self, t: f64) -> Option<usize> {
        let k = self.points.partition_point(|p| p.0 <= t);
        (k > 0 && k < self.points.len()).then(|| k - 1)
    }

    pub fn speed_rad_s(&self, t_s: f64) -> f64 {
        match self.segment(t_s) {
            Some(k) => {
                let ((t0, w0), (t1, w1)) = (self.points[k], self.points[k + 1]);
                w0 + (w1 - w0) * (t_s - t0) / (t1 - t0)
            }
            None if t_s < self.points[0].0 => self.points[0].1,
            None => self.points[self.points.len() - 1].1,
        }
    }

    /// `dOmega/dt` (right derivative at the points).
    pub fn accel_rad_s2(&self, t_s: f64) -> f64 {
        self.segment(t_s).map_or(0.0, |k| {
            let ((t0, w0), (t1, w1)) = (self.points[k], self.points[k + 1]);
            (w1 - w0) / (t1 - t0)
        })
    }

    /// Spin angle `int_0^t Omega dt` (exact for the piecewise-linear profile).
    pub fn angle_rad(&self, t_s: f64) -> f64 {
        let (t_first, w_first) = self.points[0];
        if t_s <= t_first {
            return w_first * t_s;
        }
        match self.segment(t_s) {
            Some(k) => {
                let (t0, w0) = self.points[k];
                let dt = t_s - t0;
                self.cum_rad[k] + dt * (w0 + 0.5 * self.accel_rad_s2(t_s) * dt)
            }
            None => {
                let last = self.points.len() - 1;
                self.cum_rad[last] + self.points[last].1 * (t_s - self.points[last].0)
            }
        }
    }
}

/// How the MRSFD enters the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DamperMode {
    /// The nonlinear short-bearing pi-film force (the model).
    PiFilm,
    /// Its small-motion linearisation `-pi mu R l^3 / (2 c^3) v` (for checks against linear analyses).
    Linearised,
    /// No damper force (journal free).
    Off,
}

/// Numerical and modelling switches of a [`Plant`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOptions {
    pub damper: DamperMode,
    /// Cubic foundation springs on (the linear bearings are always in K).
    pub foundation: bool,
    /// Unbalance force on.
    pub unbalance: bool,
    /// Refactorise `K_eff` when the speed moved by more than this since the last factorisation (rad/s).
    pub refactor_tol_rad_s: f64,
    /// Newton stops when the local residual is below this fraction of the local displacement scale.
    pub newton_rtol: f64,
    pub max_newton_iterations: usize,
}

impl Default for PlantOptions {
    fn default() -> Self {
        PlantOptions {
            damper: DamperMode::PiFilm,
            foundation: true,
            unbalance: true,
            refactor_tol_rad_s: 0.1,
            newton_rtol: 1e-12,
            max_newton_iterations: 50,
        }
    }
}

/// The factorised effective matrix of one (step, speed) pair, with the influence block of the nonlinear DOFs.
#[derive(Debug, Clone)]
struct Factorised {
    dt_s: f64,
    omega_rad_s: f64,
    a0: f64,
    a1: f64,
    a2: f64,
    /// `-2 K` and `a2 M` of the step's right-hand side.
    rhs_op: InPlanePair,
    lu: BandLu,
    /// Column-major `n x nl`: `z[j * n + i] = (K_eff^-1 e_{loc_j})_i`, the displacement increment per unit force at
    /// each local DOF.
    z: Vec<f64>,
    /// `nl x nl` block of `z` at the local DOFs, row-major: `s[a * nl + b] = z[b * n + loc_a]`.
    s: Vec<f64>,
}

/// Scratch of the local Newton iteration (sized once): the heap storage behind [`Work`] for any number of local
/// DOFs.
#[derive(Debug, Clone)]
struct LocalScratch {
    b: Vec<f64>,
    u0: Vec<f64>,
    v0: Vec<f64>,
    x: Vec<f64>,
    x_prev: Vec<f64>,
    v: Vec<f64>,
    f: Vec<f64>,
    jf: Vec<f64>,
    r: Vec<f64>,
    jn: Vec<f64>,
}

impl LocalScratch {
    fn new(nl: usize) -> Self {
        let z = vec![0.0; nl];
        LocalScratch {
            b: z.clone(),
            u0: z.clone(),
            v0: z.clone(),
            x: z.clone(),
            x_prev: z.clone(),
            v: z.clone(),
            f: z.clone(),
            jf: vec![0.0; nl * nl],
            r: z,
            jn: vec![0.0; nl * nl],
        }
    }

    fn work<'a>(&'a mut self, s: &'a [f64]) -> Work<'a> {
        Work {
            b: &self.b,
            s,
            u0: &self.u0,
            v0: &self.v0,
            x: &mut self.x,
            x_prev: &mut self.x_prev,
            v: &mut self.v,
            f: &mut self.f,
            r: &mut self.r,
            jf: &mut self.jf,
            jn: &mut self.jn,
        }
    }
}

/// The local Newton iteration's inputs and working storage, borrowed: vectors of the `nl` local DOFs, matrices
/// row-major `nl x nl`. `b` is the linear prediction, `s` the influence block, `u0`, `v0` the local state at the
/// start of the step. Borrowed from fixed-size arrays ([`FixedWork`]) for the common sizes, the lengths are
/// constants once the iteration is inlined, so its short loops unroll and lose their index checks; borrowed from
/// [`LocalScratch`] for any other size. Either way it is the same code, so the same operations in the same order.
struct Work<'a> {
    b: &'a [f64],
    s: &'a [f64],
    u0: &'a [f64],
    v0: &'a [f64],
    x: &'a mut [f64],
    x_prev: &'a mut [f64],
    v: &'a mut [f64],
    f: &'a mut [f64],
    r: &'a mut [f64],
    jf: &'a mut [f64],
    jn: &'a mut [f64],
}

/// Stack storage of [`Work`] for `N` local DOFs.
struct FixedWork<const N: usize> {
    b: [f64; N],
    s: [[f64; N]; N],
    u0: [f64; N],
    v0: [f64; N],
    x: [f64; N],
    x_prev: [f64; N],
    v: [f64; N],
    f: [f64; N],
    r: [f64; N],
    jf: [[f64; N]; N],
    jn: [[f64; N]; N],
}

impl<const N: usize> FixedWork<N> {
    const ZERO: Self = FixedWork {
        b: [0.0; N],
        s: [[0.0; N]; N],
        u0: [0.0; N],
        v0: [0.0; N],
        x: [0.0; N],
        x_prev: [0.0; N],
        v: [0.0; N],
        f: [0.0; N],
        r: [0.0; N],
        jf: [[0.0; N]; N],
        jn: [[0.0; N]; N],
    };

    /// Takes the step's inputs from the heap scratch (`b`, `u0`, `v0`) and the factorisation (`s`). Filled where
    /// it lies: a storage filled and then returned was copied out whole (a `memcpy` call of the struct per step).
    #[inline(always)]
    fn fill(&mut self, sc: &LocalScratch, s: &[f64]) {
        self.b.copy_from_slice(&sc.b);
        self.u0.copy_from_slice(&sc.u0);
        self.v0.copy_from_slice(&sc.v0);
        self.s.as_flattened_mut().copy_from_slice(s);
    }

    #[inline(always)]
    fn work(&mut self) -> Work<'_> {
        Work {
            b: &self.b,
            s: self.s.as_flattened(),
            u0: &self.u0,
            v0: &self.v0,
            x: &mut self.x,
            x_prev: &mut self.x_prev,
            v: &mut self.v,
            f: &mut self.f,
            r: &mut self.r,
            jf: self.jf.as_flattened_mut(),
            jn: self.jn.as_flattened_mut(),
        }
    }
}

/// Solve the small dense system `a x = rhs` in place (row-major `a`, partial pivoting); `false` if singular or not
/// finite. The sizes of one or two foundations with the damper get a fixed-size copy, whose loops the compiler
/// unrolls and whose indices it need not check; every size runs the same operations in the same order.
#[inline(always)]
fn small_solve(a: &mut [f64], rhs: &mut [f64]) -> bool {
    match rhs.len() {
        2 => small_solve_fixed::<2>(a, rhs),
        4 => small_solve_fixed::<4>(a, rhs),
        6 => small_solve_fixed::<6>(a, rhs),
        8 => small_solve_fixed::<8>(a, rhs),
        _ => small_solve_any(a, rhs),
    }
}

/// Row of the largest `|a[i][k]|` over `i >= k` (the partial pivot) from column `k` below the diagonal; `None` if
/// an entry is not finite or all are zero. The first of equal magnitudes wins.
#[inline(always)]
fn pivot(k: usize, column: impl Iterator<Item = f64>) -> Option<usize> {
    let (mut p, mut best) = (k, 0.0);
    for (i, v) in (k..).zip(column) {
        let v = v.abs();
        if !v.is_finite() {
            return None;
        }
        if v > best {
            (p, best) = (i, v);
        }
    }
    (best != 0.0).then_some(p)
}

#[inline(always)]
fn small_solve_fixed<const N: usize>(a_flat: &mut [f64], rhs_flat: &mut [f64]) -> bool {
    if a_flat.len() != N * N || rhs_flat.len() != N {
        return false;
    }
    let mut a = [[0.0; N]; N];
    for (row, src) in a.iter_mut().zip(a_flat.chunks_exact(N)) {
        row.copy_from_slice(src);
    }
    let mut rhs = [0.0; N];
    rhs.copy_from_slice(rhs_flat);
    for k in 0..N {
        let Some(p) = pivot(k, a[k..].iter().map(|row| row[k])) else {
            return false;
        };
        if p != k {
            a.swap(k, p);
            rhs.swap(k, p);
        }
        let (prow, rk) = (a[k], rhs[k]);
        for i in k + 1..N {
            let l = a[i][k] / prow[k];
            if l != 0.0 {
                for j in k..N {
                    a[i][j] -= l * prow[j];
                }
                rhs[i] -= l * rk;
            }
        }
    }
    for k in (0..N).rev() {
        let s: f64 = (k + 1..N).map(|j| a[k][j] * rhs[j]).sum();
        rhs[k] = (rhs[k] - s) / a[k][k];
    }
    rhs_flat.copy_from_slice(&rhs);
    true
}

#[inline(always)]
fn small_solve_any(a: &mut [f64], rhs: &mut [f64]) -> bool {
    let n = rhs.len();
    if a.len() != n * n {
        return false;
    }
    for k in 0..n {
        let Some(p) = pivot(k, (k..n).map(|i| a[i * n + k])) else {
            return false;
        };
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            rhs.swap(k, p);
        }
        let (head, tail) = a.split_at_mut((k + 1) * n);
        let prow = &head[k * n + k..];
        let (rk, rest) = rhs[k..].split_first_mut().expect("k < n");
        for (row, ri) in tail.chunks_exact_mut(n).zip(rest.iter_mut()) {
            let l = row[k] / prow[0];
            if l != 0.0 {
                for (x, &pv) in row[k..].iter_mut().zip(prow) {
                    *x -= l * pv;
                }
                *ri -= l * *rk;
            }
        }
    }
    for k in (0..n).rev() {
        let row = &a[k * n..(k + 1) * n];
        let s: f64 = row[k + 1..].iter().zip(&rhs[k + 1..]).map(|(p, q)| p * q).sum();
        rhs[k] = (rhs[k] - s) / row[k];
    }
    true
}

/// The end of a step: the increment `du = d + Z f` (the linear increment `d`, the columns `Z` of the local DOFs and
/// their converged forces `f`), then Newmark's displacement, velocity and acceleration from it.
struct NewmarkStep<'a> {
    /// `[a0, a1, a2]` of [`Factorised`].
    coef: [f64; 3],
    /// Column-major `n x nl`, [`Factorised::z`].
    z: &'a [f64],
    f: &'a [f64],
}

impl NewmarkStep<'_> {
    /// For `N` local DOFs: one pass, the `N` columns' multiply-adds per DOF in registers (compiled per `N`, so the
    /// pass vectorises across DOFs; the state vectors are separate arguments, not an array of them, so that the
    /// compiler knows they do not overlap).
    #[inline(always)]
    fn apply<const FMA: bool, const N: usize>(&self, d: &[f64], u: &mut [f64], v: &mut [f64], a: &mut [f64]) {
        let n = d.len();
        let (Some(z), Some(f), true) =
            (self.z.get(..N * n), self.f.get(..N), u.len() == n && v.len() == n && a.len() == n)
        else {
            return;
        };
        let cols: [&[f64]; N] = core::array::from_fn(|j| &z[j * n..(j + 1) * n]);
        let fs: [f64; N] = core::array::from_fn(|j| f[j]);
        for i in 0..n {
            let mut du = d[i];
            for j in 0..N {
                du = madd::<FMA>(cols[j][i], fs[j], du);
            }
            newmark_dof(self.coef, du, &mut u[i], &mut v[i], &mut a[i]);
        }
    }

    /// Any number of local DOFs: the columns added into `d` one after the other, then the update.
    #[inline(always)]
    fn apply_any<const FMA: bool>(&self, d: &mut [f64], u: &mut [f64], v: &mut [f64], a: &mut [f64]) {
        for (col, &fj) in self.z.chunks_exact(d.len().max(1)).zip(self.f) {
            for (di, &zi) in d.iter_mut().zip(col) {
                *di = madd::<FMA>(zi, fj, *di);
            }
        }
        for (((ui, vi), ai), &du) in u.iter_mut().zip(v.iter_mut()).zip(a.iter_mut()).zip(d.iter()) {
            newmark_dof(self.coef, du, ui, vi, ai);
        }
    }
}

/// Newmark's update of one DOF from its increment `du`.
#[inline(always)]
fn newmark_dof([a0, a1, a2]: [f64; 3], du: f64, u: &mut f64, v: &mut f64, a: &mut f64) {
    let v0 = *v;
    *u += du;
    *v = a1 * du - v0;
    *a = a0 * du - a2 * v0 - *a;
}

/// The full nonlinear rotor plant, advanced step by step (by a CLI run or a software-in-the-loop controller).
#[derive(Debug, Clone)]
pub struct Plant {
    model: FeModel,
    forces: RotorForces,
    opts: PlantOptions,
    profile: SpeedProfile,
    n: usize,
    /// Global DOFs touched by the nonlinear forces (deduplicated).
    loc: Vec<usize>,
    /// Local indices `[x, y]` of each foundation.
    found_loc: Vec<[usize; 2]>,
    /// Local indices `[x, y]` of the damper journal (when the damper is on).
    damper_loc: Option<[usize; 2]>,
    /// Where the local force Jacobian can be nonzero (`(row, column)`, ascending, no repeats): the foundations'
    /// diagonals and the damper's 2x2 block.
    jf_pattern: Vec<(usize, usize)>,
    disc_dofs: [usize; 2],
    damper_dofs: [usize; 2],
    unb_dofs: [usize; 2],
    t_s: f64,
    steps: u64,
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Converged local forces at the current state.
    f_loc: Vec<f64>,
    /// Local forces one step earlier (equal to `f_loc` after [`Self::set_state`]), for the Newton predictor.
    f_loc_prev: Vec<f64>,
    sfd_force_n: [f64; 2],
    newton_iterations: usize,
    factorisations: u64,
    fact: Option<Box<Factorised>>,
    m_lu: BandLu,
    /// Unbalance force at the current time.
    unb_force_n: [f64; 2],
    /// Speed of the gyroscopic matrix the current acceleration is consistent with (see [`Self::step_with`]).
    eq_omega_rad_s: f64,
    rhs: Vec<f64>,
    /// Boxed, like the factorisation, so that lending it out for a step moves a pointer, not the struct.
    scratch: Option<Box<LocalScratch>>,
}

/// The effective matrix `K_eff = K + a0 M + a1 (C + Omega G)`, `a0 = 4 / dt^2`, `a1 = 2 / dt`, of the
/// average-acceleration Newmark step of `model` at shaft speed `omega_rad_s`: the matrix the plant factorises.
pub fn newmark_effective_matrix(model: &FeModel, dt_s: f64, omega_rad_s: f64) -> Result<BandMatrix, PlantError> {
    let (a0, a1) = (4.0 / (dt_s * dt_s), 2.0 / dt_s);
    let mut d = model.c.clone();
    d.axpy(omega_rad_s, &model.g)?;
    let mut keff = model.k.clone();
    keff.axpy(a0, &model.m)?;
    keff.axpy(a1, &d)?;
    Ok(keff)
}

impl Plant {
    /// The plant of a spec with the default options, at rest at t = 0.
    pub fn new(spec: &RotorSpec, profile: SpeedProfile) -> Result<Self, PlantError> {
        Self::with_options(spec, profile, PlantOptions::default())
    }

    pub fn with_options(spec: &RotorSpec, profile: SpeedProfile, opts: PlantOptions) -> Result<Self, PlantError> {
        let model = FeModel::assemble(spec)?;
        let forces = RotorForces::from_spec(spec)?;
        Self::from_model(model, forces, spec.disc_probe_node(), profile, opts)
    }

    /// Plant of an assembled model and force set (for modified models, e.g. with the bearing damping removed).
    pub fn from_model(
        model: FeModel,
        forces: RotorForces,
        disc_node: usize,
        profile: SpeedProfile,
        opts: PlantOptions,
    ) -> Result<Self, PlantError> {
        let n = model.ndof;
        let node_ok = |node: usize| (1..=model.n_nodes).contains(&node);
        input("disc node", disc_node as f64, node_ok(disc_node), "a node of the model")?;
        input("unbalance node", forces.unbalance.node as f64, node_ok(forces.unbalance.node), "a node of the model")?;
        input(
            "refactor_tol_rad_s",
            opts.refactor_tol_rad_s,
            opts.refactor_tol_rad_s.is_finite() && opts.refactor_tol_rad_s >= 0.0,
            "a finite tolerance >= 0 rad/s",
        )?;
        input(
            "newton_rtol",
            opts.newton_rtol,
            opts.newton_rtol.is_finite() && opts.newton_rtol > 0.0,
            "a tolerance > 0",
        )?;
        let mut loc: Vec<usize> = Vec::new();
        let mut local = |g: usize| match loc.iter().position(|&q| q == g) {
            Some(p) => p,
            None => {
                loc.push(g);
                loc.len() - 1
            }
        };
        let mut found_loc = Vec::new();
        if opts.foundation {
            for f in &forces.foundations {
                input("foundation node", f.node as f64, node_ok(f.node), "a node of the model")?;
                let [ix, iy] = xy_dofs(f.node);
                found_loc.push([local(ix), local(iy)]);
            }
        }
        let damper_dofs = match &forces.damper {
            Some(d) => {
                input("damper node", d.node as f64, node_ok(d.node), "a node of the model")?;
                xy_dofs(d.node)
            }
            None => xy_dofs(disc_node),
        };
        let damper_loc = match (&forces.damper, opts.damper) {
            (Some(_), DamperMode::PiFilm | DamperMode::Linearised) => {
                Some([local(damper_dofs[0]), local(damper_dofs[1])])
            }
            _ => None,
        };
        let nl = loc.len();
        let mut jf_pattern: Vec<(usize, usize)> = found_loc.iter().flat_map(|&[ix, iy]| [(ix, ix), (iy, iy)]).collect();
        if let Some([jx, jy]) = damper_loc {
            jf_pattern.extend([(jx, jx), (jx, jy), (jy, jx), (jy, jy)]);
        }
        jf_pattern.sort_unstable();
        jf_pattern.dedup();
        let m_lu = BandLu::factor(&model.m)?;
        let unb_dofs = xy_dofs(forces.unbalance.node);
        let mut plant = Plant {
            n,
            loc,
            found_loc,
            damper_loc,
            jf_pattern,
            disc_dofs: xy_dofs(disc_node),
            damper_dofs,
            unb_dofs,
            t_s: 0.0,
            steps: 0,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            f_loc: vec![0.0; nl],
            f_loc_prev: vec![0.0; nl],
            sfd_force_n: [0.0; 2],
            newton_iterations: 0,
            factorisations: 0,
            fact: None,
            m_lu,
            unb_force_n: [0.0; 2],
            eq_omega_rad_s: 0.0,
            rhs: vec![0.0; n],
            scratch: Some(Box::new(LocalScratch::new(nl))),
            model,
            forces,
            opts,
            profile,
        };
        plant.set_state(&vec![0.0; n], &vec![0.0; n], 0.0)?;
        Ok(plant)
    }

    /// Local nonlinear forces `f` at local displacements `x` with local velocities `v`, and `jf = df/dx` given
    /// `dv/dx = dvdx` (quasi-Newton: the damper's position derivative is omitted, see the module doc).
    /// `x`, `v`, `f` are `nl` long, `jf` is row-major `nl x nl`. Returns the pi-film evaluation (when the damper
    /// is on and nonlinear), for [`Self::add_damper_position_jacobian`].
    #[inline(always)]
    fn local_forces(
        &self,
        mu_pa_s: f64,
        dvdx: f64,
        x: &[f64],
        v: &[f64],
        f_out: &mut [f64],
        jf: &mut [f64],
    ) -> Result<Option<PiFilmEval>, SfdError> {
        let nl = x.len();
        f_out.iter_mut().for_each(|q| *q = 0.0);
        jf.iter_mut().for_each(|q| *q = 0.0);
        for (fi, [ix, iy]) in self.forces.foundations.iter().zip(&self.found_loc) {
            let xy = [x[*ix], x[*iy]];
            let f = fi.force_n(xy);
            let k = fi.stiffness_n_m(xy);
            f_out[*ix] += f[0];
            f_out[*iy] += f[1];
            jf[ix * nl + ix] += k[0];
            jf[iy * nl + iy] += k[1];
        }
        let mut film = None;
        if let (Some([jx, jy]), Some(d)) = (self.damper_loc, &self.forces.damper) {
            let (f, jv) = match self.opts.damper {
                DamperMode::Linearised => {
                    let c0 = d.geometry.centred_damping_ns_m(mu_pa_s);
                    ([-c0 * v[jx], -c0 * v[jy]], [[-c0, 0.0], [0.0, -c0]])
                }
                _ => {
                    let ev = d.eval(mu_pa_s, [x[jx], x[jy]], [v[jx], v[jy]])?;
                    film = Some(ev);
                    (ev.force_n, ev.dforce_dvel_ns_m)
                }
            };
            f_out[jx] += f[0];
            f_out[jy] += f[1];
            let idx = [jx, jy];
            for (r, row) in jv.iter().enumerate() {
                for (c, &val) in row.iter().enumerate() {
                    jf[idx[r] * nl + idx[c]] += dvdx * val;
                }
            }
        }
        Ok(film)
    }

    /// Adds the damper's position derivative at the iterate to the Newton Jacobian `jf` (row-major `nl x nl`).
    #[inline(always)]
    fn add_damper_position_jacobian(&self, mu_pa_s: f64, x: &[f64], v: &[f64], ev: &PiFilmEval, jf: &mut [f64]) {
        let nl = x.len();
        if let (Some([jx, jy]), Some(d)) = (self.damper_loc, &self.forces.damper) {
            if let Some(jp) = d.position_jacobian(mu_pa_s, [v[jx], v[jy]], ev) {
                let idx = [jx, jy];
                for (r, row) in jp.iter().enumerate() {
                    for (c, &val) in row.iter().enumerate() {
                        jf[idx[r] * nl + idx[c]] += val;
                    }
                }
            }
        }
    }

    fn ensure_factorised(&mut self, dt_s: f64, omega_rad_s: f64) -> Result<(), PlantError> {
        if let Some(f) = &self.fact {
            let same_dt = (f.dt_s - dt_s).abs() <= 1e-12 * dt_s;
            if same_dt && (f.omega_rad_s - omega_rad_s).abs() <= self.opts.refactor_tol_rad_s {
                return Ok(());
            }
        }
        let (a0, a1, a2) = (4.0 / (dt_s * dt_s), 2.0 / dt_s, 4.0 / dt_s);
        let mut lu = BandLu::factor(&newmark_effective_matrix(&self.model, dt_s, omega_rad_s)?)?;
        let nl = self.loc.len();
        let n = self.n;
        let mut z = vec![0.0; n * nl];
        for (col, &g) in z.chunks_exact_mut(n).zip(&self.loc) {
            col[g] = 1.0;
            lu.solve_in_place(col)?;
        }
        let mut s = vec![0.0; nl * nl];
        for (b, col) in z.chunks_exact(n).enumerate() {
            for (a, &ga) in self.loc.iter().enumerate() {
                s[a * nl + b] = col[ga];
            }
        }
        // The right-hand side's operator depends on the step only: keep it across speed changes.
        let rhs_op = match self.fact.take() {
            Some(f) if f.dt_s == dt_s => f.rhs_op,
            _ => InPlanePair::new(-2.0, &self.model.k, a2, &self.model.m)?,
        };
        self.fact = Some(Box::new(Factorised { dt_s, omega_rad_s, a0, a1, a2, rhs_op, lu, z, s }));
        self.factorisations += 1;
        Ok(())
    }

    /// Advance by `dt_s` with the damper viscosity `viscosity_pa_s` held constant over the step.
    pub fn advance(&mut self, dt_s: f64, viscosity_pa_s: f64) -> Result<(), PlantError> {
        input("dt_s", dt_s, dt_s.is_finite() && dt_s > 0.0 && dt_s <= 1.0, "a step in (0, 1] s")?;
        input(
            "viscosity_pa_s",
            viscosity_pa_s,
            viscosity_pa_s.is_finite() && viscosity_pa_s >= 0.0,
            "a finite viscosity >= 0 Pa s",
        )?;
        let t1 = self.t_s + dt_s;
        let omega1 = self.profile.speed_rad_s(t1);
        self.ensure_factorised(dt_s, omega1)?;
        let mut fact = self.fact.take().expect("factorised above");
        #[cfg(target_arch = "x86_64")]
        let result = if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the processor supports AVX2 and FMA (checked just above), the only requirements of
            // `step_avx2_fma`.
            unsafe { self.step_avx2_fma(&mut fact, t1, viscosity_pa_s) }
        } else {
            self.step_with::<false>(&mut fact, t1, viscosity_pa_s)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let result = self.step_with::<{ cfg!(any(target_arch = "aarch64", target_feature = "fma")) }>(
            &mut fact,
            t1,
            viscosity_pa_s,
        );
        self.fact = Some(fact);
        result
    }

    /// One step on a factorised effective matrix. Inlined into both the baseline and the AVX2/FMA entry point of
    /// [`Self::advance`], so the band passes are compiled for the wider vectors where the processor has them;
    /// `FMA` fuses the multiply-adds of the substitution chains (only where the processor has FMA).
    #[inline(always)]
    fn step_with<const FMA: bool>(&mut self, fc: &mut Factorised, t1: f64, mu: f64) -> Result<(), PlantError> {
        let (a0, a1, a2) = (fc.a0, fc.a1, fc.a2);
        // Increment form: with the equation of motion at t0, `M acc0 = F0 - D0 v0 - K u0`, the step's system becomes
        // `K_eff (u1 - u0) = F0 + F1 - 2 K u0 + a2 M v0 + (D - D0) v0`, one product pair fewer than
        // `M (a0 u0 + a2 v0 + acc0) + D (a1 u0 + v0) - K_eff u0` and identical to it. `D0` is the damping of the
        // equation `acc0` satisfies; it differs from `D` only on the first step after a refactorisation.
        fc.rhs_op.apply_with::<FMA>(&self.u, &self.v, &mut self.rhs)?;
        if fc.omega_rad_s != self.eq_omega_rad_s {
            self.model.g.mul_add(fc.omega_rad_s - self.eq_omega_rad_s, &self.v, &mut self.rhs);
        }
        for (&g, &f) in self.loc.iter().zip(&self.f_loc) {
            self.rhs[g] += f;
        }
        let f1 = if self.opts.unbalance { self.unbalance_force_n(t1) } else { [0.0; 2] };
        for (k, &g) in self.unb_dofs.iter().enumerate() {
            self.rhs[g] += self.unb_force_n[k] + f1[k];
        }
        // The linear increment, the prediction at the local DOFs from it, Newton there, then the converged forces'
        // influence added in the Newmark update.
        fc.lu.solve_in_place_with::<FMA>(&mut self.rhs)?;
        let mut sc = self.scratch.take().expect("scratch is only lent out within a step");
        for (b, &g) in sc.b.iter_mut().zip(&self.loc) {
            *b = self.u[g] + self.rhs[g];
        }
        for ((u0, v0), &g) in sc.u0.iter_mut().zip(sc.v0.iter_mut()).zip(&self.loc) {
            (*u0, *v0) = (self.u[g], self.v[g]);
        }
        let res = self.solve_local(fc, &mut sc, t1, mu);
        if res.is_ok() {
            core::mem::swap(&mut self.f_loc_prev, &mut self.f_loc);
            self.f_loc.copy_from_slice(&sc.f);
        }
        self.scratch = Some(sc);
        self.newton_iterations = res?;
        let step = NewmarkStep { coef: [a0, a1, a2], z: &fc.z, f: &self.f_loc };
        let (u, v, a) = (&mut self.u[..], &mut self.v[..], &mut self.a[..]);
        match self.loc.len() {
            2 => step.apply::<FMA, 2>(&self.rhs, u, v, a),
            4 => step.apply::<FMA, 4>(&self.rhs, u, v, a),
            6 => step.apply::<FMA, 6>(&self.rhs, u, v, a),
            8 => step.apply::<FMA, 8>(&self.rhs, u, v, a),
            _ => step.apply_any::<FMA>(&mut self.rhs, u, v, a),
        }
        self.unb_force_n = f1;
        self.eq_omega_rad_s = fc.omega_rad_s;
        self.sfd_force_n = self.damper_loc.map_or([0.0; 2], |[jx, jy]| [self.f_loc[jx], self.f_loc[jy]]);
        self.t_s = t1;
        self.steps += 1;
        Ok(())
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn step_avx2_fma(&mut self, fc: &mut Factorised, t1: f64, mu: f64) -> Result<(), PlantError> {
        self.step_with::<true>(fc, t1, mu)
    }

    /// Newton on the local DOFs; returns the iteration count, leaves the converged forces in `sc.f`. Inlined into
    /// the step so that it is compiled for the step's instruction set. One or two foundations with the damper (2, 4,
    /// 6, 8 local DOFs) run on stack arrays of their size, every other size on the heap scratch.
    #[inline(always)]
    fn solve_local(&self, fc: &Factorised, sc: &mut LocalScratch, t1: f64, mu: f64) -> Result<usize, PlantError> {
        match self.loc.len() {
            0 => Ok(0),
            2 => self.solve_local_fixed::<2>(fc, sc, t1, mu),
            4 => self.solve_local_fixed::<4>(fc, sc, t1, mu),
            6 => self.solve_local_fixed::<6>(fc, sc, t1, mu),
            8 => self.solve_local_fixed::<8>(fc, sc, t1, mu),
            _ => self.newton(fc.a1, sc.work(&fc.s), t1, mu),
        }
    }

    #[inline(always)]
    fn solve_local_fixed<const N: usize>(
        &self,
        fc: &Factorised,
        sc: &mut LocalScratch,
        t1: f64,
        mu: f64,
    ) -> Result<usize, PlantError> {
        let mut w = FixedWork::<N>::ZERO;
        w.fill(sc, &fc.s);
        let res = self.newton(fc.a1, w.work(), t1, mu);
        sc.f.copy_from_slice(&w.f);
        res
    }

    /// The iteration itself, on `w` (`nl = w.x.len()`, at least 1); leaves the converged forces in `w.f`.
    #[inline(always)]
    fn newton(&self, a1: f64, w: Work<'_>, t1: f64, mu: f64) -> Result<usize, PlantError> {
        let Work { b, s, u0, v0, x, x_prev, v, f, r, jf, jn } = w;
        let nl = x.len();
        for k in 0..nl {
            // Start from the linear prediction plus the forces extrapolated from the last two steps (the orbit turns
            // by ~0.01 rad per step, so the extrapolation error is ~1e-4 of the force, against ~1e-2 for holding
            // the last force); backtrack toward the last state.
            let srow = &s[k * nl..(k + 1) * nl];
            let pred: f64 =
                srow.iter().zip(self.f_loc.iter().zip(&self.f_loc_prev)).map(|(s, (f, fp))| s * (2.0 * f - fp)).sum();
            x[k] = b[k] + pred;
            x_prev[k] = u0[k];
        }
        let mut residual = f64::INFINITY;
        let mut backtracks = 0;
        for it in 0..self.opts.max_newton_iterations {
            for k in 0..nl {
                v[k] = a1 * (x[k] - u0[k]) - v0[k];
            }
            let film = match self.local_forces(mu, a1, x, v, f, jf) {
                Ok(film) => film,
                Err(SfdError::Eccentricity { .. }) if backtracks < 60 => {
                    // Out of the clearance: step back halfway toward the last feasible iterate.
                    backtracks += 1;
                    for k in 0..nl {
                        x[k] = 0.5 * (x[k] + x_prev[k]);
                    }
                    continue;
                }
                Err(source) => return Err(PlantError::Damper { t_s: t1, source }),
            };
            let mut scale: f64 = 1e-12;
            residual = 0.0;
            for k in 0..nl {
                let sf: f64 = (0..nl).map(|j| s[k * nl + j] * f[j]).sum();
                r[k] = x[k] - b[k] - sf;
                residual = residual.max(r[k].abs());
                scale = scale.max(x[k].abs());
            }
            if residual <= self.opts.newton_rtol * scale {
                return Ok(it + 1);
            }
            if let Some(ev) = &film {
                self.add_damper_position_jacobian(mu, x, v, ev, jf);
            }
            // Newton matrix I - S Jf, over the nonzeros of Jf only (foundation diagonal, damper 2x2 block), in the
            // order of a dense pass (rows of Jf, then columns).
            jn.fill(0.0);
            for q in 0..nl {
                jn[q * nl + q] = 1.0;
                r[q] = -r[q];
            }
            for &(j, c) in &self.jf_pattern {
                let jfc = jf[j * nl + c];
                // `j, c < nl` always holds (the pattern is of this plant's local DOFs); said here, it lets the
                // compiler drop the row accesses' index checks
                if jfc != 0.0 && j < nl && c < nl {
                    for (jn_row, s_row) in jn.chunks_exact_mut(nl).zip(s.chunks_exact(nl)) {
                        jn_row[c] -= s_row[j] * jfc;
                    }
                }
            }
            if !small_solve(jn, r) {
                break;
            }
            x_prev.copy_from_slice(x);
            for (xk, rk) in x.iter_mut().zip(r.iter()) {
                *xk += rk;
            }
        }
        Err(PlantError::NoConvergence { t_s: t1, iterations: self.opts.max_newton_iterations, residual_m: residual })
    }

    fn unbalance_force_n(&self, t_s: f64) -> [f64; 2] {
        self.forces.unbalance.force_n(
            self.profile.angle_rad(t_s),
            self.profile.speed_rad_s(t_s),
            self.profile.accel_rad_s2(t_s),
        )
    }

    /// Set displacements and velocities at the current time; the accelerations are made consistent with the equation
    /// of motion (external and nonlinear forces included, damper at `viscosity_pa_s`).
    pub fn set_state(&mut self, u_m: &[f64], v_m_s: &[f64], viscosity_pa_s: f64) -> Result<(), PlantError> {
        let n = self.n;
        input("state length", u_m.len() as f64, u_m.len() == n && v_m_s.len() == n, "vectors of length ndof")?;
        input("state", f64::NAN, u_m.iter().chain(v_m_s).all(|q| q.is_finite()), "finite displacements/velocities")?;
        input(
            "viscosity_pa_s",
            viscosity_pa_s,
            viscosity_pa_s.is_finite() && viscosity_pa_s >= 0.0,
            "a viscosity >= 0",
        )?;
        self.u.copy_from_slice(u_m);
        self.v.copy_from_slice(v_m_s);
        let omega = self.profile.speed_rad_s(self.t_s);
        let mut sc = self.scratch.take().expect("scratch is only lent out within a step");
        for (k, &g) in self.loc.iter().enumerate() {
            sc.x[k] = self.u[g];
            sc.v[k] = self.v[g];
        }
        let res = self.local_forces(viscosity_pa_s, 0.0, &sc.x, &sc.v, &mut sc.f, &mut sc.jf).map(|_| ());
        if res.is_ok() {
            self.f_loc.copy_from_slice(&sc.f);
            self.f_loc_prev.copy_from_slice(&sc.f);
        }
        self.scratch = Some(sc);
        res.map_err(|source| PlantError::Damper { t_s: self.t_s, source })?;
        // M acc = f_ext + f_nl - (C + Omega G) v - K u.
        let mut r = vec![0.0; n];
        self.model.k.mul_add(-1.0, &self.u, &mut r);
        self.model.c.mul_add(-1.0, &self.v, &mut r);
        self.model.g.mul_add(-omega, &self.v, &mut r);
        for (k, &g) in self.loc.iter().enumerate() {
            r[g] += self.f_loc[k];
        }
        self.unb_force_n = if self.opts.unbalance { self.unbalance_force_n(self.t_s) } else { [0.0; 2] };
        for (k, &g) in self.unb_dofs.iter().enumerate() {
            r[g] += self.unb_force_n[k];
        }
        self.m_lu.solve_in_place(&mut r)?;
        self.a = r;
        self.eq_omega_rad_s = omega;
        self.sfd_force_n = self.damper_loc.map_or([0.0; 2], |[jx, jy]| [self.f_loc[jx], self.f_loc[jy]]);
        Ok(())
    }

    /// Complex amplitude `U` of the linear unbalance response at `speed_rad_s` (`u(t) = Re(U e^{i spin angle})`):
    /// `(K - Omega^2 M + i Omega (C + c0 + Omega G)) U = F`, the damper linearised to its small-motion damping `c0`
    /// at `viscosity_pa_s` (absent when the damper is off), the cubic foundation dropped.
    pub fn linear_unbalance_response(
        &self,
        speed_rad_s: f64,
        viscosity_pa_s: f64,
    ) -> Result<Vec<Complex<f64>>, PlantError> {
        let w = speed_rad_s;
        let mut c = self.model.c.clone();
        if let (Some(_), Some(d)) = (self.damper_loc, &self.forces.damper) {
            crate::fe::add_damper_damping(&mut c, d.node, d.geometry.centred_damping_ns_m(viscosity_pa_s))?;
        }
        let ub = &self.forces.unbalance;
        let f = if self.opts.unbalance {
            unbalance_force(self.n, ub.node, ub.mass_radius_kg_m, ub.phase_rad, w)
        } else {
            DVector::from_element(self.n, Complex::new(0.0, 0.0))
        };
        let m = &self.model;
        let sol = solve_steady(&m.m, &c, &m.k, &m.g, &f, w).map_err(|_| PlantError::SteadyState { speed_rad_s: w })?;
        Ok(sol.iter().copied().collect())
    }

    /// Put the rotor on its linear unbalance steady state at the current speed and spin angle (see
    /// [`Self::linear_unbalance_response`]); cuts the start-up transient of a constant-speed run.
    pub fn start_from_linear_steady_state(&mut self, viscosity_pa_s: f64) -> Result<(), PlantError> {
        let w = self.speed_rad_s();
        let amp = self.linear_unbalance_response(w, viscosity_pa_s)?;
        let rot = Complex::from_polar(1.0, self.spin_angle_rad());
        let u: Vec<f64> = amp.iter().map(|q| (q * rot).re).collect();
        let v: Vec<f64> = amp.iter().map(|q| (q * rot * Complex::new(0.0, w)).re).collect();
        self.set_state(&u, &v, viscosity_pa_s)
    }

    pub fn time_s(&self) -> f64 {
        self.t_s
    }
    /// Total spin angle since t = 0 (not wrapped).
    pub fn spin_angle_rad(&self) -> f64 {
        self.profile.angle_rad(self.t_s)
    }
    pub fn speed_rad_s(&self) -> f64 {
        self.profile.speed_rad_s(self.t_s)
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }
    pub fn profile(&self) -> &SpeedProfile {
        &self.profile
    }
    pub fn model(&self) -> &FeModel {
        &self.model
    }
    pub fn forces(&self) -> &RotorForces {
        &self.forces
    }
    pub fn options(&self) -> &PlantOptions {
        &self.opts
    }
    pub fn disc_xy_m(&self) -> [f64; 2] {
        [self.u[self.disc_dofs[0]], self.u[self.disc_dofs[1]]]
    }
    pub fn disc_vel_m_s(&self) -> [f64; 2] {
        [self.v[self.disc_dofs[0]], self.v[self.disc_dofs[1]]]
    }
    pub fn disc_acc_m_s2(&self) -> [f64; 2] {
        [self.a[self.disc_dofs[0]], self.a[self.disc_dofs[1]]]
    }
    pub fn damper_xy_m(&self) -> [f64; 2] {
        [self.u[self.damper_dofs[0]], self.u[self.damper_dofs[1]]]
    }
    pub fn damper_vel_m_s(&self) -> [f64; 2] {
        [self.v[self.damper_dofs[0]], self.v[self.damper_dofs[1]]]
    }
    /// Damper eccentricity ratio `e / c` (0 without a damper).
    pub fn damper_eccentricity(&self) -> f64 {
        self.forces.damper.map_or(0.0, |d| d.eccentricity(self.damper_xy_m()))
    }
    /// `[u_x, u_y]` of a 1-based node.
    pub fn node_xy_m(&self, node_1based: usize) -> Option<[f64; 2]> {
        (1..=self.model.n_nodes).contains(&node_1based).then(|| {
            let [ix, iy] = xy_dofs(node_1based);
            [self.u[ix], self.u[iy]]
        })
    }
    pub fn displacement(&self, dof: usize) -> Option<f64> {
        self.u.get(dof).copied()
    }
    pub fn velocity(&self, dof: usize) -> Option<f64> {
        self.v.get(dof).copied()
    }
    pub fn acceleration(&self, dof: usize) -> Option<f64> {
        self.a.get(dof).copied()
    }
    pub fn displacements_m(&self) -> &[f64] {
        &self.u
    }
    pub fn velocities_m_s(&self) -> &[f64] {
        &self.v
    }
    /// Scales the unbalance magnitude from now on (a sudden unbalance change: a lost or gained mass). The force
    /// already evaluated at the start of the next step keeps the old value; the step after has the new one.
    pub fn scale_unbalance(&mut self, factor: f64) -> Result<(), PlantError> {
        input("unbalance factor", factor, factor.is_finite() && factor >= 0.0, "finite and >= 0")?;
        self.forces.unbalance.mass_radius_kg_m *= factor;
        Ok(())
    }
    /// Damper force on the journal at the current state (N, fixed frame).
    pub fn sfd_force_n(&self) -> [f64; 2] {
        self.sfd_force_n
    }
    /// Newton iterations of the last step.
    pub fn newton_iterations(&self) -> usize {
        self.newton_iterations
    }
    /// Factorisations of the effective matrix so far.
    pub fn factorisations(&self) -> u64 {
        self.factorisations
    }

    /// Energy of the conservative part: `v'Mv/2 + u'Ku/2` plus the cubic foundations' `knb u^4 / 4` when on.
    pub fn conservative_energy_j(&self) -> f64 {
        let mut mv = vec![0.0; self.n];
        let mut ku = vec![0.0; self.n];
        self.model.m.mul_add(1.0, &self.v, &mut mv);
        self.model.k.mul_add(1.0, &self.u, &mut ku);
        let mut e: f64 = 0.5
            * (mv.iter().zip(&self.v).map(|(p, q)| p * q).sum::<f64>()
                + ku.iter().zip(&self.u).map(|(p, q)| p * q).sum::<f64>());
        if self.opts.foundation {
            for f in &self.forces.foundations {
                let [ix, iy] = xy_dofs(f.node);
                e += 0.25 * (f.knb_x_n_m3 * self.u[ix].powi(4) + f.knb_y_n_m3 * self.u[iy].powi(4));
            }
        }
        e
    }
}
/// The spec field (or step) most likely at fault when a time integration of a valid rig fails, in words for the
/// error message: the failure itself names only the solver's quantity.
pub fn plant_failure_hint(spec: &RotorSpec, e: &PlantError) -> String {
    use crate::spec::Num;
    match e {
        PlantError::Damper { .. } => format!(
            "the damper journal reached its clearance: most likely `unbalance.mass_radius_kg_m` = {} kg m (too large \
             an orbit) or `sfd.clearance_m` = {} m (too small a clearance)",
            Num(spec.unbalance.mass_radius_kg_m),
            Num(spec.sfd.clearance_m)
        ),
        PlantError::NoConvergence { .. } => format!(
            "most likely the step (`--dt-us` or `integration.steps_per_revolution` = {}) is too long for the \
             nonlinear supports (`foundation.knb_x_n_m3` = {}, `foundation.knb_y_n_m3` = {})",
            spec.integration.steps_per_revolution,
            Num(spec.foundation.knb_x_n_m3),
            Num(spec.foundation.knb_y_n_m3)
        ),
        PlantError::SteadyState { .. } => {
            // the least damped bearing is the one to name
            let (i, _) = spec.bearing_where(|b| -b.cx_ns_m.min(b.cy_ns_m));
            format!(
                "an undamped resonance: most likely {} N s/m and `sfd.mu_f_pa_s` = {} Pa s leave a mode at the \
                 running speed without damping",
                spec.bearing_pair_text(i, ["cx_ns_m", "cy_ns_m"]),
                Num(spec.sfd.mu_f_pa_s)
            )
        }
        PlantError::Factor(_) | PlantError::Band(_) => {
            let (i, _) = spec.bearing_where(|b| -b.kx_n_m.min(b.ky_n_m));
            format!(
                "the effective stiffness is singular: most likely {} N/m or the step",
                spec.bearing_pair_text(i, ["kx_n_m", "ky_n_m"])
            )
        }
        PlantError::Spec(_) | PlantError::Input { .. } => String::from("see the field named above"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The local Newton iteration on stack arrays (the common sizes) and on the heap scratch (every other size) is
    /// one piece of code on two kinds of storage: from the same inputs both must give the same forces, bit for bit,
    /// after the same number of iterations.
    #[test]
    fn newton_on_stack_arrays_equals_newton_on_the_heap() {
        let mu = 0.061;
        let mut p = Plant::new(&RotorSpec::default(), SpeedProfile::constant_rpm(1000.0).unwrap()).unwrap();
        p.start_from_linear_steady_state(mu).unwrap();
        for _ in 0..50 {
            p.advance(1e-4, mu).unwrap();
        }
        assert_eq!(p.loc.len(), 6, "two foundations and the damper");
        let fc = p.fact.as_deref().unwrap();
        // The scratch still holds the last step's prediction and start state; a doubled viscosity makes the
        // iteration work for its answer.
        let mut stack = (**p.scratch.as_ref().unwrap()).clone();
        let mut heap = stack.clone();
        let t1 = p.t_s;
        let n_stack = p.solve_local_fixed::<6>(fc, &mut stack, t1, 2.0 * mu).unwrap();
        let n_heap = p.newton(fc.a1, heap.work(&fc.s), t1, 2.0 * mu).unwrap();
        assert!(n_stack >= 2, "{n_stack} iterations");
        assert_eq!(n_stack, n_heap);
        let bits = |v: &[f64]| v.iter().map(|q| q.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&stack.f), bits(&heap.f));
        assert!(stack.f.iter().any(|&q| q != 0.0));
    }

    /// The end of a step for the common local-DOF counts (one pass, compiled per count) and for any count (column by
    /// column) is the same arithmetic in the same order: bit for bit the same state; and it is the Newmark update of
    /// `d + Z f`, written out here.
    #[test]
    fn newmark_step_per_count_equals_any_count_and_the_written_out_update() {
        let (n, nl) = (13, 6);
        let val = |k: usize| ((k as f64 + 1.0) * 0.7371).sin();
        let z: Vec<f64> = (0..n * nl).map(val).collect();
        let f: Vec<f64> = (0..nl).map(|k| 3.0 * val(k + 100)).collect();
        let d: Vec<f64> = (0..n).map(|k| val(k + 200)).collect();
        let state0: [Vec<f64>; 3] = core::array::from_fn(|s| (0..n).map(|k| val(k + 300 + 50 * s)).collect());
        let step = NewmarkStep { coef: [4e8, 2e4, 4e4], z: &z, f: &f };
        let run = |per_count: bool| {
            let [mut u, mut v, mut a] = state0.clone();
            let mut d = d.clone();
            if per_count {
                step.apply::<false, 6>(&d, &mut u, &mut v, &mut a);
            } else {
                step.apply_any::<false>(&mut d, &mut u, &mut v, &mut a);
            }
            [u, v, a].map(|x| x.iter().map(|q| q.to_bits()).collect::<Vec<_>>())
        };
        assert_eq!(run(true), run(false));
        let [u, v, a] = run(true).map(|x| x.into_iter().map(f64::from_bits).collect::<Vec<_>>());
        for i in 0..n {
            let du = d[i] + (0..nl).map(|j| z[j * n + i] * f[j]).sum::<f64>();
            let [u0, v0, a0] = [&state0[0][i], &state0[1][i], &state0[2][i]];
            let tol = 1e-12 * (1.0 + du.abs());
            assert!((u[i] - (u0 + du)).abs() < tol);
            assert!((v[i] - (2e4 * du - v0)).abs() < 2e4 * tol);
            assert!((a[i] - (4e8 * du - 4e4 * v0 - a0)).abs() < 4e8 * tol);
        }
    }
}
