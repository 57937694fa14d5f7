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

/// `e^x` in f32 for `x <= 0` (the membership weights `exp(e - top)`), within 1.03 ulp of `e^x` on `[-87, 0]`
/// (`numerics.rs`); exactly 1 at 0, 0 below -87.3 (where `e^x` is subnormal), NaN for NaN. Positive
/// `x` up to 88 are computed the same way, but are not checked.
///
/// `libm::expf` is exact to 0.5 ulp but costs ~85 instructions on the M4 (its reduction in several steps and the
/// final rounding care); this one is ~30: `x = k ln2 + r` with `k = round(x / ln2)` and ln2 split in two parts
/// (Cody-Waite, `k * LN2_HI` exact for |k| < 2^9), then `e^r = 1 + r + r^2 q(r)` on |r| <= ln2/2 with `q` of
/// degree 4 fitted at the Chebyshev nodes (truncation error 1e-8, below f32 rounding), times `2^k` built from its
/// exponent bits.
#[inline]
// one comparison for both cold cases: false below the range and for NaN
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn exp_nonpositive(x: f32) -> f32 {
    const LOG2_E: f32 = core::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75; // 0x3f317200: 15 significant bits
    const LN2_LO: f32 = 1.428_606_8e-6; // ln 2 - LN2_HI
                                        // 1.5 * 2^23: adding it rounds a |v| < 2^22 to an integer (ties to even) in the low mantissa bits
    const ROUND: f32 = 12_582_912.0;
    const Q: [f32; 5] = [0.5, 0.166_665_77, 0.041_666_555, 0.008_363_173, 0.001_392_617_6];
    if !(x >= -87.3) {
        return if x.is_nan() { x } else { 0.0 };
    }
    let t = x * LOG2_E + ROUND;
    let kf = t - ROUND;
    let k = (t.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32);
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let q = Q[0] + r * (Q[1] + r * (Q[2] + r * (Q[3] + r * Q[4])));
    let p = 1.0 + (r + r * r * q);
    // 2^k for -126 <= k <= 127 (x >= -87.3 keeps k >= -126)
    p * f32::from_bits(((k + 127) as u32) << 23)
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
