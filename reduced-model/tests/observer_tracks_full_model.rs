//! The exported observer (f32-rounded matrices, filter form as the core runs it) fed with noisy, quantised probe
//! signals of the *full* 324-DOF linear FE model started from rest: the disc estimate converges below the probe
//! noise and the unbalance states converge to the true rotating force `m_u r_u Omega^2`.

use nalgebra::DVector;
use reduced_model::fidelity::f32_rounded;
use reduced_model::plots::full_time_response;
use rotor::spec::RotorSpec;

/// Deterministic standard normal samples (SplitMix64 + Box-Muller), no RNG dependency.
struct Normal(u64);
impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sample(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The built-in rig and the two other rigs of the end-to-end tests (tests/rigs/).
fn rigs() -> Vec<(&'static str, RotorSpec)> {
    vec![
        ("built-in", RotorSpec::default()),
        ("span12-disc44", RotorSpec::from_toml_overrides(include_str!("../../tests/rigs/span12-disc44.toml")).unwrap()),
        ("soft-bearings", RotorSpec::from_toml_overrides(include_str!("../../tests/rigs/soft-bearings.toml")).unwrap()),
    ]
}

#[test]
fn observer_converges_on_the_full_model_of_every_rig() {
    for (name, spec) in rigs() {
        observer_converges(name, &spec);
    }
}

fn observer_converges(name: &str, spec: &RotorSpec) {
    let p = reduced_model::run(spec, None).unwrap();
    let d = &p.design;
    let t = d.options.period_s;
    let w = d.options.design_speed_rad_s;
    let steps = 6000;
    let truth = full_time_response(&p.rotor, w, t, steps);
    let (a, c, l) = (f32_rounded(&d.a_d), f32_rounded(&d.c_meas), f32_rounded(&d.kalman.l));
    let (dp, nz) = (f32_rounded(&d.disc_pos), &d.options.noise);
    let lsb_m = nz.adc_span_v / 2f64.powi(nz.adc_bits as i32) / nz.probe_sensitivity_v_m;
    let mut rng = Normal(7);
    let n = d.states();
    let mut x = DVector::zeros(n);
    let (mut err2, mut count) = (0.0, 0);
    let mut unb_err: f64 = 0.0;
    let f_true = p.rotor.unbalance.1 * w * w;
    for (k, y_true) in truth.iter().enumerate().skip(1) {
        let y = DVector::from_iterator(
            4,
            y_true.iter().map(|&v| ((v + nz.probe_noise_m_rms * rng.sample()) / lsb_m).round() * lsb_m),
        );
        let x_pred = &a * &x;
        x = &x_pred + &l * (y - &c * &x_pred);
        if k > steps / 2 {
            let est = &dp * &x;
            err2 += (est[0] - y_true[0]).powi(2) + (est[1] - y_true[1]).powi(2);
            count += 2;
            let th = w * k as f64 * t + p.rotor.unbalance.2;
            let e = (x[n - 2] - f_true * th.cos()).hypot(x[n - 1] - f_true * th.sin());
            unb_err = unb_err.max(e / f_true);
        }
    }
    let rms = (err2 / count as f64).sqrt();
    // below half the probe noise, and below 1 um whatever the rig's noise
    assert!(rms < (0.5 * nz.probe_noise_m_rms).min(1e-6), "{name}: disc estimate error {rms:e} m RMS");
    assert!(unb_err < 0.05, "{name}: unbalance estimate error {:.2} %", unb_err * 100.0);
    println!("{name}: disc estimate error {:.4} um RMS, unbalance estimate error {:.3} %", rms * 1e6, unb_err * 100.0);
}
