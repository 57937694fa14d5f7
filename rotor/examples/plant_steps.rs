//! Steps the default rotor's full nonlinear plant at 1000 rpm (100 us steps, from the linear steady state) and
//! prints what it did: for counting the instructions of a step without a benchmark harness around it, e.g.
//!
//! `valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/plant_steps 2000` and the same
//! with 4000: the difference of the two totals over 2000 is the cost of one step (the set-up cancels).
//!
//! Arguments: `STEPS` (default 20000) and optionally `varying`, which steps the viscosity every 10 steps along a
//! sine between 0.5 and 1.5 times 0.061 Pa s, as a controller's commands do.

use rotor::integrate::{Plant, SpeedProfile};
use rotor::spec::RotorSpec;
use std::time::Instant;

const DT_S: f64 = 1e-4;
const MU_PA_S: f64 = 0.061;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: u64 = match args.first() {
        Some(s) => s.parse().map_err(|_| format!("invalid STEPS `{s}`: expected a whole number of steps"))?,
        None => 20_000,
    };
    let varying = match args.get(1).map(String::as_str) {
        None => false,
        Some("varying") => true,
        Some(other) => return Err(format!("invalid second argument `{other}`: expected `varying`").into()),
    };
    let mut plant = Plant::new(&RotorSpec::default(), SpeedProfile::constant_rpm(1000.0)?)?;
    plant.start_from_linear_steady_state(MU_PA_S)?;
    let start = Instant::now();
    let mut evaluations = 0;
    for k in 0..steps {
        let mu = if varying { MU_PA_S * (1.0 + 0.5 * ((k / 10) as f64 * 0.3).sin()) } else { MU_PA_S };
        plant.advance(DT_S, mu)?;
        evaluations += plant.newton_iterations();
    }
    let wall_s = start.elapsed().as_secs_f64();
    println!(
        "{steps} steps in {wall_s:.3} s wall ({:.2} us/step), {:.3} force evaluations per step, disc at {:?} m",
        wall_s / steps.max(1) as f64 * 1e6,
        evaluations as f64 / steps.max(1) as f64,
        plant.disc_xy_m()
    );
    Ok(())
}
