//! Short-bearing squeeze-film damper force, pi-film (cavitated) model, general non-circular journal motion.
//!
//! The damper journal does not spin, so the short-bearing Reynolds equation has only the squeeze term:
//! `p = (6 mu / h^3) dh/dt (z^2 - l^2/4)` with `h = c (1 + eps cos theta)`, theta measured in the whirling frame from
//! the maximum-film point (minimum film at theta = pi, on the side the journal is displaced toward) and
//! `dh/dt = v_r cos theta + v_t sin theta`, where `v_r`, `v_t` are the journal velocity components along and across
//! the displacement. The film carries load only where `p > 0`, i.e. where the gap closes (`dh/dt < 0`): the half
//! period `[theta_1, theta_1 + pi]` with `theta_1 = atan2(v_t, v_r) + pi/2`.
//!
//! Integrating over the axial length (`int (z^2 - l^2/4) dz = -l^3/6`) gives, with `k = mu R l^3 / c^3`,
//! `F_r = -k (v_r I02 + v_t I11)` and `F_t = -k (v_r I11 + v_t I20)`,
//! `I_ij = int_{theta_1}^{theta_1+pi} sin^i cos^j / (1 + eps cos)^3`. This velocity form has no `1/e` singularity
//! and reduces to `F = -(pi mu R l^3 / (2 c^3)) v` at the centre.
//!
//! The integrals are evaluated in closed form with the Sommerfeld variable `gamma`,
//! `tan(gamma/2) = sqrt((1-eps)/(1+eps)) tan(theta/2)`, for which
//! `cos gamma = (eps + cos theta)/(1 + eps cos theta)` and `sin gamma = sqrt(1-eps^2) sin theta/(1 + eps cos theta)`.
//! Only the increment of gamma over the film enters, and for a half-period interval it is
//! `gamma(theta_1 + pi) - gamma(theta_1) = 2 atan2(sqrt(1-eps^2), -eps sin theta_1)` (the angle between the two
//! half-angle vectors of the continuous branch of `gamma` on `(-2 pi, 2 pi)`), so one evaluation needs a single
//! `atan2` and no reduction of `theta_1`. The end values of `sin gamma`, `cos gamma` come from the algebraic forms.
//!
//! Because the integrand of each force component is proportional to `dh/dt`, which vanishes at both film ends, the
//! moving film boundary contributes nothing to the velocity derivative: `dF/dv = -k R(phi) [[I02, I11], [I11, I20]]
//! R(phi)^T` exactly. That symmetric positive semi-definite matrix also shows that `F . v <= 0` for every state.
//!
//! The circular centred whirl forms (errata-corrected Eqs. 5 and 6 of the paper) are the special case `v_r = 0`,
//! `v_t = e omega`; [`circular_force_rt_n`] evaluates them through the general force so the two cannot diverge.

use core::f64::consts::PI;

/// Invalid damper geometry, viscosity or journal state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SfdError {
    /// A geometry field is not a positive finite length.
    Geometry { field: &'static str, value: f64 },
    /// Viscosity must be finite and `>= 0` Pa s.
    Viscosity { mu_pa_s: f64 },
    /// The journal touches or leaves the clearance (`eps` must lie in `[0, 1)`), or the state is not finite.
    Eccentricity { eps: f64 },
    /// A velocity component is not finite.
    Velocity,
}

impl core::fmt::Display for SfdError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            SfdError::Geometry { field, value } => write!(f, "sfd.{field} = {value}: expected a finite value > 0 m"),
            SfdError::Viscosity { mu_pa_s } => write!(f, "viscosity {mu_pa_s} Pa s: expected a finite value >= 0"),
            SfdError::Eccentricity { eps } => {
                write!(f, "damper eccentricity ratio {eps}: expected 0 <= eps < 1 (journal inside the clearance)")
            }
            SfdError::Velocity => write!(f, "damper journal velocity is not finite"),
        }
    }
}
impl std::error::Error for SfdError {}

/// Damper land geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SfdGeometry {
    /// Journal (land mean) radius R.
    pub radius_m: f64,
    /// Axial land length l.
    pub length_m: f64,
    /// Radial clearance c.
    pub clearance_m: f64,
}

