//! Checks of the f32 math functions the core uses, over the ranges it uses them, against f64.
//!
//! The core calls `libm::sqrtf` and `crate::fmath::{sincos, hypot, exp2, pow, atan2}` (f32 only: `libm`'s `sincosf` and
//! `hypotf` compute in f64, soft-float on the MCU), the same code on the host and on the MCU. `micromath`
//! was evaluated over the same ranges and is not used (these tests print both; measured maximum relative errors):
//! - `sqrt` on eps^2, 1 - eps^2 and rho: libm 6.0e-8, micromath 6.1e-2 (the film force's `(1 - eps^2)^(3/2)` and
//!   the radius of the y-laws would be off by up to 6 %);
//! - `sin`/`cos` of the per-step unbalance rotation angle (1e-6 .. 0.15 rad): libm 5.8e-8, micromath 1.1e-1, and
//!   `|R| - 1` = 8e-5 per step, i.e. the unbalance estimate would grow by ~0.8 per second of prediction;
//! - `exp` of membership exponents on [-87, 0]: libm 6.3e-8, micromath 2.4e-3 (the core evaluates its weights in
//!   base two, `fmath::exp2`, checked in ulp below).

use micromath::F32Ext;

fn log_space(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..=n).map(move |i| lo * (hi / lo).powf(i as f64 / n as f64))
}

