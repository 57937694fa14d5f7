//! f32-only versions of the `libm` functions whose `libm` code computes in f64, and a hardware square root.
//!
//! `libm::sincosf` and `libm::hypotf` evaluate in double precision; a Cortex-M4F has no double-precision unit, so
//! each call runs soft-float `__muldf3` / `__adddf3` (about 2.4 KB of flash and hundreds of cycles per call). The
//! per-period path needs `sincos` only for the unbalance rotation over one period (|Omega T| well below 1 rad)
//! and `hypot` for orbit radii; both are done here in f32 to the accuracy `numerics.rs` checks against f64.

use core::f32::consts::FRAC_PI_2;

/// `(sin x, cos x)` in f32 for |x| <= 1e5 rad (a few ulp on |x| <= 1e4); NaN for larger or non-finite `x`, where an
/// f32 argument no longer determines its phase.
///
/// Quadrant reduction by a two-part pi/2 (Cody-Waite), then Taylor polynomials on |r| <= pi/4 to degree 11 / 12,
/// whose truncation error (< 1e-9) is below f32 rounding.
pub fn sincos(x: f32) -> (f32, f32) {
    // pi/2 = P1 + P2 with P1 exact in 12 bits, so k * P1 is exact for |k| < 2^12
    const P1: f32 = 1.570_312_5;
    const P2: f32 = 4.838_268e-4;
    if libm::fabsf(x) > 1e5 || x.is_nan() {
        return (f32::NAN, f32::NAN);
    }
    let kf = round_half_away(x / FRAC_PI_2);
    let r = (x - kf * P1) - kf * P2;
    let r2 = r * r;
    let s = r
        * (1.0
            + r2 * (-1.0 / 6.0
                + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (1.0 / 362_880.0 + r2 * (-1.0 / 39_916_800.0))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0 + r2 * (-1.0 / 3_628_800.0 + r2 * (1.0 / 479_001_600.0))))));
    match (kf as i32).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `sqrt(x^2 + y^2)` in f32 without overflow or underflow of the squares (a few ulp; NaN in -> NaN out).
pub fn hypot(x: f32, y: f32) -> f32 {
    let (a, b) = (libm::fabsf(x), libm::fabsf(y));
    let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
    if hi == 0.0 || hi.is_infinite() {
        // 0 for (0, 0); inf for an infinite leg; NaN from `a >= b` being false falls through below
        return hi + lo;
    }
    let q = lo / hi;
    hi * sqrt(1.0 + q * q)
}

/// `2^y` in f32 for `y < 127.5` (the membership weights of `crate::fuzzy`, `y <= 0`, and [`pow`]), within 1.2 ulp
/// of `2^y` on `[-126, 127.5)` (`numerics.rs`); exactly 1 at 0, 0 below -126 (where `2^y` is subnormal), NaN for
/// NaN. No overflow check: its callers' `y` stay below 127.5.
///
/// `libm::exp2f` computes in f64 (soft-float on the M4); this one is ~22 f32 instructions there: `y = n + f` with
/// `n = round(y)`, so `f` in `[-1/2, 1/2]` is exact, then `2^f = 1 + f q(f)` with `q` of degree 5 fitted for
/// relative error at the Chebyshev nodes (1.6e-8 relative with its f32 coefficients, a quarter of an ulp), times
/// `2^n` built from its exponent bits. Base two saves the natural exponential's change of base and its two-part
/// `ln 2` reduction.
#[inline]
// one comparison for both cold cases: false below the range and for NaN
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn exp2(y: f32) -> f32 {
    // 1.5 * 2^23: adding it rounds a |v| < 2^22 to an integer (ties to even) in the low mantissa bits
    const ROUND: f32 = 12_582_912.0;
    // the fit's leading coefficient rounds to ln 2 itself
    const Q: [f32; 6] =
        [core::f32::consts::LN_2, 0.240_226_48, 0.055_503_29, 0.009_618_374, 0.001_339_984_8, 0.000_153_707_05];
    if !(y >= -126.0) {
        return if y.is_nan() { y } else { 0.0 };
    }
    let t = y + ROUND;
    let nf = t - ROUND;
    let n = (t.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32);
    let f = y - nf;
    let q = Q[0] + f * (Q[1] + f * (Q[2] + f * (Q[3] + f * (Q[4] + f * Q[5]))));
    // 2^n for -126 <= n <= 127
    (1.0 + f * q) * f32::from_bits(((n + 127) as u32) << 23)
}

