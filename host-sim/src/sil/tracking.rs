//! What a rotordynamicist reads off a trace besides its envelope: the synchronous (1x) component per revolution -
//! amplitude and phase against speed, as a tracking filter on the keyphasor gives it - and the amplitude spectrum
//! of a steady window.

use super::run::Trace;

/// The 1x component of one revolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OneX {
    /// Mean speed over the revolution, rpm.
    pub speed_rpm: f64,
    /// Radius of the forward synchronous whirl circle, um.
    pub amplitude_um: f64,
    /// Its phase lag behind the spin angle's zero, degrees in `[0, 360)`.
    pub phase_lag_deg: f64,
}

/// Spin angle of every sample, rad: the trapezoidal integral of the recorded speed from the first sample.
pub fn spin_angle_rad(trace: &Trace) -> Vec<f64> {
    let mut theta = Vec::with_capacity(trace.len());
    let mut acc = 0.0;
    for i in 0..trace.len() {
        if i > 0 {
            acc += 0.5 * (trace.speed_rad_s[i] + trace.speed_rad_s[i - 1]) * (trace.time_s[i] - trace.time_s[i - 1]);
        }
        theta.push(acc);
    }
    theta
}

/// The forward 1x component of the disc orbit `z = x + i y` in each whole revolution: `mean(z e^{-i theta})`,
/// whose modulus is the radius of the synchronous circle and whose argument its phase. A backward or 2x part
/// averages out over the revolution; the samples are uniform in time, which at a ramp of a few percent per
/// revolution weights the revolution almost uniformly in angle.
pub fn one_x_per_revolution(trace: &Trace) -> Vec<OneX> {
    let theta = spin_angle_rad(trace);
    let tau = std::f64::consts::TAU;
    let mut out = Vec::new();
    let (mut re, mut im, mut w, mut n, mut rev) = (0.0, 0.0, 0.0, 0usize, 0.0);
    for (i, &th) in theta.iter().enumerate() {
        let k = (th / tau).floor();
        if k > rev && n > 0 {
            push_one_x(&mut out, re, im, w, n);
            (re, im, w, n) = (0.0, 0.0, 0.0, 0);
        }
        rev = k;
        let (s, c) = th.sin_cos();
        let (x, y) = (trace.disc_x_m[i], trace.disc_y_m[i]);
        // z e^{-i theta} = (x + i y)(c - i s)
        re += x * c + y * s;
        im += y * c - x * s;
        w += trace.speed_rad_s[i];
        n += 1;
    }
    out
}

fn push_one_x(out: &mut Vec<OneX>, re: f64, im: f64, w: f64, n: usize) {
    let nf = n as f64;
    let (re, im) = (re / nf, im / nf);
    // a revolution needs enough samples to average its 2x and backward parts away
    if n < 16 {
        return;
    }
    let lag = (-im.atan2(re)).to_degrees().rem_euclid(360.0);
    out.push(OneX {
        speed_rpm: w / nf * 60.0 / std::f64::consts::TAU,
        amplitude_um: re.hypot(im) * 1e6,
        phase_lag_deg: lag,
    });
}

/// Amplitude spectrum of `x` sampled at `t` (uniform), from `from_s` to the end, up to `max_hz`: `(hz, amplitude)`
/// with the amplitude of a sine of that frequency (2 |X_k| / N) at the bins `k / T`. A window of whole revolutions
/// puts every synchronous harmonic on a bin, so no taper is applied.
pub fn amplitude_spectrum(t: &[f64], x: &[f64], from_s: f64, max_hz: f64) -> (Vec<f64>, Vec<f64>) {
    amplitude_spectrum_between(t, x, (from_s, f64::INFINITY), max_hz, 1)
}

