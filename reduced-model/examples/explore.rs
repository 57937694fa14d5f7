use host_sim::spec::RotorSpec;
use reduced_model::reduce::*;
use reduced_model::rotor::LinearRotor;
use std::time::Instant;
fn main() {
    let spec = RotorSpec::default();
    let rotor = LinearRotor::from_spec(&spec).unwrap();
    println!("ndof {} bw {} c0 {}", rotor.ndof(), rotor.bandwidth, rotor.damper_c0_ns_m);
    let all = reduced_model::modes::planar_modes(&rotor.m, &rotor.k, &rotor.planes).unwrap();
    for i in 0..12 {
        println!("mode {i} plane {} f {:.4} Hz", all.plane[i], all.omega_rad_s[i] / 6.283185307179586);
    }
    let t = Instant::now();
    let w = 1000.0 * std::f64::consts::PI / 30.0;
    let ff = rotor.damped_frequencies_hz(w).unwrap();
    println!("full eig {:?} in {:?}", &ff[..10], t.elapsed());
    for (o, i) in [(0usize, 1usize), (2, 0)] {
        let mut best = (0.0, 0.0);
        for k in 0..=5000 {
            let f = 18.0 + k as f64 * 0.001;
            let h = rotor
                .receptance(f * 6.283185307179586, w, &[rotor.damper[0], rotor.disc[0]], &rotor.probe_dofs())
                .unwrap();
            let m = h[(o, i)].norm();
            if m > best.1 {
                best = (f, m);
            }
        }
        println!("full FRF peak ({o},{i}) at {:.3} Hz", best.0);
    }
    let u = rotor.unbalance_response(w, &rotor.probe_dofs()).unwrap();
    println!("unb disc {:.3} um damper {:.3} um", u[0].norm() * 1e6, u[2].norm() * 1e6);
    for res in [ResidualCorrection::None, ResidualCorrection::Damper, ResidualCorrection::DamperAndDisc] {
        for modes in [2, 4, 6] {
            let d = design(&rotor, &DesignOptions { modes, residual: res, ..Default::default() }).unwrap();
            let fr = d.damped_frequencies_hz();
            let red = d.discrete_unbalance_response(&d.a_d, &d.c_meas, rotor.unbalance_force(w));
            let mut frf = 0.0f64;
            let ins = [rotor.damper[0], rotor.disc[0], rotor.damper[1], rotor.disc[1]];
            let outs = rotor.probe_dofs();
            for k in 0..=500 {
                let wk = k as f64 * 0.1 * 6.283185307179586;
                let hf = rotor.receptance(wk, w, &ins, &outs).unwrap();
                let hr = d.receptance(wk, &ins, &outs);
                for (o, i) in [(0, 1), (0, 0), (2, 0), (2, 1), (1, 3), (1, 2), (3, 2), (3, 3)] {
                    frf = frf.max((hr[(o, i)].norm() / hf[(o, i)].norm() - 1.0).abs());
                }
            }
            println!(
                "{res:?} modes {modes} states {} f {:?} orbit disc {:.4} ({:.4}%) frf {:.3}% rho {:.6} it {}",
                d.states(),
                &fr[..modes.min(fr.len())],
                red[0].norm() * 1e6,
                ((red[0] - u[0]).norm() / u[0].norm()) * 100.0,
                frf * 100.0,
                d.observer_spectral_radius,
                d.kalman.iterations
            );
        }
    }
}
