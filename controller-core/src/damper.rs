//! MRSFD film force per unit viscosity (`B_MRSFD`), f32.
//!
//! Short-bearing, pi-film (cavitated half film), circular centred whirl: the paper's Eqs. 5-6 with the errata applied
//! (`errata.md` sections 2-3):
//!
//! - `B_r = -2 |omega| R l^3 eps^2 / (c^2 (1 - eps^2)^2)` (Eq. 5, signed: always centring),
//! - `B_t = -pi omega R l^3 eps / (2 c^2 (1 - eps^2)^(3/2))` (Eq. 6 halved, signed: opposes the whirl),
//! - `F_x = F_r cos(phi) - F_t sin(phi)`, `F_y = F_r sin(phi) + F_t cos(phi)` (a proper rotation),
//! - `omega = phi_dot = (x y' - y x') / (x^2 + y^2)`, the instantaneous precession rate, not the spin.
//!
//! Eqs. 5-6 integrate over `theta in (pi, 2 pi)`, which is the positive-pressure film only for forward whirl. For
//! backward whirl the film is the other half, which flips `B_t` with `omega` but leaves `B_r` centring: hence
//! `|omega|` in `B_r` (the same as the general pi-film model of `errata.md` section 4 for a circular orbit).
//!
//! With `k = R l^3 / c^3` and `I11 = 2 eps / (1 - eps^2)^2`, `I20 = pi / (2 (1 - eps^2)^(3/2))` (the film integrals of
//! the errata, circular case) the force is `F = -k c (|omega| I11 [x, y] + omega I20 [-y, x]) / c`, written with
//! the displacement scaled by the clearance. That form has no `1/e` apart from the whirl rate itself, which is why it is
//! used: the rotation never divides by a tiny eccentricity.
//!
//! Guards, chosen because the paper is silent:
//! - `eps < EPS_SMALL`: the whirl direction is undefined. The force is the exact `eps -> 0` limit of the general
//!   pi-film model (`errata.md` section 4), `F = -(pi/2) k v`, i.e. the small-motion damper `c0 = pi mu R l^3 / (2
//!   c^3)` per unit viscosity.
//! - `eps > EPS_MAX`: the film integrals diverge as `eps -> 1` (journal touching the housing). They are evaluated at
//!   `EPS_MAX` on the same radial line, so the force stays finite and keeps its direction.
//! - any non-finite input, or a force that overflows `f32`: zero (the supervisor reports such measurements; the
//!   model must not turn them into NaN).

use core::f32::consts::{FRAC_PI_2, PI};

use crate::{check_positive, ParamError};

/// Below this eccentricity ratio the whirl direction is not resolved and the isotropic `eps -> 0` limit is used.
pub const EPS_SMALL: f32 = 1.0e-4;
/// Above this eccentricity ratio the film integrals are evaluated at `EPS_MAX` (see the module doc).
pub const EPS_MAX: f32 = 0.95;

/// Damper geometry (SI).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SfdGeometry {
    /// Journal radius `R` (half the mean diameter), m.
    pub radius_m: f32,
    /// Film length `l`, m.
    pub length_m: f32,
    /// Radial clearance `c`, m.
    pub clearance_m: f32,
}

impl SfdGeometry {
    /// The default damper of the paper's Table 2: `R = 0.0455 m`, `l = 0.016 m`, `c = 0.001 m`.
    pub const PAPER: SfdGeometry = SfdGeometry { radius_m: 0.0455, length_m: 0.016, clearance_m: 0.001 };

    /// Checks that every dimension is finite and positive.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_positive("radius_m", self.radius_m)?;
        check_positive("length_m", self.length_m)?;
        check_positive("clearance_m", self.clearance_m)
    }

    /// `k = R l^3 / c^3` in m: the scale of every film force (force = viscosity * k * velocity * integral).
    pub fn film_scale_m(&self) -> f32 {
        let l_over_c = self.length_m / self.clearance_m;
        self.radius_m * l_over_c * l_over_c * l_over_c
    }

    /// Small-motion damping per unit viscosity, `pi R l^3 / (2 c^3)` in (N s/m)/(Pa s) = m.
    pub fn c0_per_viscosity_m(&self) -> f32 {
        FRAC_PI_2 * self.film_scale_m()
    }
}

