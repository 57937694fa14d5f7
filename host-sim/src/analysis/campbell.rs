//! Campbell diagram (damped frequencies against spin speed) and critical speeds (intersections with 1x).
//!
//! Each grid speed gets a full state-space eigen-solve (speeds in parallel). Curves are the i-th lowest damped
//! frequency at each speed, which is continuous in speed even where modes cross, so a sign change of
//! `f_i(Omega) - Omega / 2 pi` between grid speeds brackets a critical speed. The root is then found by secant
//! iteration in which the eigenpair is carried along by Newton polishing on the banded pencil (the speed moves
//! by tiny amounts near the root, far less than the gyroscopic split of a pair, so the tracked pair cannot jump
//! to its partner); the seed comes from a full solve at the linearly interpolated crossing.

use super::modal::{ModalResult, Mode, Whirl};
use super::{arg_err, check_rpm, LinearError, LinearRotor};
use crate::plot::{self, Chart, Series};
use crate::spec::{rad_s_to_rpm, rpm_to_rad_s};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// One mode at one speed on the Campbell diagram.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CampbellPoint {
    pub freq_hz: f64,
    pub damping_ratio: f64,
    pub whirl: Whirl,
    pub kappa: f64,
}

/// A critical speed: damped frequency of mode `mode` equal to the spin frequency (1x).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CriticalSpeed {
    /// 1-based position of the mode in frequency order at that speed.
    pub mode: usize,
    pub whirl: Whirl,
    pub rpm: f64,
    pub freq_hz: f64,
    pub damping_ratio: f64,
    pub kappa: f64,
}

/// Critical speeds up to `max_rpm`, ascending.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CriticalSpeeds {
    pub max_rpm: f64,
    pub damper_c_ns_m: f64,
    pub critical_speeds_rpm: Vec<CriticalSpeed>,
}

/// Campbell data: `points[speed][mode]`.
#[derive(Debug, Clone)]
pub struct CampbellResult {
    pub speeds_rpm: Vec<f64>,
    pub points: Vec<Vec<CampbellPoint>>,
    pub critical: CriticalSpeeds,
}

fn point(m: &Mode) -> CampbellPoint {
    CampbellPoint { freq_hz: m.freq_hz, damping_ratio: m.damping_ratio, whirl: m.whirl, kappa: m.kappa }
}

/// Evenly spaced speeds `0..=max_rpm` (`n >= 2` points).
pub fn speed_grid_rpm(max_rpm: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n).map(|i| max_rpm * i as f64 / (n - 1) as f64).collect()
}

impl LinearRotor {
    /// Full modal solves at every speed (in parallel).
    fn modal_grid(&self, speeds_rpm: &[f64], n_modes: usize) -> Result<Vec<ModalResult>, LinearError> {
        for &s in speeds_rpm {
            check_rpm("speed (rpm)", s)?;
        }
        speeds_rpm.par_iter().map(|&rpm| self.damped_modes(rpm_to_rad_s(rpm), n_modes)).collect()
    }