impl SfdGeometry {
    /// Checked constructor: every length finite and positive.
    pub fn new(radius_m: f64, length_m: f64, clearance_m: f64) -> Result<Self, SfdError> {
        for (field, value) in [("radius_m", radius_m), ("length_m", length_m), ("clearance_m", clearance_m)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SfdError::Geometry { field, value });
            }
        }
        Ok(SfdGeometry { radius_m, length_m, clearance_m })
    }

    /// `R l^3 / c^3` (m): the force scale per unit viscosity and unit velocity.
    pub fn k_per_viscosity_m(&self) -> f64 {
        self.radius_m * (self.length_m / self.clearance_m).powi(3)
    }

    /// Small-motion (centred, eps -> 0) damping `pi mu R l^3 / (2 c^3)` in N s/m: the one definition of the
    /// damper's c0, used by the spec check, the linear analyses, the plant's linear start and the design step.
    pub fn centred_damping_ns_m(&self, mu_pa_s: f64) -> f64 {
        // this operation order is the one the committed design was generated with; reordering moves its last bits
        PI * mu_pa_s * self.radius_m * self.length_m.powi(3) / (2.0 * self.clearance_m.powi(3))
    }
}

/// The three film integrals `I_ij = int sin^i cos^j / (1 + eps cos)^3` over a film `[theta_1, theta_1 + pi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmIntegrals {
    pub i20: f64,
    pub i11: f64,
    pub i02: f64,
}

/// Closed-form film integrals over `[theta_1, theta_1 + pi]`, given `cos theta_1` and `sin theta_1` (any unit
/// vector; the interval is a half period so no branch reduction is needed). `eps` must lie in `[0, 1)`.
pub fn film_integrals_cs(eps: f64, cos_t1: f64, sin_t1: f64) -> FilmIntegrals {
    let SommerfeldEnds { q2, q, s1, c1, s2, c2, dsc, q3, .. } = SommerfeldEnds::new(eps, cos_t1, sin_t1);
    let dgamma = 2.0 * q.atan2(-eps * sin_t1);
    FilmIntegrals {
        i20: (0.5 * dgamma - dsc) / q3,
        i11: (0.5 * (s2 * s2 - s1 * s1) + eps * (c2 - c1)) / (q2 * q2),
        i02: ((0.5 + eps * eps) * dgamma + dsc - 2.0 * eps * (s2 - s1)) / (q3 * q2),
    }
}

/// The Sommerfeld substitution's values at both ends of the film `[theta_1, theta_1 + pi]` (`theta_1 + pi` has
/// cos -> -cos, sin -> -sin), shared by the integrals and their `eps`-derivatives.
struct SommerfeldEnds {
    /// `1 - eps^2`, its square root and `q^3`.
    q2: f64,
    q: f64,
    q3: f64,
    /// `1 +- eps cos theta_1` at the two ends.
    d1: f64,
    d2: f64,
    /// Sine and cosine of the Sommerfeld variable at the two ends.
    s1: f64,
    c1: f64,
    s2: f64,
    c2: f64,
    /// `(s2 c2 - s1 c1) / 2`.
    dsc: f64,
}

impl SommerfeldEnds {
    #[inline(always)]
    fn new(eps: f64, cos_t1: f64, sin_t1: f64) -> Self {
        let q2 = (1.0 - eps) * (1.0 + eps);
        let q = q2.sqrt();
        let d1 = 1.0 + eps * cos_t1;
        let d2 = 1.0 - eps * cos_t1;
        let (s1, c1) = (q * sin_t1 / d1, (eps + cos_t1) / d1);
        let (s2, c2) = (-q * sin_t1 / d2, (eps - cos_t1) / d2);
        let dsc = 0.5 * (s2 * c2 - s1 * c1);
        SommerfeldEnds { q2, q, q3: q2 * q, d1, d2, s1, c1, s2, c2, dsc }
    }
}

/// Closed-form film integrals over `[theta_1, theta_1 + pi]` (radians, any value).
pub fn film_integrals(eps: f64, theta_1: f64) -> FilmIntegrals {
    film_integrals_cs(eps, theta_1.cos(), theta_1.sin())
}