impl Default for SfdGeometry {
    fn default() -> Self {
        Self::PAPER
    }
}

/// The film integrals `(eps I11, eps I20)` of the circular pi-film at `eps` clamped to `[0, EPS_MAX]`.
fn film_integrals(eps: f32) -> (f32, f32) {
    let e = eps.clamp(0.0, EPS_MAX);
    let d = 1.0 - e * e;
    let i11 = 2.0 * e / (d * d);
    let i20 = PI / (2.0 * d * crate::fmath::sqrt(d));
    (i11, i20)
}

/// Signed radial and tangential film force per unit viscosity `(B_r, B_t)` in N/(Pa s), corrected Eqs. 5-6.
///
/// `eps` is the eccentricity ratio `e / c` (clamped to `[0, EPS_MAX]`), `whirl_rad_s` the precession rate (positive
/// = forward, in the spin direction). `B_r` is negative (centring) for either whirl direction, `B_t` opposes the
/// whirl (negative for forward whirl). Non-finite input gives zero.
pub fn radial_tangential_per_viscosity(geom: &SfdGeometry, eps: f32, whirl_rad_s: f32) -> (f32, f32) {
    if !(eps.is_finite() && whirl_rad_s.is_finite()) {
        return (0.0, 0.0);
    }
    let e = eps.clamp(0.0, EPS_MAX);
    let (i11, i20) = film_integrals(e);
    let scale = -geom.film_scale_m() * geom.clearance_m * e;
    finite_pair(scale * whirl_rad_s.abs() * i11, scale * whirl_rad_s * i20)
}

fn finite_pair(a: f32, b: f32) -> (f32, f32) {
    if a.is_finite() && b.is_finite() {
        (a, b)
    } else {
        (0.0, 0.0)
    }
}

/// Where the damper journal is and how it precesses, derived once from position and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Kinematics {
    /// Eccentricity ratio `e / c` (not clamped).
    pub eps: f32,
    /// Precession rate `phi_dot`, rad/s; 0 when `eps < EPS_SMALL`.
    pub whirl_rad_s: f32,
    /// Unit vector along the displacement `[cos phi, sin phi]`; `[0, 0]` when `eps < EPS_SMALL`.
    pub e_r: [f32; 2],
}

impl Kinematics {
    /// Kinematics of the journal at `pos_m` moving with `vel_m_s`; `None` for non-finite input.
    pub fn new(geom: &SfdGeometry, pos_m: [f32; 2], vel_m_s: [f32; 2]) -> Option<Self> {
        let [x, y] = pos_m;
        let [vx, vy] = vel_m_s;
        if !(x.is_finite() && y.is_finite() && vx.is_finite() && vy.is_finite()) {
            return None;
        }
        // Scaling by the clearance first keeps the squares near 1e-2 instead of 1e-8.
        let xn = x / geom.clearance_m;
        let yn = y / geom.clearance_m;
        let eps2 = xn * xn + yn * yn;
        let eps = crate::fmath::sqrt(eps2);
        if !eps.is_finite() {
            return None;
        }
        if eps < EPS_SMALL {
            return Some(Kinematics { eps, whirl_rad_s: 0.0, e_r: [0.0, 0.0] });
        }
        let whirl = (xn * vy - yn * vx) / (geom.clearance_m * eps2);
        if !whirl.is_finite() {
            return None;
        }
        Some(Kinematics { eps, whirl_rad_s: whirl, e_r: [xn / eps, yn / eps] })
    }

