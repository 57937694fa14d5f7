//! API 684-style evaluation of critical speeds against the operating range: the amplification factor by the
//! half-power bandwidth method on an unbalance response curve, and the separation margin it requires.
//!
//! Half-power method (API 684 section 2.8): at a peak of amplitude `A_c` at speed `N_c`, the half-power points
//! `N_1 < N_c < N_2` are where the amplitude is `A_c / sqrt 2`; the amplification factor is `AF = N_c / (N_2 - N_1)`.
//! For a single-degree-of-freedom oscillator with light damping `AF = 1 / (2 zeta)`.
//!
//! Required separation margin (API 617 / API 684): none when `AF < 2.5`; otherwise, for a critical speed below the
//! minimum operating speed `SM = 17 (1 - 1 / (AF - 1.5))` percent, and above the maximum continuous speed
//! `SM = 10 + 17 (1 - 1 / (AF - 1.5))` percent, at most 26 %. The actual margin is the distance from the operating
//! range relative to its nearer end (`(N_min - N_c) / N_min` below, `(N_c - N_max) / N_max` above), negative inside.

use serde::Serialize;

/// The half-power points around one peak of a response curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HalfPower {
    /// Speed of the peak (parabola through the largest sample and its neighbours), rpm.
    pub peak_rpm: f64,
    /// Peak amplitude (the largest sample), in the curve's unit.
    pub peak_amplitude: f64,
    /// Lower and upper half-power speeds (linear interpolation between samples), rpm.
    pub n1_rpm: f64,
    pub n2_rpm: f64,
    /// `N_c / (N_2 - N_1)`.
    pub amplification_factor: f64,
}

/// The half-power points of the peak of `amp` (against ascending `speeds_rpm`) within `[lo_rpm, hi_rpm]`. `None`
/// when the largest sample of the window is on its edge (no peak inside: a critically damped mode, or one that
/// the unbalance does not excite) or a half-power point lies outside the data.
pub fn half_power(speeds_rpm: &[f64], amp: &[f64], lo_rpm: f64, hi_rpm: f64) -> Option<HalfPower> {
    let n = speeds_rpm.len().min(amp.len());
    let inside: Vec<usize> = (0..n).filter(|&i| speeds_rpm[i] >= lo_rpm && speeds_rpm[i] <= hi_rpm).collect();
    let &k = inside.iter().filter(|&&i| amp[i].is_finite()).max_by(|&&a, &&b| amp[a].total_cmp(&amp[b]))?;
    if k == 0 || k + 1 >= n || Some(&k) == inside.first() || Some(&k) == inside.last() {
        return None;
    }
    let peak = amp[k];
    let half = peak / std::f64::consts::SQRT_2;
    let cross = |i: usize, j: usize| {
        // the speed between samples i and j where the curve passes `half`
        let t = (half - amp[i]) / (amp[j] - amp[i]);
        speeds_rpm[i] + t * (speeds_rpm[j] - speeds_rpm[i])
    };
    let n1 = (1..=k).rev().find(|&i| amp[i - 1] < half).map(|i| cross(i - 1, i))?;
    let n2 = (k..n - 1).find(|&i| amp[i + 1] < half).map(|i| cross(i, i + 1))?;
    // vertex of the parabola through the three samples at the peak
    let (x0, x1, x2) = (speeds_rpm[k - 1], speeds_rpm[k], speeds_rpm[k + 1]);
    let (y0, y1, y2) = (amp[k - 1], amp[k], amp[k + 1]);
    let den = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den;
    let peak_rpm = if a < 0.0 { (-b / (2.0 * a)).clamp(x0, x2) } else { x1 };
    Some(HalfPower {
        peak_rpm,
        peak_amplitude: peak,
        n1_rpm: n1,
        n2_rpm: n2,
        amplification_factor: peak_rpm / (n2 - n1),
    })
}

/// Where a critical speed lies against the operating range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Below,
    Inside,
    Above,
}

/// Separation margin of one critical speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Margin {
    pub side: Side,
    /// Distance from the operating range, % of its nearer end (negative inside the range).
    pub actual_pct: f64,
    /// API's required margin for the amplification factor, % (0: none required, `AF < 2.5`).
    pub required_pct: f64,
    pub meets: bool,
}

/// The API 617 / 684 required separation margin (%) for an amplification factor, on `side`.
pub fn required_margin_pct(af: f64, side: Side) -> f64 {
    if af.is_nan() || af < 2.5 {
        return 0.0;
    }
    let base = 17.0 * (1.0 - 1.0 / (af - 1.5));
    match side {
        Side::Above => (10.0 + base).min(26.0),
        Side::Below | Side::Inside => base,
    }
}