/// The derivatives with respect to `eps` of the film integrals `ii = film_integrals_cs(eps, cos_t1, sin_t1)` (the
/// film region held), differentiated in closed form term by term. No `atan2`: the Sommerfeld angle's derivative is
/// algebraic, `d/deps 2 atan2(q, -eps s) = 2 s / (q (eps^2 s^2 + q^2))` with `q^2 = 1 - eps^2`, and the angle itself
/// is recovered from `ii.i20` (its error there is absolute, ~1e-16 rad, beside the bounded `sin`-`cos` term).
pub fn film_integrals_deps(eps: f64, cos_t1: f64, sin_t1: f64, ii: &FilmIntegrals) -> FilmIntegrals {
    let (c, s) = (cos_t1, sin_t1);
    let SommerfeldEnds { q2, q, q3, d1, d2, s1, c1, s2, c2, dsc } = SommerfeldEnds::new(eps, c, s);
    let (q2_d, q_d) = (-2.0 * eps, -eps / q);
    let s1_d = s * (q_d * d1 - q * c) / (d1 * d1);
    let c1_d = (d1 - (eps + c) * c) / (d1 * d1);
    let s2_d = -s * (q_d * d2 + q * c) / (d2 * d2);
    let c2_d = (d2 + (eps - c) * c) / (d2 * d2);
    let dgamma_d = 2.0 * s / (q * (eps * eps * s * s + q2));
    let dsc_d = 0.5 * (s2_d * c2 + s2 * c2_d - s1_d * c1 - s1 * c1_d);
    let q3_d = q2_d * q + q2 * q_d;
    let dgamma = 2.0 * (ii.i20 * q3 + dsc);
    // i = N / D  =>  i' = N' / D - i D' / D
    let i20_d = (0.5 * dgamma_d - dsc_d) / q3 - ii.i20 * q3_d / q3;
    let d11 = q2 * q2;
    let i11_d = (s2 * s2_d - s1 * s1_d + (c2 - c1) + eps * (c2_d - c1_d)) / d11 - ii.i11 * (2.0 * q2 * q2_d) / d11;
    let d02 = q3 * q2;
    let n02_d = 2.0 * eps * dgamma + (0.5 + eps * eps) * dgamma_d + dsc_d - 2.0 * (s2 - s1) - 2.0 * eps * (s2_d - s1_d);
    let i02_d = n02_d / d02 - ii.i02 * (q3_d * q2 + q3 * q2_d) / d02;
    FilmIntegrals { i20: i20_d, i11: i11_d, i02: i02_d }
}

/// Force on the journal and its exact velocity Jacobian at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiFilmEval {
    /// `[F_x, F_y]` in N, fixed frame.
    pub force_n: [f64; 2],
    /// `dF/dv` (N s/m), fixed frame, row = force component, column = velocity component.
    pub dforce_dvel_ns_m: [[f64; 2]; 2],
    /// Eccentricity ratio `e / c`.
    pub eps: f64,
    /// The state in the film's terms and its film integrals, for [`pi_film_position_jacobian`].
    state: FilmState,
    integrals: FilmIntegrals,
}

fn check_viscosity(mu_pa_s: f64) -> Result<(), SfdError> {
    if mu_pa_s.is_finite() && mu_pa_s >= 0.0 {
        Ok(())
    } else {
        Err(SfdError::Viscosity { mu_pa_s })
    }
}

/// Evaluate the pi-film force at journal position `[x, y]` (m) and velocity `[vx, vy]` (m/s), fixed frame.
pub fn pi_film_eval(
    geom: &SfdGeometry,
    mu_pa_s: f64,
    pos_m: [f64; 2],
    vel_m_s: [f64; 2],
) -> Result<PiFilmEval, SfdError> {
    check_viscosity(mu_pa_s)?;
    let state = film_state(geom, pos_m, vel_m_s)?;
    let FilmState { eps, cphi, sphi, v_r, v_t, ct1, st1, .. } = state;
    let ii = film_integrals_cs(eps, ct1, st1);
    let k = mu_pa_s * geom.k_per_viscosity_m();
    let f_r = -k * (v_r * ii.i02 + v_t * ii.i11);
    let f_t = -k * (v_r * ii.i11 + v_t * ii.i20);
    // Rotate [r, t] -> [x, y]: F_x = F_r cos - F_t sin, F_y = F_r sin + F_t cos.
    let force_n = [f_r * cphi - f_t * sphi, f_r * sphi + f_t * cphi];
    // R diag-form R^T for the symmetric [[I02, I11], [I11, I20]].
    let (c2, s2, cs) = (cphi * cphi, sphi * sphi, cphi * sphi);
    let jxx = ii.i02 * c2 - 2.0 * ii.i11 * cs + ii.i20 * s2;
    let jyy = ii.i02 * s2 + 2.0 * ii.i11 * cs + ii.i20 * c2;
    let jxy = (ii.i02 - ii.i20) * cs + ii.i11 * (c2 - s2);
    Ok(PiFilmEval {
        force_n,
        dforce_dvel_ns_m: [[-k * jxx, -k * jxy], [-k * jxy, -k * jyy]],
        eps,
        state,
        integrals: ii,
    })
}

/// The journal state in the film's terms.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FilmState {
    /// Eccentricity `e` (m) and its ratio `e / c`.
    e: f64,
    eps: f64,
    /// Direction of the displacement `e_r = (cos phi, sin phi)`.
    cphi: f64,
    sphi: f64,
    /// Velocity along and across the displacement.
    v_r: f64,
    v_t: f64,
    /// `cos theta_1`, `sin theta_1`: where the film region starts.
    ct1: f64,
    st1: f64,
}