    /// Rotates signed radial/tangential components into the fixed frame: `F = F_r e_r + F_t e_t`.
    pub fn to_xy(&self, radial: f32, tangential: f32) -> [f32; 2] {
        let [c, s] = self.e_r;
        [radial * c - tangential * s, radial * s + tangential * c]
    }
}

/// `B_MRSFD`: film force per unit viscosity at the damper node in the fixed frame, `[F_x, F_y]` in N/(Pa s).
///
/// Circular-orbit model with the instantaneous precession rate as the whirl (the corrected Eqs. 5-6, properly
/// rotated); see the module doc for the guards at small and large eccentricity. Multiply by the plastic viscosity to
/// get the force on the journal.
pub fn force_per_viscosity_xy(geom: &SfdGeometry, pos_m: [f32; 2], vel_m_s: [f32; 2]) -> [f32; 2] {
    force_per_viscosity_of(geom, Kinematics::new(geom, pos_m, vel_m_s).as_ref(), vel_m_s)
}

/// [`force_per_viscosity_xy`] from the kinematics [`Kinematics::new`] gave for the same position and `vel_m_s`:
/// for a caller that keeps them as well (the law input), so they are computed once.
pub fn force_per_viscosity_of(geom: &SfdGeometry, kin: Option<&Kinematics>, vel_m_s: [f32; 2]) -> [f32; 2] {
    let Some(kin) = kin else {
        return [0.0, 0.0];
    };
    let f = if kin.eps < EPS_SMALL {
        let c0 = -geom.c0_per_viscosity_m();
        [c0 * vel_m_s[0], c0 * vel_m_s[1]]
    } else {
        let (br, bt) = radial_tangential_per_viscosity(geom, kin.eps, kin.whirl_rad_s);
        kin.to_xy(br, bt)
    };
    if f[0].is_finite() && f[1].is_finite() {
        f
    } else {
        [0.0, 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: SfdGeometry = SfdGeometry::PAPER;
    const MU_F: f64 = 0.061;

    /// Composite Simpson quadrature in f64, independent of the closed forms above.
    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            let w = if i % 2 == 1 { 4.0 } else { 2.0 };
            s += w * f(a + i as f64 * h);
        }
        s * h / 3.0
    }

    /// Signed forces of the circular pi-film by direct quadrature of the paper's pressure (Eq. 4, Newtonian branch)
    /// where it is positive (the film; theta in (pi, 2 pi) for forward whirl), z in (-l/2, l/2), whirling frame.
    fn quadrature_force(eps: f64, omega: f64) -> (f64, f64) {
        let (r, l, c) = (G.radius_m as f64, G.length_m as f64, G.clearance_m as f64);
        // int (z^2 - l^2/4) dz over the length = -l^3/6
        let zint = -l * l * l / 6.0;
        let p = |th: f64| 6.0 * omega * eps * th.sin() / (c * c * (1.0 + eps * th.cos()).powi(3)) * zint;
        let pi = std::f64::consts::PI;
        let (a, b) = if omega >= 0.0 { (pi, 2.0 * pi) } else { (0.0, pi) };
        // the pressure is >= 0 on exactly this half; check that, then integrate it there
        let mid = 0.5 * (a + b);
        assert!(p(mid) > 0.0 && p(mid + pi) < 0.0);
        let fr = r * simpson(|th| p(th) * th.cos(), a, b, 4000);
        let ft = r * simpson(|th| p(th) * th.sin(), a, b, 4000);
        (fr, ft)
    }

    #[test]
    fn c_eq_small_eccentricity_matches_closed_form() {
        // c_eq = pi mu R L^3 / (2 c^3 (1-eps^2)^1.5) = 17.8575 N s/m at eps -> 0 for the default damper.
        let closed = std::f64::consts::PI * MU_F * 0.0455 * 0.016f64.powi(3) / (2.0 * 0.001f64.powi(3));
        assert!((closed - 17.857516).abs() < 1e-5);
        let omega = 104.72f32;
        for &eps in &[1.0e-3f32, 0.01, 0.3] {
            let (_, bt) = radial_tangential_per_viscosity(&G, eps, omega);
            let e_m = eps * G.clearance_m;
            let c_eq = -bt * MU_F as f32 / (e_m * omega);
            let expect = closed / (1.0 - (eps as f64).powi(2)).powf(1.5);
            assert!(((c_eq as f64) - expect).abs() < 1e-4 * expect, "eps {eps}: {c_eq} vs {expect}");
        }
        assert!((MU_F as f32 * G.c0_per_viscosity_m() - 17.857516).abs() < 1e-3);
    }

    #[test]
    fn eq5_and_halved_eq6_against_pressure_quadrature() {
        for &eps in &[0.05f32, 0.1, 0.25, 0.5, 0.8, 0.9] {
            for &omega in &[104.72f32, -50.0] {
                let (br, bt) = radial_tangential_per_viscosity(&G, eps, omega);
                let (qr, qt) = quadrature_force(eps as f64, omega as f64);
                assert!(((br as f64) - qr).abs() <= 2e-5 * qr.abs() + 1e-9, "eps {eps} br {br} quad {qr}");
                assert!(((bt as f64) - qt).abs() <= 2e-5 * qt.abs() + 1e-9, "eps {eps} bt {bt} quad {qt}");
                // the literal Eq. 6 is twice the corrected one
                let (r, l, c, e, w) = (0.0455f64, 0.016f64, 0.001f64, eps as f64, omega as f64);
                let eq6 = std::f64::consts::PI * w * r * l.powi(3) / (c * c) * e / (1.0 - e * e).powf(1.5);
                assert!((qt.abs() / eq6.abs() - 0.5).abs() < 1e-6);
                let eq5 = 2.0 * w * r * l.powi(3) / (c * c) * e * e / (1.0 - e * e).powi(2);
                assert!((qr.abs() / eq5.abs() - 1.0).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn forward_whirl_components_are_negative() {
        let (br, bt) = radial_tangential_per_viscosity(&G, 0.3, 100.0);
        assert!(br < 0.0 && bt < 0.0);
        // backward whirl: still centring, tangential flips to oppose the (backward) whirl
        let (br2, bt2) = radial_tangential_per_viscosity(&G, 0.3, -100.0);
        assert!(br2 == br && bt2 == -bt);
    }

    /// Circular orbit state at angle `phi`, radius `eps c`, whirl `omega`.
    fn orbit(eps: f32, phi: f32, omega: f32) -> ([f32; 2], [f32; 2]) {
        let e = eps * G.clearance_m;
        let (s, c) = libm::sincosf(phi);
        ([e * c, e * s], [-e * omega * s, e * omega * c])
    }

    #[test]
    fn rotation_is_proper_and_force_dissipates() {
        for k in 0..24 {
            let phi = k as f32 * 0.27 - 3.0;
            for &omega in &[104.72f32, -80.0, 5.0] {
                let (p, v) = orbit(0.2, phi, omega);
                let f = force_per_viscosity_xy(&G, p, v);
                let (br, bt) = radial_tangential_per_viscosity(&G, 0.2, omega);
                let (s, c) = libm::sincosf(phi);
                // projections back on e_r and e_t recover the signed components
                let fr = f[0] * c + f[1] * s;
                let ft = -f[0] * s + f[1] * c;
                assert!((fr - br).abs() <= 1e-4 * br.abs().max(1e-6), "phi {phi}: {fr} vs {br}");
                assert!((ft - bt).abs() <= 1e-4 * bt.abs(), "phi {phi}: {ft} vs {bt}");
                // power on the journal is negative: the film only dissipates
                let power = f[0] * v[0] + f[1] * v[1];
                assert!(power < 0.0, "phi {phi} omega {omega}: power {power}");
                // and its magnitude is |B_t| e |omega| (the radial part does no work on a circle)
                let expect = bt.abs() * 0.2 * G.clearance_m * omega.abs();
                assert!((power.abs() - expect).abs() <= 1e-4 * expect);
            }
        }
    }

    #[test]
    fn whirl_rate_is_precession_not_speed() {
        // same position, same tangential velocity plus a radial velocity: the circular model ignores the radial part
        let (p, v) = orbit(0.3, 0.7, 60.0);
        let k = Kinematics::new(&G, p, v).unwrap();
        assert!((k.whirl_rad_s - 60.0).abs() < 1e-3);
        let vr = [v[0] + 0.01 * k.e_r[0], v[1] + 0.01 * k.e_r[1]];
        let f1 = force_per_viscosity_xy(&G, p, v);
        let f2 = force_per_viscosity_xy(&G, p, vr);
        assert!((f1[0] - f2[0]).abs() < 1e-3 * f1[0].abs().max(1.0));
        assert!((f1[1] - f2[1]).abs() < 1e-3 * f1[1].abs().max(1.0));
    }

    #[test]
    fn small_eccentricity_uses_isotropic_limit_and_is_continuous_tangentially() {
        let v = [0.003f32, -0.002];
        let f0 = force_per_viscosity_xy(&G, [0.0, 0.0], v);
        let c0 = G.c0_per_viscosity_m();
        assert!((f0[0] + c0 * v[0]).abs() < 1e-5 && (f0[1] + c0 * v[1]).abs() < 1e-5);
        // just above EPS_SMALL on a circular orbit, |F| -> c0 |v| (I11 -> 0, I20 -> pi/2)
        let (p, vv) = orbit(2.0 * EPS_SMALL, 0.4, 100.0);
        let f = force_per_viscosity_xy(&G, p, vv);
        let speed = libm::hypotf(vv[0], vv[1]);
        assert!((libm::hypotf(f[0], f[1]) - c0 * speed).abs() < 1e-3 * c0 * speed);
    }

    #[test]
    fn eccentricity_near_one_stays_finite_and_bounded() {
        let (_, bt_max) = radial_tangential_per_viscosity(&G, EPS_MAX, 100.0);
        for &eps in &[0.94f32, 0.95, 0.999, 1.0, 1.5, 1e6] {
            let (br, bt) = radial_tangential_per_viscosity(&G, eps, 100.0);
            assert!(br.is_finite() && bt.is_finite() && bt >= bt_max);
            let (p, v) = orbit(eps.min(1e3), 1.0, 100.0);
            let f = force_per_viscosity_xy(&G, p, v);
            assert!(f[0].is_finite() && f[1].is_finite());
        }
        // monotone magnitude up to the clamp
        let mut last = 0.0f32;
        for i in 1..=95 {
            let (_, bt) = radial_tangential_per_viscosity(&G, i as f32 * 0.01, 100.0);
            assert!(bt.abs() > last);
            last = bt.abs();
        }
    }

    #[test]
    fn non_finite_input_gives_zero() {
        let nan = f32::NAN;
        assert_eq!(radial_tangential_per_viscosity(&G, nan, 1.0), (0.0, 0.0));
        assert_eq!(radial_tangential_per_viscosity(&G, 0.2, f32::INFINITY), (0.0, 0.0));
        assert_eq!(force_per_viscosity_xy(&G, [nan, 0.0], [0.0, 0.0]), [0.0, 0.0]);
        assert_eq!(force_per_viscosity_xy(&G, [1e-4, 0.0], [0.0, f32::NEG_INFINITY]), [0.0, 0.0]);
        // a finite but absurd velocity overflows: zero rather than inf
        assert_eq!(force_per_viscosity_xy(&G, [1e-4, 0.0], [0.0, 3e38]), [0.0, 0.0]);
    }

    #[test]
    fn geometry_validation_names_the_field() {
        let mut g = G;
        assert!(g.validate().is_ok());
        g.clearance_m = 0.0;
        assert_eq!(g.validate().unwrap_err().field, "clearance_m");
        g = G;
        g.length_m = f32::NAN;
        assert_eq!(g.validate().unwrap_err().field, "length_m");
    }
}