/// `x^y` in f32 for `x > 0` (the `limit` law's damping update, `ratio^gain`): `2^(y log2 x)`, within
/// `1.2e-7 max(|y log2 x|, 8)` relative of `x^y` (`numerics.rs`: the rounding of `y log2 x` sets it; 8e-7 on the
/// law's ratios 0.1..=10 and gains 0..=4, a few ulp); `+inf` where `x^y` overflows, 0 below `2^-126`, NaN for
/// `x <= 0` or NaN.
///
/// `libm::powf` is correctly rounded through f64 tables: 1.3 KB of flash with the `sqrtf` only it used, inlined at
/// its one call (`cargo xtask size`). Here `x = 2^e m`
/// with `m` in `[sqrt(1/2), sqrt(2))`, `ln m = 2 atanh(s)` with `s = (m - 1) / (m + 1)` (`|s| <= 0.172`, the
/// series to `s^9`, 2e-9 relative), then [`exp2`].
// one comparison for the cold cases: false for x <= 0 and for NaN
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn pow(x: f32, y: f32) -> f32 {
    if !(x > 0.0) {
        return f32::NAN;
    }
    if y == 0.0 {
        return 1.0;
    }
    // a subnormal x scaled into the normal range, its exponent carried in e
    let (x, e_sub) = if x < f32::MIN_POSITIVE { (x * 16_777_216.0, -24) } else { (x, 0) };
    let bits = x.to_bits();
    let mut e = ((bits >> 23) as i32) - 127 + e_sub;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    if m > core::f32::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let z = s * s;
    let ln_m = 2.0 * s * (1.0 + z * (1.0 / 3.0 + z * (1.0 / 5.0 + z * (1.0 / 7.0 + z * (1.0 / 9.0)))));
    let t = y * (e as f32 + ln_m * core::f32::consts::LOG2_E);
    // x = +inf lands here too (e = 128), and NaN y goes on to exp2's NaN
    if t >= 128.0 {
        return f32::INFINITY;
    }
    if t >= 127.5 {
        // the top half-binade, above exp2's range: t - 1 is exact there
        return exp2(t - 1.0) * 2.0;
    }
    exp2(t)
}

/// `atan2(y, x)` in f32 (the `limit` law's angle swept per period), in `[-pi, pi]`, within 2.4e-7 relative of the
/// f64 value (`numerics.rs`: 2 ulp), with IEEE 754's signed zeros and infinities; NaN for NaN.
///
/// `libm::atan2f` and its `atanf` were 0.4 KB of flash for the one call (`cargo xtask size`). Here the octant reduction to
/// `t = min / max` in `[0, 1]`, then `pi/4 + atan((t - 1) / (t + 1))` above `tan(pi/8)`, so the odd series runs on
/// `|u| <= 0.415` (to `u^17`: 7e-9 relative).
pub fn atan2(y: f32, x: f32) -> f32 {
    use core::f32::consts::{FRAC_PI_4, PI};
    if x.is_nan() || y.is_nan() {
        return x + y;
    }
    let (ax, ay) = (libm::fabsf(x), libm::fabsf(y));
    let a = if ax == ay {
        // both zero, both infinite, or the diagonal: no ratio to take
        if ax == 0.0 {
            0.0
        } else {
            FRAC_PI_4
        }
    } else {
        let (lo, hi) = if ay < ax { (ay, ax) } else { (ax, ay) };
        let t = lo / hi;
        // 0.414_213_56 = tan(pi/8)
        let (base, u) = if t > 0.414_213_56 { (FRAC_PI_4, (t - 1.0) / (t + 1.0)) } else { (0.0, t) };
        let z = u * u;
        // atan u = u (1 - z/3 + z^2/5 - ...), Horner from the smallest term
        const C: [f32; 9] =
            [1.0, -1.0 / 3.0, 1.0 / 5.0, -1.0 / 7.0, 1.0 / 9.0, -1.0 / 11.0, 1.0 / 13.0, -1.0 / 15.0, 1.0 / 17.0];
        let p = C[..8].iter().rev().fold(C[8], |p, &c| c + z * p);
        let at = base + u * p;
        if ay > ax {
            core::f32::consts::FRAC_PI_2 - at
        } else {
            at
        }
    };
    // the left half-plane, a negative zero x included
    let a = if x.is_sign_negative() { PI - a } else { a };
    libm::copysignf(a, y)
}

/// `f32::max` (NaN gives the other operand) by two comparisons, inlined: on the M4 (no VMAXNM) `f32::max` is a call
/// to `fmaxf`, whose code this is (a tie gives `x`).
#[inline]
pub fn max(x: f32, y: f32) -> f32 {
    if x < y || x.is_nan() {
        y
    } else {
        x
    }
}

fn round_half_away(v: f32) -> f32 {
    libm::truncf(v + libm::copysignf(0.5, v))
}

/// Correctly rounded `sqrt` (as IEEE 754 requires of both): the FPU's `vsqrt.f32` on a Cortex-M4F, where `libm`
/// has no hardware path and runs ~50 integer instructions; `libm::sqrtf` elsewhere. Same bits on both.
#[inline]
pub fn sqrt(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        let y: u32;
        // SAFETY: FPU instructions on registers only (s14 declared clobbered); no memory or stack. Through core
        // registers because rustc's `sreg` class wants `vfp2`, which this single-precision FPU (`vfp2sp`) lacks.
        #[allow(unsafe_code)]
        unsafe {
            core::arch::asm!(
                "vmov s14, {x}",
                "vsqrt.f32 s14, s14",
                "vmov {y}, s14",
                x = in(reg) x.to_bits(),
                y = lateout(reg) y,
                out("s14") _,
                options(pure, nomem, nostack)
            );
        }
        f32::from_bits(y)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}