/// `|(x, y)|`: the square root of the sum of squares (one instruction's worth against a library `hypot`'s few
/// dozen), with `hypot` only where a square overflows.
fn norm2(x: f64, y: f64) -> f64 {
    let r = (x * x + y * y).sqrt();
    if r.is_finite() {
        r
    } else {
        x.hypot(y)
    }
}

fn film_state(geom: &SfdGeometry, pos_m: [f64; 2], vel_m_s: [f64; 2]) -> Result<FilmState, SfdError> {
    let e = norm2(pos_m[0], pos_m[1]);
    let eps = e / geom.clearance_m;
    if eps.is_nan() || eps >= 1.0 {
        return Err(SfdError::Eccentricity { eps });
    }
    if !(vel_m_s[0].is_finite() && vel_m_s[1].is_finite()) {
        return Err(SfdError::Velocity);
    }
    // e_r along the displacement; at the centre any direction serves (the force is isotropic there).
    let (cphi, sphi) = if e > 0.0 { (pos_m[0] / e, pos_m[1] / e) } else { (1.0, 0.0) };
    let v_r = cphi * vel_m_s[0] + sphi * vel_m_s[1];
    let v_t = -sphi * vel_m_s[0] + cphi * vel_m_s[1];
    let vmag = norm2(v_r, v_t);
    // theta_1 = theta_0 + pi/2, theta_0 = atan2(v_t, v_r); at rest the film region is immaterial.
    let (ct1, st1) = if vmag > 0.0 { (-v_t / vmag, v_r / vmag) } else { (0.0, 1.0) };
    Ok(FilmState { e, eps, cphi, sphi, v_r, v_t, ct1, st1 })
}

/// Position Jacobian `dF/dx` (N/m, fixed frame, row = force component, column = position component) of the
/// pi-film force at the state `ev` was evaluated at (`ev = pi_film_eval(geom, mu_pa_s, pos_m, vel_m_s)`, the same
/// `vel_m_s`); `None` at the centre, where the direction of the displacement is undefined.
///
/// Across the displacement it is exact and costs nothing more: the film is isotropic, so turning the whole state
/// by an angle turns the force by it, and moving the journal round at a fixed velocity is that turn less the
/// velocity's, `dF/dphi = Q F - (dF/dv) Q v` with `Q` the quarter turn. Along the displacement only `eps` moves
/// in the film integrals (the film region follows the velocity's direction alone): their closed-form derivatives,
/// [`film_integrals_deps`]. (A central difference of the closed form, used before, cost two more evaluations of the
/// integrals, each with an `atan2`, for ~1e-6 relative.)
pub fn pi_film_position_jacobian(
    geom: &SfdGeometry,
    mu_pa_s: f64,
    vel_m_s: [f64; 2],
    ev: &PiFilmEval,
) -> Option<[[f64; 2]; 2]> {
    let FilmState { e, eps, cphi, sphi, v_r, v_t, ct1, st1 } = ev.state;
    if e <= 0.0 {
        return None;
    }
    let di = film_integrals_deps(eps, ct1, st1, &ev.integrals);
    let dk = -mu_pa_s * geom.k_per_viscosity_m() / geom.clearance_m;
    let dfr = dk * (v_r * di.i02 + v_t * di.i11);
    let dft = dk * (v_r * di.i11 + v_t * di.i20);
    let df_de = [dfr * cphi - dft * sphi, dfr * sphi + dft * cphi];
    let (f, jv) = (ev.force_n, ev.dforce_dvel_ns_m);
    let qv = [-vel_m_s[1], vel_m_s[0]];
    let df_dphi = [-f[1] - (jv[0][0] * qv[0] + jv[0][1] * qv[1]), f[0] - (jv[1][0] * qv[0] + jv[1][1] * qv[1])];
    let (er, et) = ([cphi, sphi], [-sphi / e, cphi / e]);
    Some(core::array::from_fn(|row| core::array::from_fn(|col| df_de[row] * er[col] + df_dphi[row] * et[col])))
}

/// The pi-film damper force `[F_x, F_y]` (N) on the journal at position `[x, y]` (m), velocity `[vx, vy]` (m/s).
pub fn pi_film_force_n(
    geom: &SfdGeometry,
    mu_pa_s: f64,
    pos_m: [f64; 2],
    vel_m_s: [f64; 2],
) -> Result<[f64; 2], SfdError> {
    pi_film_eval(geom, mu_pa_s, pos_m, vel_m_s).map(|r| r.force_n)
}