/// [`amplitude_spectrum`] of the samples with `from_s <= t < to_s` (`span`; a slice of a run-up for a waterfall),
/// on a frequency grid `oversample` times finer than the bins (the zero-padded transform: a line between two
/// bins shows at its own frequency instead of being split over both).
pub fn amplitude_spectrum_between(
    t: &[f64],
    x: &[f64],
    span_s: (f64, f64),
    max_hz: f64,
    oversample: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (from_s, to_s) = span_s;
    let os = oversample.max(1) as f64;
    let idx: Vec<usize> = (0..t.len().min(x.len())).filter(|&i| t[i] >= from_s && t[i] < to_s).collect();
    let n = idx.len();
    if n < 4 {
        return (Vec::new(), Vec::new());
    }
    let dt = (t[idx[n - 1]] - t[idx[0]]) / (n - 1) as f64;
    let span = dt * n as f64;
    let mean = idx.iter().map(|&i| x[i]).sum::<f64>() / n as f64;
    let bins = ((max_hz * span * os).floor() as usize).min((n as f64 * os / 2.0) as usize);
    let (mut hz, mut amp) = (Vec::with_capacity(bins), Vec::with_capacity(bins));
    for k in 1..=bins {
        let w = std::f64::consts::TAU * k as f64 / (n as f64 * os);
        // rotate a phasor instead of calling sin/cos per sample: N multiplies per bin
        let (sw, cw) = w.sin_cos();
        let (mut c, mut s) = (1.0, 0.0);
        let (mut re, mut im) = (0.0, 0.0);
        for &i in &idx {
            let v = x[i] - mean;
            re += v * c;
            im -= v * s;
            (c, s) = (c * cw - s * sw, s * cw + c * sw);
        }
        hz.push(k as f64 / (span * os));
        amp.push(2.0 * re.hypot(im) / n as f64);
    }
    (hz, amp)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace_of(rpm: impl Fn(f64) -> f64, orbit: impl Fn(f64, f64) -> (f64, f64), seconds: f64) -> Trace {
        let dt = 1e-4;
        let mut tr = Trace::default();
        let mut theta = 0.0;
        for k in 0..(seconds / dt) as usize {
            let t = k as f64 * dt;
            let w = rpm(t) * std::f64::consts::TAU / 60.0;
            if k > 0 {
                let w0 = rpm(t - dt) * std::f64::consts::TAU / 60.0;
                theta += 0.5 * (w + w0) * dt;
            }
            let (x, y) = orbit(theta, t);
            tr.time_s.push(t);
            tr.speed_rad_s.push(w);
            tr.disc_x_m.push(x);
            tr.disc_y_m.push(y);
        }
        tr
    }

    /// A forward circle of 80 um lagging the spin by 30 degrees, plus a backward 2x circle and a constant offset
    /// that the tracking must reject: 80 um and 30 degrees in every revolution, through a ramp.
    #[test]
    fn tracking_recovers_amplitude_and_phase_and_rejects_other_orders() {
        let lag = 30f64.to_radians();
        let tr = trace_of(
            |t| 600.0 + 200.0 * t,
            |th, _| {
                let (x1, y1) = (80e-6 * (th - lag).cos(), 80e-6 * (th - lag).sin());
                let (x2, y2) = (20e-6 * (2.0 * th).cos(), -20e-6 * (2.0 * th).sin());
                (x1 + x2 + 5e-6, y1 + y2)
            },
            2.0,
        );
        let rows = one_x_per_revolution(&tr);
        assert!(rows.len() > 20, "{} revolutions", rows.len());
        for r in &rows {
            assert!((r.amplitude_um - 80.0).abs() < 0.8, "{r:?}");
            assert!((r.phase_lag_deg - 30.0).abs() < 1.0, "{r:?}");
        }
        assert!(rows.windows(2).all(|w| w[1].speed_rpm > w[0].speed_rpm));
    }

    /// Two sines on bins: their amplitudes at their frequencies, nothing elsewhere.
    #[test]
    fn spectrum_of_two_sines() {
        let dt = 1e-4;
        let t: Vec<f64> = (0..6000).map(|k| k as f64 * dt).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|&t| {
                3.0 * (std::f64::consts::TAU * 50.0 * t).sin() + 1.0 * (std::f64::consts::TAU * 150.0 * t).cos() + 7.0
            })
            .collect();
        let (hz, a) = amplitude_spectrum(&t, &x, 0.0, 400.0);
        let at = |f: f64| a[hz.iter().position(|&h| (h - f).abs() < 1e-6).unwrap()];
        assert!((at(50.0) - 3.0).abs() < 1e-6 && (at(150.0) - 1.0).abs() < 1e-6);
        let rest = hz.iter().zip(&a).filter(|(h, _)| (**h - 50.0).abs() > 1.0 && (**h - 150.0).abs() > 1.0);
        assert!(rest.map(|(_, v)| *v).fold(0.0, f64::max) < 1e-6);
    }
}