    /// Campbell diagram over `speeds_rpm` (ascending) for the `n_modes` lowest modes, with the critical speeds
    /// inside the speed range.
    pub fn campbell(&self, speeds_rpm: &[f64], n_modes: usize) -> Result<CampbellResult, LinearError> {
        if speeds_rpm.len() < 2
            || speeds_rpm.windows(2).any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(arg_err(
                "Campbell speeds",
                format!("{} values", speeds_rpm.len()),
                "at least 2 ascending speeds",
            ));
        }
        let grid = self.modal_grid(speeds_rpm, n_modes)?;
        let critical = self.criticals_from_grid(&grid, speeds_rpm[speeds_rpm.len() - 1])?;
        let points = grid.iter().map(|r| r.modes.iter().map(point).collect()).collect();
        Ok(CampbellResult { speeds_rpm: speeds_rpm.to_vec(), points, critical })
    }

    /// Critical speeds in `[0, max_rpm]` on a grid of `grid_points` speeds. The number of modes followed covers
    /// every mode whose frequency at rest is below twice the top spin frequency.
    pub fn critical_speeds(&self, max_rpm: f64, grid_points: usize) -> Result<CriticalSpeeds, LinearError> {
        check_rpm("max speed (rpm)", max_rpm)?;
        if max_rpm <= 0.0 {
            return Err(arg_err("max speed (rpm)", max_rpm, "a speed > 0 rpm"));
        }
        if !(3..=2000).contains(&grid_points) {
            return Err(arg_err("grid points", grid_points, "an integer in 3..=2000"));
        }
        let rest = self.damped_modes(0.0, self.ndof())?;
        let top_hz = max_rpm / 60.0;
        let below = rest.modes.iter().filter(|m| m.freq_hz < 2.0 * top_hz).count();
        let n_modes = (below + 2).max(4).min(rest.modes.len());
        let speeds = speed_grid_rpm(max_rpm, grid_points);
        let mut grid = vec![ModalResult { modes: rest.modes[..n_modes].to_vec(), ..rest }];
        grid.extend(self.modal_grid(&speeds[1..], n_modes)?);
        self.criticals_from_grid(&grid, max_rpm)
    }

    fn criticals_from_grid(&self, grid: &[ModalResult], max_rpm: f64) -> Result<CriticalSpeeds, LinearError> {
        let n_modes = grid.iter().map(|r| r.modes.len()).min().unwrap_or(0);
        let mut found = Vec::new();
        for i in 0..n_modes {
            for w in grid.windows(2) {
                let ha = w[0].modes[i].freq_hz - w[0].speed_rpm / 60.0;
                let hb = w[1].modes[i].freq_hz - w[1].speed_rpm / 60.0;
                // mode above 1x at the lower speed and at or below it at the upper speed (or the reverse)
                if (ha > 0.0) != (hb > 0.0) {
                    found.push(self.refine_critical(i, (w[0].speed_rpm, ha), (w[1].speed_rpm, hb))?);
                }
            }
        }
        found.sort_by(|a, b| a.rpm.total_cmp(&b.rpm));
        let damper_c_ns_m = self.damper_c_ns_m;
        Ok(CriticalSpeeds { max_rpm, damper_c_ns_m, critical_speeds_rpm: found })
    }

    /// Root of `Im s_i(Omega) - Omega` in a bracket `(rpm, h)` pair, see the module doc.
    fn refine_critical(&self, i: usize, a: (f64, f64), b: (f64, f64)) -> Result<CriticalSpeed, LinearError> {
        let rpm0 = a.0 - a.1 * (b.0 - a.0) / (b.1 - a.1);
        let seed = self.damped_modes(rpm_to_rad_s(rpm0), i + 1)?;
        let m = &seed.modes[i];
        let (mut s, mut x) = (m.eigenvalue, m.shape.clone());
        let (lo, hi) = (rpm_to_rad_s(a.0.min(b.0)), rpm_to_rad_s(a.0.max(b.0)));
        // g(W) = Im s(W) - W, with the eigenpair tracked from the previous evaluation
        let mut w0 = rpm_to_rad_s(rpm0);
        let mut g0 = s.im - w0;
        // fixed-point step first (|d Im s / dW| << 1 for a lightly gyroscopic rotor), then secant
        let mut w1 = s.im.clamp(lo, hi);
        for _ in 0..40 {
            let p = self.polish(w1, s, x.clone());
            s = p.s;
            x = p.x;
            let g1 = s.im - w1;
            let step = if (g1 - g0).abs() > 0.0 { -g1 * (w1 - w0) / (g1 - g0) } else { 0.0 };
            w0 = w1;
            g0 = g1;
            w1 = (w1 + step).clamp(lo, hi);
            if step.abs() <= 1e-12 * w1.abs().max(1.0) {
                break;
            }
        }
        let mode = Mode::new(i + 1, s, x, 0.0);
        Ok(CriticalSpeed {
            mode: i + 1,
            whirl: mode.whirl,
            rpm: rad_s_to_rpm(w1),
            freq_hz: mode.freq_hz,
            damping_ratio: mode.damping_ratio,
            kappa: mode.kappa,
        })
    }
}

impl CriticalSpeeds {
    /// JSON of the CLI contract: `{"critical_speeds_rpm": [{"mode", "whirl", "rpm", ...}]}`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    /// The lowest forward critical speed, if any.
    pub fn first_forward(&self) -> Option<&CriticalSpeed> {
        self.critical_speeds_rpm.iter().find(|c| c.whirl == Whirl::Forward)
    }