/// Signed radial and tangential force `(F_r, F_t)` (N) for circular centred whirl at eccentricity ratio `eps` and
/// whirl rate `whirl_rad_s` (positive = forward, x -> y), evaluated through the general force.
/// Equals `F_r = -2 mu |w| R l^3 eps^2 / (c^2 (1-eps^2)^2)`, `F_t = -pi mu w R l^3 eps / (2 c^2 (1-eps^2)^{3/2})`.
pub fn circular_force_rt_n(
    geom: &SfdGeometry,
    mu_pa_s: f64,
    eps: f64,
    whirl_rad_s: f64,
) -> Result<(f64, f64), SfdError> {
    if eps.is_nan() || eps < 0.0 {
        return Err(SfdError::Eccentricity { eps });
    }
    let e = eps * geom.clearance_m;
    // Journal on the +x axis moving along +y: F_x is radial, F_y tangential.
    let f = pi_film_force_n(geom, mu_pa_s, [e, 0.0], [0.0, e * whirl_rad_s])?;
    Ok((f[0], f[1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom() -> SfdGeometry {
        SfdGeometry::new(0.0455, 0.016, 0.001).unwrap()
    }

    /// Deterministic uniform numbers in [0, 1) (splitmix64), so the random-state tests are reproducible.
    struct SplitMix(u64);
    impl SplitMix {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.next()
        }
        /// Random journal state: eccentricity ratio in `eps_range`, any angle, velocity components in `+-v_max`.
        fn state(&mut self, g: &SfdGeometry, eps_range: (f64, f64), v_max: f64) -> (f64, [f64; 2], [f64; 2]) {
            let eps = self.range(eps_range.0, eps_range.1);
            let phi = self.range(-PI, PI);
            let e = eps * g.clearance_m;
            let vel = [self.range(-v_max, v_max), self.range(-v_max, v_max)];
            (eps, [e * phi.cos(), e * phi.sin()], vel)
        }
    }

    /// 10-point Gauss-Legendre nodes and weights on [-1, 1].
    const GL_X: [f64; 5] = [
        0.148_874_338_981_631_2,
        0.433_395_394_129_247_2,
        0.679_409_568_299_024_4,
        0.865_063_366_688_984_5,
        0.973_906_528_517_171_7,
    ];
    const GL_W: [f64; 5] = [
        0.295_524_224_714_752_9,
        0.269_266_719_309_996_4,
        0.219_086_362_515_982,
        0.149_451_349_150_580_6,
        0.066_671_344_308_688_1,
    ];

    fn gauss(a: f64, b: f64, panels: usize, mut f: impl FnMut(f64) -> f64) -> f64 {
        let h = (b - a) / panels as f64;
        let mut s = 0.0;
        for p in 0..panels {
            let m = a + (p as f64 + 0.5) * h;
            for (x, w) in GL_X.iter().zip(GL_W) {
                s += w * (f(m + 0.5 * h * x) + f(m - 0.5 * h * x));
            }
        }
        0.5 * h * s
    }

    /// Independent truth: integrate the positive part of the Reynolds pressure over the journal surface in the
    /// fixed frame (angle alpha from +x, both axial and circumferential directions numerically). The film ends are
    /// located by sign changes of the pressure on a grid and bisection, not from the closed form.
    fn quadrature_force(g: &SfdGeometry, mu: f64, pos: [f64; 2], vel: [f64; 2]) -> [f64; 2] {
        let (c, l, r) = (g.clearance_m, g.length_m, g.radius_m);
        // Squeeze rate of the gap at alpha: h = c - x cos - y sin.
        let hdot = |a: f64| -vel[0] * a.cos() - vel[1] * a.sin();
        let h = |a: f64| c - pos[0] * a.cos() - pos[1] * a.sin();
        // Pressure at (alpha, z) from the short-bearing Reynolds solution, cavitated to 0.
        let p = |a: f64, z: f64| (6.0 * mu / h(a).powi(3) * hdot(a) * (z * z - l * l / 4.0)).max(0.0);
        let grid = 720;
        let mut cuts = vec![0.0];
        for i in 0..grid {
            let (a0, a1) = (2.0 * PI * i as f64 / grid as f64, 2.0 * PI * (i + 1) as f64 / grid as f64);
            if (hdot(a0) < 0.0) != (hdot(a1) < 0.0) {
                let (mut lo, mut hi) = (a0, a1);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if (hdot(mid) < 0.0) == (hdot(lo) < 0.0) {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                cuts.push(0.5 * (lo + hi));
            }
        }
        cuts.push(2.0 * PI);
        let mut f = [0.0; 2];
        for w in cuts.windows(2) {
            for (k, fk) in f.iter_mut().enumerate() {
                // Force on the journal: pressure pushes along the inward normal -n(alpha).
                *fk += -r
                    * gauss(w[0], w[1], 40, |a| {
                        let dir = if k == 0 { a.cos() } else { a.sin() };
                        dir * gauss(-l / 2.0, l / 2.0, 1, |z| p(a, z))
                    });
            }
        }
        f
    }

    /// The errata's literal recipe: gamma(theta) continuous on (-2 pi, 2 pi), theta_1 reduced to [-pi, pi).
    fn literal_integrals(eps: f64, theta_1: f64) -> FilmIntegrals {
        let t1 = (theta_1 + PI).rem_euclid(2.0 * PI) - PI;
        let gamma = |t: f64| 2.0 * ((1.0 - eps).sqrt() * (t / 2.0).sin()).atan2((1.0 + eps).sqrt() * (t / 2.0).cos());
        let q = (1.0 - eps * eps).sqrt();
        let br = |f: &dyn Fn(f64) -> f64| f(gamma(t1 + PI)) - f(gamma(t1));
        FilmIntegrals {
            i20: br(&|g| g / 2.0 - (2.0 * g).sin() / 4.0) / q.powi(3),
            i11: br(&|g| g.sin().powi(2) / 2.0 + eps * g.cos()) / q.powi(4),
            i02: br(&|g| (0.5 + eps * eps) * g + (2.0 * g).sin() / 4.0 - 2.0 * eps * g.sin()) / q.powi(5),
        }
    }

    #[test]
    fn integrals_match_literal_sommerfeld_recipe_and_quadrature() {
        let mut rng = SplitMix(7);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            let eps = rng.range(0.0, 0.95);
            let t1 = rng.range(-7.0, 7.0);
            let a = film_integrals(eps, t1);
            let b = literal_integrals(eps, t1);
            let w = |i: usize, j: usize, t: f64| {
                t.sin().powi(i as i32) * t.cos().powi(j as i32) / (1.0 + eps * t.cos()).powi(3)
            };
            let qd = [(2, 0), (1, 1), (0, 2)].map(|(i, j)| gauss(t1, t1 + PI, 200, |t| w(i, j, t)));
            let scale = a.i20.abs().max(a.i02.abs());
            for (x, (y, z)) in [a.i20, a.i11, a.i02].into_iter().zip([b.i20, b.i11, b.i02].into_iter().zip(qd)) {
                worst = worst.max((x - y).abs() / scale).max((x - z).abs() / scale);
            }
        }
        assert!(worst < 1e-11, "closed-form integrals vs literal recipe / quadrature: {worst:e}");
        eprintln!("film integrals vs literal recipe / quadrature: worst relative error {worst:e}");
    }

    #[test]
    fn integral_derivatives_match_central_differences() {
        let mut rng = SplitMix(29);
        for k in 0..2000 {
            // the centre and everything out to 0.95, every film region (nearer the wall the closed form's own rounding
            // swamps any finite difference of it: the known answer below covers that)
            let eps = if k == 0 { 0.0 } else { rng.range(0.0, 0.95) };
            let t1 = rng.range(-7.0, 7.0);
            let (c, s) = (t1.cos(), t1.sin());
            let ii = film_integrals_cs(eps, c, s);
            let d = film_integrals_deps(eps, c, s, &ii);
            // five-point central difference: a step large enough that the closed form's rounding (which grows
            // toward the wall) stays small beside it, its truncation error fourth order
            let h = 1e-3 * (1.0 - eps);
            let at = |e: f64| {
                let v = film_integrals_cs(e, c, s);
                [v.i20, v.i11, v.i02]
            };
            let (m2, m1, p1, p2) = (at(eps - 2.0 * h), at(eps - h), at(eps + h), at(eps + 2.0 * h));
            let want: [f64; 3] = core::array::from_fn(|i| (m2[i] - 8.0 * m1[i] + 8.0 * p1[i] - p2[i]) / (12.0 * h));
            let got = [d.i20, d.i11, d.i02];
            let scale = want.iter().fold(0.0f64, |m, q| m.max(q.abs()));
            for (w, g) in want.iter().zip(got) {
                assert!((w - g).abs() <= 1e-7 * scale, "eps {eps} theta_1 {t1}: {got:?} vs {want:?}");
            }
        }
        // next to the wall, against the derivatives of the same closed form in 50-digit arithmetic (mpmath)
        let (eps, t1) = (0.9945165741350145f64, -1.206659471369254f64);
        let ii = film_integrals_cs(eps, t1.cos(), t1.sin());
        let d = film_integrals_deps(eps, t1.cos(), t1.sin(), &ii);
        let want = [0.278_983_317_623_656_6, -0.185_899_870_432_048_6, -0.290_633_740_497_963_6];
        for (w, g) in want.iter().zip([d.i20, d.i11, d.i02]) {
            assert!((w - g).abs() <= 1e-8 * w.abs(), "{g} vs {w}");
        }
    }

    #[test]
    fn force_matches_pressure_quadrature_over_random_states() {
        let g = geom();
        let mut rng = SplitMix(2026);
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let (_, pos, vel) = rng.state(&g, (0.02, 0.85), 0.05);
            let mu = rng.range(0.01, 0.6);
            let f = pi_film_force_n(&g, mu, pos, vel).unwrap();
            let q = quadrature_force(&g, mu, pos, vel);
            let rel = (f[0] - q[0]).hypot(f[1] - q[1]) / q[0].hypot(q[1]);
            worst = worst.max(rel);
        }
        assert!(worst < 1e-6, "pi-film force vs pressure quadrature: worst relative error {worst:e}");
        eprintln!("pi-film vs quadrature: worst relative error {worst:e}");
    }

    #[test]
    fn circular_whirl_equals_corrected_eqs_5_and_6() {
        let g = geom();
        let mu = 0.061;
        let (r, l, c) = (g.radius_m, g.length_m, g.clearance_m);
        for eps in [0.1, 0.25, 0.5, 0.8] {
            for w in [104.72, -104.72, 37.0] {
                let (fr, ft) = circular_force_rt_n(&g, mu, eps, w).unwrap();
                let fr_ref = -2.0 * mu * w.abs() * r * l.powi(3) * eps * eps / (c * c * (1.0 - eps * eps).powi(2));
                let ft_ref = -PI * mu * w * r * l.powi(3) * eps / (2.0 * c * c * (1.0 - eps * eps).powf(1.5));
                assert!((fr - fr_ref).abs() <= 1e-12 * fr_ref.abs(), "F_r eps={eps} w={w}: {fr} vs {fr_ref}");
                assert!((ft - ft_ref).abs() <= 1e-12 * ft_ref.abs(), "F_t eps={eps} w={w}: {ft} vs {ft_ref}");
            }
        }
        // Rotated orbit position: the same magnitudes, rotated with the journal (errata section 3 projection).
        let (eps, w, phi): (f64, f64, f64) = (0.4, 104.72, 2.2);
        let e = eps * c;
        let f =
            pi_film_force_n(&g, mu, [e * phi.cos(), e * phi.sin()], [-e * w * phi.sin(), e * w * phi.cos()]).unwrap();
        let (fr, ft) = circular_force_rt_n(&g, mu, eps, w).unwrap();
        assert!((f[0] - (fr * phi.cos() - ft * phi.sin())).abs() < 1e-12 * fr.hypot(ft));
        assert!((f[1] - (fr * phi.sin() + ft * phi.cos())).abs() < 1e-12 * fr.hypot(ft));
    }

    #[test]
    fn force_never_supplies_power() {
        let g = geom();
        let mut rng = SplitMix(99);
        for _ in 0..20_000 {
            let (eps, pos, vel) = rng.state(&g, (0.0, 0.98), 1.0);
            let ev = pi_film_eval(&g, 0.3, pos, vel).unwrap();
            let f = ev.force_n;
            let power = f[0] * vel[0] + f[1] * vel[1];
            assert!(power <= 0.0, "power {power} > 0 at eps {eps}");
            // Tangential power for pure whirl is never positive either.
            let (_, ft) = circular_force_rt_n(&g, 0.3, eps, vel[0] * 300.0).unwrap();
            assert!(ft * vel[0] <= 0.0);
            // dF/dv is symmetric negative semi-definite and F = (dF/dv) v (degree-1 homogeneity in v).
            let j = ev.dforce_dvel_ns_m;
            assert!(
                j[0][0] <= 0.0 && j[1][1] <= 0.0 && j[0][0] * j[1][1] - j[0][1] * j[1][0] >= -1e-9 * j[0][0] * j[1][1]
            );
            for k in 0..2 {
                let fv = j[k][0] * vel[0] + j[k][1] * vel[1];
                assert!((fv - f[k]).abs() <= 1e-9 * f[0].hypot(f[1]));
            }
        }
    }

    /// Central-difference Jacobian of `f` at `at`, step `h` (row = output component, column = input component).
    fn central_jacobian(f: impl Fn([f64; 2]) -> [f64; 2], at: [f64; 2], h: f64) -> [[f64; 2]; 2] {
        let mut j = [[0.0; 2]; 2];
        for col in 0..2 {
            let (mut p, mut m) = (at, at);
            p[col] += h;
            m[col] -= h;
            let (fp, fm) = (f(p), f(m));
            for (row, jr) in j.iter_mut().enumerate() {
                jr[col] = (fp[row] - fm[row]) / (2.0 * h);
            }
        }
        j
    }

    #[test]
    fn velocity_jacobian_matches_finite_differences() {
        let g = geom();
        let mut rng = SplitMix(5);
        for _ in 0..200 {
            let (_, pos, vel) = rng.state(&g, (0.05, 0.9), 0.1);
            let j = pi_film_eval(&g, 0.1, pos, vel).unwrap().dforce_dvel_ns_m;
            let fd_j = central_jacobian(|v| pi_film_force_n(&g, 0.1, pos, v).unwrap(), vel, 1e-7);
            for col in 0..2 {
                for row in 0..2 {
                    let fd = fd_j[row][col];
                    assert!(
                        (fd - j[row][col]).abs() <= 1e-5 * j[0][0].abs().max(j[1][1].abs()),
                        "{fd} vs {}",
                        j[row][col]
                    );
                }
            }
        }
    }

    #[test]
    fn position_jacobian_matches_finite_differences() {
        let g = geom();
        let mut rng = SplitMix(17);
        for _ in 0..500 {
            let (eps, pos, vel) = rng.state(&g, (0.02, 0.95), 0.1);
            let ev = pi_film_eval(&g, 0.1, pos, vel).unwrap();
            let j = pi_film_position_jacobian(&g, 0.1, vel, &ev).unwrap();
            let scale = j.iter().flatten().fold(0.0f64, |m, q| m.max(q.abs()));
            // central differences, the step well inside the distance to the wall
            let h = 1e-6 * (1.0 - eps) * g.clearance_m;
            let fd_j = central_jacobian(|p| pi_film_force_n(&g, 0.1, p, vel).unwrap(), pos, h);
            for col in 0..2 {
                for row in 0..2 {
                    let fd = fd_j[row][col];
                    assert!((fd - j[row][col]).abs() <= 1e-5 * scale, "{fd} vs {} (scale {scale})", j[row][col]);
                }
            }
        }
        let ev = pi_film_eval(&g, 0.1, [0.0, 0.0], [0.01, 0.0]).unwrap();
        assert!(pi_film_position_jacobian(&g, 0.1, [0.01, 0.0], &ev).is_none());
    }

    #[test]
    fn centred_limit_is_isotropic_viscous() {
        let g = geom();
        let mu = 0.061;
        let c0 = PI * mu * g.radius_m * g.length_m.powi(3) / (2.0 * g.clearance_m.powi(3));
        assert!((g.centred_damping_ns_m(mu) - 17.857_516_359_758_787).abs() < 1e-9);
        for vel in [[0.01, 0.0], [-0.003, 0.02], [0.0, -1.0]] {
            let f = pi_film_force_n(&g, mu, [0.0, 0.0], vel).unwrap();
            for k in 0..2 {
                assert!((f[k] + c0 * vel[k]).abs() <= 1e-13 * c0 * vel[0].hypot(vel[1]));
            }
            // Continuity into the centre: a tiny offset changes the force by O(eps).
            let f2 = pi_film_force_n(&g, mu, [1e-12, -2e-12], vel).unwrap();
            assert!((f2[0] - f[0]).hypot(f2[1] - f[1]) <= 1e-8 * c0 * vel[0].hypot(vel[1]));
        }
        assert_eq!(pi_film_force_n(&g, mu, [1e-4, 0.0], [0.0, 0.0]).unwrap(), [0.0, 0.0]);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let g = geom();
        assert!(matches!(pi_film_force_n(&g, 0.1, [0.001, 0.0], [0.0, 0.1]), Err(SfdError::Eccentricity { .. })));
        assert!(matches!(pi_film_force_n(&g, 0.1, [f64::NAN, 0.0], [0.0, 0.1]), Err(SfdError::Eccentricity { .. })));
        assert!(matches!(pi_film_force_n(&g, -0.1, [0.0, 0.0], [0.0, 0.1]), Err(SfdError::Viscosity { .. })));
        assert!(matches!(pi_film_force_n(&g, 0.1, [0.0, 0.0], [f64::INFINITY, 0.1]), Err(SfdError::Velocity)));
        assert!(matches!(SfdGeometry::new(0.04, 0.0, 1e-3), Err(SfdError::Geometry { field: "length_m", .. })));
    }
}
