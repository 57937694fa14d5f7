//! Benchmark of the full nonlinear plant: the uncontrolled 1000 rpm case at 100 us steps, 2 s simulated
//! (20 000 Newmark steps with the pi-film damper and the cubic foundations), from the linear steady state.
//!
//! Besides criterion's statistics it prints the realtime factor (simulated time / run time) from the best of a few
//! timed runs, in wall time and in thread CPU time (the CPU figure is the one to quote on a shared machine), the mean
//! number of local Newton iterations (force evaluations) per step, and the cost of a run-up step that refactorises
//! the effective matrix every step (the worst case of a speed ramp; at the default tolerance a 200 rpm/s ramp
//! refactorises every ~50 steps).

use criterion::{criterion_group, Criterion};
use rotor::integrate::{Plant, PlantOptions, SpeedProfile};
use rotor::spec::RotorSpec;
use std::hint::black_box;
use std::time::{Duration, Instant};

const DT_S: f64 = 1e-4;
const SIM_S: f64 = 2.0;
const MU_PA_S: f64 = 0.061;

fn ready_plant() -> Plant {
    let spec = RotorSpec::default();
    let mut p = Plant::new(&spec, SpeedProfile::constant_rpm(1000.0).expect("valid speed")).expect("default rotor");
    p.start_from_linear_steady_state(MU_PA_S).expect("steady state");
    // Factorise outside the timed loop, as a run at one speed does once.
    p.advance(DT_S, MU_PA_S).expect("first step");
    p
}

/// Run the 2 s; returns the total number of local Newton iterations.
fn run(p: &mut Plant) -> usize {
    let steps = (SIM_S / DT_S).round() as usize;
    let mut iterations = 0;
    for _ in 0..steps {
        p.advance(DT_S, MU_PA_S).expect("step");
        iterations += p.newton_iterations();
    }
    black_box(p.disc_xy_m());
    iterations
}

fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec into the valid, exclusively borrowed `ts`.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("nonlinear_1000rpm_100us_2s", |b| {
        b.iter_batched_ref(ready_plant, run, criterion::BatchSize::LargeInput)
    });
    g.finish();
}

fn realtime_factor() {
    let (mut best_wall, mut best_cpu) = (f64::MAX, f64::MAX);
    let mut iterations = 0;
    for _ in 0..5 {
        let mut p = ready_plant();
        let (w0, c0) = (Instant::now(), thread_cpu_time());
        iterations = run(&mut p);
        best_wall = best_wall.min(w0.elapsed().as_secs_f64());
        best_cpu = best_cpu.min((thread_cpu_time() - c0).as_secs_f64());
    }
    let steps = SIM_S / DT_S;
    println!(
        "plant realtime factor (1000 rpm, 100 us, {SIM_S} s simulated, best of 5): wall {:.1}x ({:.3} s, {:.2} us/step), \
         thread CPU {:.1}x ({:.3} s, {:.2} us/step)",
        SIM_S / best_wall,
        best_wall,
        best_wall / steps * 1e6,
        SIM_S / best_cpu,
        best_cpu,
        best_cpu / steps * 1e6
    );
    println!("local Newton iterations per step: {:.2} (mean)", iterations as f64 / steps);
    // Worst case of a run-up: the effective matrix refactorised on every step.
    let opts = PlantOptions { refactor_tol_rad_s: 0.0, ..PlantOptions::default() };
    let ramp = SpeedProfile::ramp_rpm(900.0, 1100.0, 1.0).expect("valid ramp");
    let mut p = Plant::with_options(&RotorSpec::default(), ramp, opts).expect("default rotor");
    let n = 2000;
    let c0 = thread_cpu_time();
    for _ in 0..n {
        p.advance(DT_S, MU_PA_S).expect("step");
    }
    let per = (thread_cpu_time() - c0).as_secs_f64() / n as f64;
    println!(
        "run-up step refactorising every step: {:.2} us/step (thread CPU, {} factorisations)",
        per * 1e6,
        p.factorisations()
    );
}

criterion_group!(benches, bench);

fn main() {
    realtime_factor();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