    pub fn table(&self) -> String {
        let mut out = format!("Critical speeds up to {:.0} rpm (damped frequency = 1x)", self.max_rpm);
        if self.damper_c_ns_m > 0.0 {
            out.push_str(&format!(", linearised damper {:.3} N s/m", self.damper_c_ns_m));
        }
        out.push_str("\n mode   whirl       speed [rpm]   freq [Hz]   damping ratio\n");
        for c in &self.critical_speeds_rpm {
            out.push_str(&format!(
                "{:5}   {:<9} {:13.2} {:11.4} {:15.4e}\n",
                c.mode,
                c.whirl.as_str(),
                c.rpm,
                c.freq_hz,
                c.damping_ratio
            ));
        }
        if self.critical_speeds_rpm.is_empty() {
            out.push_str("   (none in range)\n");
        }
        out
    }
}

impl CampbellResult {
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "speeds_rpm": self.speeds_rpm,
            "modes": self.points,
            "critical_speeds_rpm": self.critical.critical_speeds_rpm,
        })
    }

    /// Long-format CSV: `speed_rpm,mode,freq_hz,damping_ratio,whirl,kappa`.
    pub fn write_csv(&self, path: &Path) -> Result<(), LinearError> {
        let mut s = String::from("speed_rpm,mode,freq_hz,damping_ratio,whirl,kappa\n");
        for (rpm, pts) in self.speeds_rpm.iter().zip(&self.points) {
            for (i, p) in pts.iter().enumerate() {
                s.push_str(&format!(
                    "{},{},{},{},{},{}\n",
                    rpm,
                    i + 1,
                    p.freq_hz,
                    p.damping_ratio,
                    p.whirl.as_str(),
                    p.kappa
                ));
            }
        }
        Ok(plot::write_text(path, &s)?)
    }

    /// Campbell diagram: one grey line per mode, markers coloured by whirl, the 1x line and the critical speeds.
    pub fn write_png(&self, path: &Path) -> Result<(), LinearError> {
        let n_modes = self.points.iter().map(Vec::len).min().unwrap_or(0);
        let mut chart = Chart::new("Campbell diagram", "speed [rpm]", "damped natural frequency [Hz]");
        for i in 0..n_modes {
            let f: Vec<f64> = self.points.iter().map(|p| p[i].freq_hz).collect();
            chart.push(Series::line("", self.speeds_rpm.clone(), f).with_color(7));
        }
        for (whirl, color) in [(Whirl::Forward, 0), (Whirl::Backward, 1), (Whirl::Planar, 7)] {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for (rpm, pts) in self.speeds_rpm.iter().zip(&self.points) {
                for p in pts.iter().filter(|p| p.whirl == whirl) {
                    x.push(*rpm);
                    y.push(p.freq_hz);
                }
            }
            if !x.is_empty() {
                chart.push(Series::points(whirl.as_str(), x, y).with_color(color));
            }
        }
        let top = self.speeds_rpm.last().copied().unwrap_or(0.0);
        chart.push(Series::dashed("1x", vec![0.0, top], vec![0.0, top / 60.0]).with_color(2));
        let c = &self.critical.critical_speeds_rpm;
        if !c.is_empty() {
            chart.push(
                Series::points(
                    "critical speeds",
                    c.iter().map(|c| c.rpm).collect(),
                    c.iter().map(|c| c.freq_hz).collect(),
                )
                .with_color(3),
            );
        }
        let fmax = self.points.iter().flatten().map(|p| p.freq_hz).fold(top / 60.0, f64::max);
        let chart = chart.x_range(0.0, top.max(1.0)).y_range(0.0, 1.05 * fmax.max(1.0));
        Ok(plot::line_chart(path, &chart)?)
    }

    /// `campbell.csv`, `campbell.png`, `critical_speeds.json` in `dir`.
    pub fn write_all(&self, dir: &Path) -> Result<(), LinearError> {
        self.write_csv(&dir.join("campbell.csv"))?;
        self.write_png(&dir.join("campbell.png"))?;
        let json = serde_json::to_string_pretty(&self.critical.to_json()).unwrap_or_default();
        Ok(plot::write_text(&dir.join("critical_speeds.json"), &json)?)
    }
}
