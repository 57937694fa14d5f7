//! Times the twisted banded solve of the default rotor's Newmark effective matrix (1000 rpm, 100 us steps) on its
//! own, to set it against a whole plant step (`plant_steps`, `cargo bench -p host-sim --bench plant`): the share
//! of the step that the substitution chains' latency takes.
//!
//! `cargo run --release -p rotor --example solve_time [SOLVES]` (default 200000 solves, best of 5 runs).

use rotor::band_lu::BandLu;
use rotor::integrate::{newmark_effective_matrix, Plant, SpeedProfile};
use rotor::spec::{rpm_to_rad_s, RotorSpec};
use std::time::Instant;

const DT_S: f64 = 1e-4;
const SPEED_RPM: f64 = 1000.0;

/// `reps` solves in a row, each on the last one's result nudged (so none can be skipped); as the plant step
/// compiles them where the processor has AVX2 and FMA.
fn solves(lu: &mut BandLu, b: &mut [f64], reps: u64) -> Result<f64, rotor::band_lu::BandLuError> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        #[target_feature(enable = "avx2,fma")]
        unsafe fn fused(lu: &mut BandLu, b: &mut [f64], reps: u64) -> Result<f64, rotor::band_lu::BandLuError> {
            run::<true>(lu, b, reps)
        }
        // SAFETY: the processor has AVX2 and FMA (checked just above), all `fused` requires.
        return unsafe { fused(lu, b, reps) };
    }
    run::<false>(lu, b, reps)
}

#[inline(always)]
fn run<const FMA: bool>(lu: &mut BandLu, b: &mut [f64], reps: u64) -> Result<f64, rotor::band_lu::BandLuError> {
    let mut acc = 0.0;
    for _ in 0..reps {
        lu.solve_in_place_with::<FMA>(b)?;
        acc += b[0];
        b[1] += 1e-3;
    }
    Ok(acc)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let reps: u64 = match std::env::args().nth(1) {
        Some(s) => s.parse().map_err(|_| format!("invalid SOLVES `{s}`: expected a whole number of solves"))?,
        None => 200_000,
    };
    let plant = Plant::new(&RotorSpec::default(), SpeedProfile::constant_rpm(SPEED_RPM)?)?;
    let k_eff = newmark_effective_matrix(plant.model(), DT_S, rpm_to_rad_s(SPEED_RPM))?;
    let mut lu = BandLu::factor(&k_eff)?;
    let mut b: Vec<f64> = (0..lu.n()).map(|i| (i as f64 * 0.37).sin()).collect();
    let mut best_us = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        std::hint::black_box(solves(&mut lu, &mut b, reps)?);
        best_us = best_us.min(t.elapsed().as_secs_f64() / reps.max(1) as f64 * 1e6);
    }
    println!("{} DOFs: one banded solve {best_us:.3} us (best of 5 runs of {reps})", lu.n());
    Ok(())
}