fn rel(a: f32, b: f64) -> f64 {
    ((a as f64) - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn sqrt_over_eccentricity_and_radius_ranges() {
    let (mut lib, mut micro) = (0.0f64, 0.0f64);
    // eps^2 from EPS_SMALL^2 to 1, 1 - eps^2 from 1 - EPS_MAX^2, rho from (0.1 um)^2 to (2 mm)^2
    for v in log_space(1e-8, 1.0, 4000).chain(log_space(0.0975, 1.0, 500)).chain(log_space(1e-14, 4e-6, 4000)) {
        let x = v as f32;
        let truth = (x as f64).sqrt();
        lib = lib.max(rel(libm::sqrtf(x), truth));
        micro = micro.max(rel(F32Ext::sqrt(x), truth));
    }
    std::println!("sqrt max rel error: libm {lib:.2e}, micromath {micro:.2e}");
    assert!(lib <= 6e-8, "libm sqrtf must be correctly rounded: {lib}");
    assert!(micro > 1e-3, "if micromath became exact, reconsider using it: {micro}");
}

#[test]
fn sincos_over_the_per_step_rotation_angle() {
    let (mut lib, mut micro, mut norm_lib, mut norm_micro) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    // Omega T from 1e-6 rad to 1500 rad/s * 100 us
    for a in log_space(1e-6, 0.15, 4000) {
        let x = a as f32;
        let t = x as f64;
        let (s, c) = crate::fmath::sincos(x);
        lib = lib.max(rel(s, t.sin())).max(rel(c, t.cos()));
        norm_lib = norm_lib.max(((s as f64).hypot(c as f64) - 1.0).abs());
        let (ms, mc) = (F32Ext::sin(x), F32Ext::cos(x));
        micro = micro.max(rel(ms, t.sin())).max(rel(mc, t.cos()));
        norm_micro = norm_micro.max(((ms as f64).hypot(mc as f64) - 1.0).abs());
    }
    std::println!(
        "sin/cos max rel error: fmath {lib:.2e} (|R|-1 {norm_lib:.1e}), micromath {micro:.2e} (|R|-1 {norm_micro:.1e})"
    );
    assert!(lib <= 1.2e-7 && norm_lib <= 1.2e-7);
    // the observer corrects a drift of |R|-1 per step; 1e-7 x 1e4 steps/s is a 0.1 %/s bias at most
}

#[test]
fn exp_over_membership_exponents() {
    let (mut lib, mut micro) = (0.0f64, 0.0f64);
    for i in 0..=4000 {
        let x = -(i as f32) * 87.0 / 4000.0;
        let truth = (x as f64).exp();
        lib = lib.max(rel(libm::expf(x), truth));
        micro = micro.max(rel(F32Ext::exp(x), truth));
    }
    std::println!("exp max rel error on [-87, 0]: libm {lib:.2e}, micromath {micro:.2e}");
    assert!(lib <= 2.4e-7);
}

/// Distance of `a` from the f64 value `truth` in units of the f32 spacing at `truth` (its ulp).
fn ulps(a: f32, truth: f64) -> f64 {
    let t = truth as f32;
    let ulp = f32::from_bits(t.to_bits() + 1) as f64 - t as f64;
    ((a as f64) - truth).abs() / ulp
}

#[test]
fn fast_exp2_over_membership_exponents() {
    // a dense sweep of [-126, 0] (12.6 million points, every 1e-5) and every f32 in [-2^-10, 0]
    let mut worst = (0.0f64, 0.0f32);
    let mut check = |y: f32| {
        let u = ulps(crate::fmath::exp2(y), (y as f64).exp2());
        if u > worst.0 {
            worst = (u, y);
        }
    };
    for i in 0..=12_600_000u32 {
        check(-(i as f64 * 1e-5) as f32);
    }
    for b in 0..=(-(1.0f32 / 1024.0)).to_bits() - (-0.0f32).to_bits() {
        check(f32::from_bits((-0.0f32).to_bits() + b));
    }
    std::println!("fmath exp2 max error on [-126, 0]: {:.3} ulp at {:e}", worst.0, worst.1);
    assert!(worst.0 <= 1.5, "{worst:?}");
    // integers are exact powers of two
    for n in 0..=126 {
        assert_eq!(crate::fmath::exp2(-(n as f32)), f32::from_bits(((127 - n) as u32) << 23), "{n}");
    }
    assert_eq!(crate::fmath::exp2(-0.0), 1.0);
    for y in [-126.1f32, -150.0, -1e30, f32::NEG_INFINITY] {
        assert_eq!(crate::fmath::exp2(y), 0.0, "{y}");
    }
    assert!(crate::fmath::exp2(f32::NAN).is_nan());
}

/// The positive range that [`crate::fmath::pow`] hands to `exp2`, densely, and its ends.
#[test]
fn fast_exp2_above_zero() {
    let mut worst = (0.0f64, 0.0f32);
    for i in 0..=12_749_999u32 {
        let y = (i as f64 * 1e-5) as f32;
        let u = ulps(crate::fmath::exp2(y), (y as f64).exp2());
        if u > worst.0 {
            worst = (u, y);
        }
    }
    std::println!("fmath exp2 max error on [0, 127.5): {:.3} ulp at {:e}", worst.0, worst.1);
    assert!(worst.0 <= 1.5, "{worst:?}");
    assert_eq!(crate::fmath::exp2(127.0), f32::from_bits(254 << 23));
    assert!(crate::fmath::exp2(127.49).is_finite());
}

/// `x^y` against f64 over the `limit` law's use (envelope ratios from its floor 0.1 to 10, gains 0..=4:
/// `|y log2 x| <= 13.3`) and far beyond it (tiny and huge `x`, negative `y`); its special values.
#[test]
fn pow_against_f64() {
    let mut worst = (0.0f64, 0.0f32, 0.0f32);
    let mut worst_in_use = 0.0f64;
    let mut check = |x: f32, y: f32| {
        let truth = (x as f64).powf(y as f64);
        let got = crate::fmath::pow(x, y);
        if truth >= f32::MAX as f64 {
            assert_eq!(got, f32::INFINITY, "{x}^{y}");
            return;
        }
        if truth < f32::MIN_POSITIVE as f64 {
            assert!(got == 0.0 || rel(got, truth) < 1e-5, "{x}^{y} = {got}, not {truth}");
            return;
        }
        let r = rel(got, truth);
        // the rounding of t = y log2 x, a few ulp of t: relative error ln 2 * |dt|
        let bound = 1.2e-7 * ((y as f64) * (x as f64).log2()).abs().max(8.0);
        assert!(r <= bound, "{x}^{y} = {got}, not {truth} ({r:e} > {bound:e})");
        if r > worst.0 {
            worst = (r, x, y);
        }
        if (0.1..=10.0).contains(&x) && (0.0..=4.0).contains(&y) {
            worst_in_use = worst_in_use.max(r);
        }
    };
    for x in log_space(1e-44, 3e38, 3000) {
        for j in -40..=40 {
            check(x as f32, j as f32 * 0.137);
        }
    }
    for x in log_space(0.1, 10.0, 20_000) {
        for j in 0..=40 {
            check(x as f32, j as f32 * 0.1);
        }
    }
    std::println!(
        "fmath pow max rel error: {:.2e} at {}^{}; {worst_in_use:.2e} on the limit law's range",
        worst.0,
        worst.1,
        worst.2
    );
    assert!(worst_in_use <= 1e-6);
    // exact where the method is: powers of two to integer powers, x^0, 1^y
    assert_eq!(crate::fmath::pow(2.0, 10.0), 1024.0);
    assert_eq!(crate::fmath::pow(0.5, 3.0), 0.125);
    assert_eq!(crate::fmath::pow(7.3, 0.0), 1.0);
    assert_eq!(crate::fmath::pow(1.0, 3.7), 1.0);
    assert_eq!(crate::fmath::pow(f32::INFINITY, 2.0), f32::INFINITY);
    assert_eq!(crate::fmath::pow(1e30, 5.0), f32::INFINITY);
    for x in [0.0f32, -0.0, -1.0, f32::NAN, f32::NEG_INFINITY] {
        assert!(crate::fmath::pow(x, 2.0).is_nan(), "{x}");
    }
    assert!(crate::fmath::pow(2.0, f32::NAN).is_nan());
}

/// `atan2` against f64 on a dense set of directions and radii (each octant, near the axes, the reduction's
/// `tan(pi/8)` seam), and its signed zeros, infinities and NaN as IEEE 754 gives them (the f32 nearest each).
#[test]
fn atan2_against_f64() {
    let mut worst = 0.0f64;
    let mut check = |y: f32, x: f32| {
        let truth = (y as f64).atan2(x as f64);
        let got = crate::fmath::atan2(y, x);
        let err = ((got as f64) - truth).abs();
        assert!(err <= 2.4e-7 * truth.abs() + 1e-44, "atan2({y}, {x}) = {got}, not {truth} ({err:e})");
        worst = worst.max(err / truth.abs().max(1e-30));
    };
    for i in 0..=200_000 {
        let phi = -core::f64::consts::PI + i as f64 * (2.0 * core::f64::consts::PI / 200_000.0);
        for r in [1e-30, 1e-8, 1.0, 3e30] {
            check((r * phi.sin()) as f32, (r * phi.cos()) as f32);
        }
    }
    // the per-period swept angle: tiny angles near both axes
    for a in log_space(1e-9, 0.5, 4000) {
        check(a as f32, 1.0);
        check(-(a as f32), 1.0);
        check(1.0, a as f32);
        check(a as f32, -1.0);
    }
    std::println!("fmath atan2 max rel error: {worst:.2e}");
    use core::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let inf = f32::INFINITY;
    for (y, x, want) in [
        (0.0f32, 0.0f32, 0.0f32),
        (-0.0, 0.0, -0.0),
        (0.0, -0.0, PI),
        (-0.0, -0.0, -PI),
        (0.0, -1.0, PI),
        (-0.0, -1.0, -PI),
        (1.0, 0.0, FRAC_PI_2),
        (-1.0, 0.0, -FRAC_PI_2),
        (inf, inf, FRAC_PI_4),
        (inf, -inf, 3.0 * FRAC_PI_4),
        (-inf, 1.0, -FRAC_PI_2),
        (1.0, inf, 0.0),
        (1.0, -inf, PI),
        (2.0, 2.0, FRAC_PI_4),
    ] {
        let got = crate::fmath::atan2(y, x);
        assert_eq!(got.to_bits(), want.to_bits(), "atan2({y}, {x}) = {got}, not {want}");
    }
    assert!(crate::fmath::atan2(f32::NAN, 1.0).is_nan() && crate::fmath::atan2(1.0, f32::NAN).is_nan());
}

#[test]
fn hypot_over_radii() {
    let mut lib = 0.0f64;
    for a in log_space(1e-9, 2e-3, 300) {
        for b in log_space(1e-9, 2e-3, 30) {
            let truth = a.hypot(b);
            lib = lib.max(rel(crate::fmath::hypot(a as f32, b as f32), truth));
        }
    }
    std::println!("hypot max rel error: fmath {lib:.2e}");
    assert!(lib <= 2.4e-7);
    assert_eq!(crate::fmath::hypot(0.0, -0.0), 0.0);
    assert_eq!(crate::fmath::hypot(f32::INFINITY, 1.0), f32::INFINITY);
    assert!(crate::fmath::hypot(f32::NAN, 1.0).is_nan() && crate::fmath::hypot(1.0, f32::NAN).is_nan());
    assert_eq!(crate::fmath::hypot(3e38, 3e38), 3e38 * core::f32::consts::SQRT_2);
}

#[test]
fn sincos_over_every_quadrant() {
    // absolute error against f64 on |x| <= 1e4 rad (the reduction keeps x's own f32 rounding: compare to sin(x as f64))
    let mut err = 0.0f64;
    for i in -200_000..=200_000 {
        let x = i as f32 * 0.05 + 0.0123;
        let (s, c) = crate::fmath::sincos(x);
        let t = x as f64;
        err = err.max((s as f64 - t.sin()).abs()).max((c as f64 - t.cos()).abs());
    }
    std::println!("sin/cos max abs error on |x| <= 1e4: {err:.2e}");
    assert!(err <= 2e-6, "{err}");
    for x in [0.0f32, -0.0, 1e-30, -1e-30] {
        assert_eq!(crate::fmath::sincos(x), (x, 1.0));
    }
    let (s, c) = crate::fmath::sincos(f32::NAN);
    assert!(s.is_nan() && c.is_nan());
    for x in [1.1e5f32, -3e38, f32::INFINITY] {
        let (s, c) = crate::fmath::sincos(x);
        assert!(s.is_nan() && c.is_nan(), "{x}");
    }
}