/// Separation margin of a critical speed at `critical_rpm` with amplification factor `af` (`None`: not
/// evaluated, counts as requiring no margin only if it is outside the range) from the operating range
/// `[op_min_rpm, op_max_rpm]`.
pub fn separation_margin(critical_rpm: f64, af: Option<f64>, op_min_rpm: f64, op_max_rpm: f64) -> Margin {
    let (side, actual) = if critical_rpm < op_min_rpm {
        (Side::Below, 100.0 * (op_min_rpm - critical_rpm) / op_min_rpm)
    } else if critical_rpm > op_max_rpm {
        (Side::Above, 100.0 * (critical_rpm - op_max_rpm) / op_max_rpm)
    } else {
        let d = (critical_rpm - op_min_rpm).min(op_max_rpm - critical_rpm);
        (Side::Inside, -100.0 * d / op_max_rpm)
    };
    let required = af.map_or(0.0, |af| required_margin_pct(af, side));
    let meets = match side {
        Side::Inside => af.is_some_and(|af| af < 2.5),
        _ => actual >= required,
    };
    Margin { side, actual_pct: actual, required_pct: required, meets }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unbalance response of a single-DOF oscillator: `r^2 / sqrt((1 - r^2)^2 + (2 zeta r)^2)`, `r = N / N_n`.
    fn sdof(zeta: f64, n_n: f64, speeds: &[f64]) -> Vec<f64> {
        speeds
            .iter()
            .map(|n| {
                let r = n / n_n;
                r * r / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
            })
            .collect()
    }

    #[test]
    fn single_dof_half_power_amplification_is_one_over_two_zeta() {
        for zeta in [0.01, 0.02, 0.05, 0.1] {
            let speeds: Vec<f64> = (0..=4000).map(|i| i as f64).collect();
            let amp = sdof(zeta, 1500.0, &speeds);
            let hp = half_power(&speeds, &amp, 1000.0, 2000.0).expect("a peak");
            let af = hp.amplification_factor;
            // 1 / (2 zeta) holds for light damping: within 2 % up to zeta 0.05, 4 % at zeta 0.1
            let tol = if zeta <= 0.05 { 0.02 } else { 0.05 };
            assert!((af * 2.0 * zeta - 1.0).abs() < tol, "zeta {zeta}: AF {af} vs {}", 0.5 / zeta);
            // the peak of r^2 / |1 - r^2 + 2 i zeta r| is at N_n / sqrt(1 - 2 zeta^2)
            let expect = 1500.0 / (1.0 - 2.0 * zeta * zeta).sqrt();
            assert!((hp.peak_rpm - expect).abs() < 1.0, "{} vs {expect}", hp.peak_rpm);
            assert!(hp.n1_rpm < hp.peak_rpm && hp.peak_rpm < hp.n2_rpm);
        }
    }

    #[test]
    fn no_peak_inside_the_window_is_none() {
        let speeds: Vec<f64> = (0..=100).map(|i| 10.0 * i as f64).collect();
        let rising: Vec<f64> = speeds.iter().map(|s| s * s).collect();
        assert_eq!(half_power(&speeds, &rising, 100.0, 900.0), None);
        // a peak whose lower half-power point is before the data (which starts at 50)
        let speeds: Vec<f64> = (5..=100).map(|i| 10.0 * i as f64).collect();
        let amp = sdof(0.3, 50.0, &speeds);
        assert_eq!(half_power(&speeds, &amp, 0.0, 1000.0), None);
    }

    #[test]
    fn api_margins() {
        assert_eq!(required_margin_pct(2.4, Side::Below), 0.0);
        // AF 11.5: 17 (1 - 1/10) = 15.3 % below, 25.3 % above; large AF caps at 26 % above
        assert!((required_margin_pct(11.5, Side::Below) - 15.3).abs() < 1e-9);
        assert!((required_margin_pct(11.5, Side::Above) - 25.3).abs() < 1e-9);
        assert_eq!(required_margin_pct(1e6, Side::Above), 26.0);
        let m = separation_margin(1288.0, Some(11.5), 1000.0, 1000.0);
        assert_eq!(m.side, Side::Above);
        assert!((m.actual_pct - 28.8).abs() < 1e-9 && m.meets);
        let m = separation_margin(900.0, Some(11.5), 1000.0, 1000.0);
        assert_eq!(m.side, Side::Below);
        assert!((m.actual_pct - 10.0).abs() < 1e-9 && !m.meets);
        let m = separation_margin(1000.0, Some(3.0), 900.0, 1100.0);
        assert_eq!(m.side, Side::Inside);
        assert!(!m.meets);
    }
}
