//! Campbell diagram (damped frequencies against spin speed) with mode tracking, and critical speeds
//! (intersections with 1x).
//!
//! Each grid speed gets a full state-space eigen-solve (speeds in parallel). Two views of the same modes are kept:
//!
//! * Sorted: `points[speed][i]` is the i-th lowest damped frequency at each speed. That curve is continuous in
//!   speed even where modes cross, so a sign change of `f_i(Omega) - Omega / 2 pi` between grid speeds brackets a
//!   critical speed. The root is then found by secant iteration in which the eigenpair is carried along by Newton
//!   polishing on the banded pencil (the speed moves by tiny amounts near the root, far less than the gyroscopic
//!   split of a pair, so the tracked pair cannot jump to its partner); the seed comes from a full solve at the
//!   linearly interpolated crossing. The critical speeds come from this view only.
//! * Tracked: `curves[c]` follows one physical mode across speed. Where a forward mode of one pair crosses a
//!   backward mode of another, the sorted curves swap partners, which reads as a mode changing its whirl; the
//!   tracked curve keeps its whirl. Between consecutive grid speeds the modes are matched by the modal assurance
//!   criterion ([`mac`]) of their complex shapes, with the assignment that maximises the total MAC
//!   ([`max_score_assignment`], Kuhn-Munkres, exact). Forward and backward shapes with near-circular orbits are
//!   nearly orthogonal (exactly so on isotropic bearings), so a crossing of opposite whirls is matched without
//!   ambiguity. `EXTRA_TRACKED` modes above the reported ones are tracked too, so that a mode entering the window
//!   from above is matched among them instead of taking a reported curve; the reported curves are the `n_modes`
//!   lowest at the first speed. `link_mac` records the MAC of every step; a low value means the grid is too
//!   coarse or the curve left the tracked window.
//!
//! A step from rest is matched by frequency order instead: at 0 rpm there is no gyroscopic coupling and the
//! members of a pair are degenerate (any combination is a mode) or split by the bearing anisotropy into planar x
//! and y modes, whereas at the next speed they are the backward and the forward whirl. A planar shape has MAC 1/2
//! with either whirl, so the MAC cannot decide; the lower rest mode joins the curve that is lower at the first
//! non-zero speed (the backward one, which is the continuous branch since the first step is small against the
//! gap between pairs). The `link_mac` of that step is the whirl-independent MAC of the orbit-size profiles along
//! the shaft ([`Mode::major_axis_by_node`]), which checks that the rest mode belongs to the same pair.

use super::cband::C64;
use super::modal::{mac, ModalResult, Mode, Whirl};
use super::{arg_err, check_rpm, LinearError, LinearRotor};
use crate::spec::{rad_s_to_rpm, rpm_to_rad_s};
use nalgebra::DVector;
use plots::{self as plot, Chart, Mark, Series};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Modes tracked above the reported ones (two pairs), see the module doc.
const EXTRA_TRACKED: usize = 4;

/// Logarithmic decrement bands of the Campbell markers: `(from, to, name)`; API 617's stability threshold is 0.1.
pub const LOG_DEC_BANDS: [(f64, f64, &str); 4] =
    [(f64::NEG_INFINITY, 0.1, "< 0.1"), (0.1, 0.3, "0.1 - 0.3"), (0.3, 1.0, "0.3 - 1"), (1.0, f64::INFINITY, ">= 1")];
const LOG_DEC_COLORS: [usize; 4] = [3, 1, 2, 4];

/// Logarithmic decrement `2 pi zeta / sqrt(1 - zeta^2)` of a damping ratio.
pub fn log_dec(zeta: f64) -> f64 {
    2.0 * std::f64::consts::PI * zeta / (1.0 - zeta * zeta).max(f64::MIN_POSITIVE).sqrt()
}

/// Below this `link_mac` a tracked curve is reported as unreliable (grid too coarse or the mode left the window).
pub const LOW_LINK_MAC: f64 = 0.5;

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

/// One physical mode followed across speed (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampbellCurve {
    /// 1-based curve number: the curve's rank in frequency at the first speed.
    pub curve: usize,
    /// Majority whirl of the curve at the speeds > 0 (at rest a pair has no whirl of its own: planar x and y modes,
    /// or an arbitrary combination of a degenerate pair).
    pub whirl: Whirl,
    /// 1-based frequency-order position of the curve's mode at each speed (above the number of reported modes
    /// where the curve has risen out of the sorted window).
    pub mode: Vec<usize>,
    /// The curve's mode at each speed.
    pub points: Vec<CampbellPoint>,
    /// MAC between the curve's shapes at speeds `k` and `k + 1` (from rest: of the orbit-size profiles).
    pub link_mac: Vec<f64>,
}

impl CampbellCurve {
    /// The weakest link of the curve (1 for a curve of one speed).
    pub fn min_link_mac(&self) -> f64 {
        self.link_mac.iter().copied().fold(1.0, f64::min)
    }
}

/// Campbell data: sorted `points[speed][mode]` and tracked `curves[curve]`.
#[derive(Debug, Clone)]
pub struct CampbellResult {
    pub speeds_rpm: Vec<f64>,
    /// The `n_modes` lowest modes at each speed in frequency order.
    pub points: Vec<Vec<CampbellPoint>>,
    /// The `n_modes` modes lowest at the first speed, each followed across speed.
    pub curves: Vec<CampbellCurve>,
    pub critical: CriticalSpeeds,
    /// The rotor's stations and operating speed (marked on the diagram when known).
    pub layout: Option<crate::drawing::RotorLayout>,
}

fn point(m: &Mode) -> CampbellPoint {
    CampbellPoint { freq_hz: m.freq_hz, damping_ratio: m.damping_ratio, whirl: m.whirl, kappa: m.kappa }
}

/// Optimal assignment for a square score matrix: the permutation `p` (row `i` -> column `p[i]`) maximising
/// `sum_i score[i][p[i]]`. Kuhn-Munkres with row and column potentials (the O(n^3) shortest augmenting path
/// form), exact. Non-finite scores count as 0; missing entries of a short row count as 0.
pub fn max_score_assignment(score: &[Vec<f64>]) -> Vec<usize> {
    let n = score.len();
    // minimise cost = -score, 1-based arrays with column 0 as the virtual start of each augmenting path
    let cost = |i: usize, j: usize| -> f64 {
        let v = score.get(i - 1).and_then(|r| r.get(j - 1)).copied().unwrap_or(0.0);
        if v.is_finite() {
            -v
        } else {
            0.0
        }
    };
    let (mut u, mut v) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    // p[j]: row matched to column j (0 = none); way[j]: previous column on the augmenting path
    let (mut p, mut way) = (vec![0usize; n + 1], vec![0usize; n + 1]);
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let (mut delta, mut j1) = (f64::INFINITY, 0);
            for j in 1..=n {
                if !used[j] {
                    let cur = cost(i0, j) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            // all costs are finite, so while a row is unmatched some unused column gives a finite delta: no exit here
            if j1 == 0 {
                break;
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        // augment along the path back to the virtual column
        while j0 != 0 {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
        }
    }
    let mut row_to_col = vec![0; n];
    for j in 1..=n {
        if p[j] > 0 {
            row_to_col[p[j] - 1] = j - 1;
        }
    }
    row_to_col
}

/// Whirl-independent MAC of two modes: of their orbit semi-major axes along the shaft.
fn profile_mac(a: &Mode, b: &Mode) -> f64 {
    let c = |m: &Mode| DVector::from_iterator(m.shape.len() / 4, m.major_axis_by_node().into_iter().map(C64::from));
    mac(&c(a), &c(b))
}

/// Follow every mode of `grid` (the same number at each speed) across speed: `chains[c][k]` is the position in
/// `grid[k].modes` of the mode that chain `c` (position `c` at the first speed) has reached, with the MAC of each
/// step in `macs[c][k]`. See the module doc.
fn track(grid: &[ModalResult]) -> (Vec<Vec<usize>>, Vec<Vec<f64>>) {
    let n = grid.first().map_or(0, |r| r.modes.len());
    let mut chains: Vec<Vec<usize>> = (0..n).map(|c| vec![c]).collect();
    let mut macs: Vec<Vec<f64>> = vec![Vec::new(); n];
    for w in grid.windows(2) {
        let (a, b) = (&w[0].modes, &w[1].modes);
        let from_rest = w[0].speed_rpm == 0.0;
        let score: Vec<Vec<f64>> = if from_rest {
            Vec::new()
        } else {
            a.iter().map(|x| b.iter().map(|y| mac(&x.shape, &y.shape)).collect()).collect()
        };
        let next: Vec<usize> = if from_rest { (0..n).collect() } else { max_score_assignment(&score) };
        for (chain, m) in chains.iter_mut().zip(macs.iter_mut()) {
            let i = chain[chain.len() - 1];
            let j = next[i];
            m.push(if from_rest { profile_mac(&a[i], &b[j]) } else { score[i][j] });
            chain.push(j);
        }
    }
    (chains, macs)
}

/// Majority whirl over the points at speeds > 0 (all points when no speed is > 0); ties go to forward, then
/// backward.
fn majority_whirl(speeds_rpm: &[f64], points: &[CampbellPoint]) -> Whirl {
    let moving: Vec<&CampbellPoint> =
        speeds_rpm.iter().zip(points).filter(|(s, _)| **s > 0.0).map(|(_, p)| p).collect();
    let pts: Vec<&CampbellPoint> = if moving.is_empty() { points.iter().collect() } else { moving };
    let count = |w: Whirl| pts.iter().filter(|p| p.whirl == w).count();
    [Whirl::Forward, Whirl::Backward, Whirl::Planar]
        .into_iter()
        .rev()
        .max_by_key(|&w| count(w))
        .unwrap_or(Whirl::Planar)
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
        let ndof = self.ndof();
        if n_modes == 0 || n_modes > ndof {
            return Err(arg_err("number of modes", n_modes, format!("an integer in 1..={ndof}")));
        }
        let mut grid = self.modal_grid(speeds_rpm, (n_modes + EXTRA_TRACKED).min(ndof))?;
        // the same number of modes at every speed, so each tracking step is a square assignment (a speed with
        // fewer oscillatory modes, some overdamped, limits all)
        let n_track = grid.iter().map(|r| r.modes.len()).min().unwrap_or(0);
        grid.iter_mut().for_each(|r| r.modes.truncate(n_track));
        let n_report = n_modes.min(n_track);
        // the sorted curves of the reported modes only: the extra tracked modes add no critical speeds
        let critical = self.criticals_from_grid(&grid, n_report, speeds_rpm[speeds_rpm.len() - 1])?;
        let points = grid.iter().map(|r| r.modes[..n_report].iter().map(point).collect()).collect();
        let (chains, macs) = track(&grid);
        let curves = chains
            .into_iter()
            .zip(macs)
            .take(n_report)
            .enumerate()
            .map(|(c, (chain, link_mac))| {
                let pts: Vec<CampbellPoint> = chain.iter().zip(&grid).map(|(&i, r)| point(&r.modes[i])).collect();
                CampbellCurve {
                    curve: c + 1,
                    whirl: majority_whirl(speeds_rpm, &pts),
                    mode: chain.iter().map(|i| i + 1).collect(),
                    points: pts,
                    link_mac,
                }
            })
            .collect();
        Ok(CampbellResult { speeds_rpm: speeds_rpm.to_vec(), points, curves, critical, layout: self.layout.clone() })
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
        self.criticals_from_grid(&grid, n_modes, max_rpm)
    }

    /// Critical speeds of the sorted curves of the lowest `n_modes` modes of `grid`.
    fn criticals_from_grid(
        &self,
        grid: &[ModalResult],
        n_modes: usize,
        max_rpm: f64,
    ) -> Result<CriticalSpeeds, LinearError> {
        let n_modes = grid.iter().map(|r| r.modes.len()).fold(n_modes, usize::min);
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

    /// The label of each critical speed on the plots: `(rpm, freq_hz, text)`, the text the speed rounded to 1 rpm
    /// and the whirl (`F` forward, `B` backward, `P` planar).
    pub fn labels(&self) -> Vec<(f64, f64, String)> {
        self.critical_speeds_rpm
            .iter()
            .map(|c| {
                let w = match c.whirl {
                    Whirl::Forward => "F",
                    Whirl::Backward => "B",
                    Whirl::Planar => "P",
                };
                (c.rpm, c.freq_hz, format!("{:.0} rpm {w}", c.rpm))
            })
            .collect()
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
    /// `{"speeds_rpm", "modes": [[sorted points per speed]], "curves": [{"curve", "whirl", "mode", "points",
    /// "link_mac"}], "critical_speeds_rpm"}`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "speeds_rpm": self.speeds_rpm,
            "modes": self.points,
            "curves": self.curves,
            "critical_speeds_rpm": self.critical.critical_speeds_rpm,
        })
    }

    /// The weakest MAC link over all tracked curves (1 when there is no step).
    pub fn min_link_mac(&self) -> f64 {
        self.curves.iter().map(CampbellCurve::min_link_mac).fold(1.0, f64::min)
    }

    /// One line per tracked curve: whirl, frequency at the first and last speed, weakest MAC link.
    pub fn curves_table(&self) -> String {
        let mut out = String::from(" curve   whirl      f(first) [Hz]   f(last) [Hz]   min MAC\n");
        for c in &self.curves {
            let f = |p: Option<&CampbellPoint>| p.map_or(f64::NAN, |p| p.freq_hz);
            out.push_str(&format!(
                "{:6}   {:<9} {:14.3} {:14.3} {:9.4}\n",
                c.curve,
                c.whirl.as_str(),
                f(c.points.first()),
                f(c.points.last()),
                c.min_link_mac()
            ));
        }
        let weakest = self.min_link_mac();
        if weakest < LOW_LINK_MAC {
            out.push_str(&format!(
                "warning: weakest MAC link {weakest:.3} < {LOW_LINK_MAC}: use more speed points or modes\n"
            ));
        }
        out
    }

    /// Long-format CSV: `speed_rpm,mode,freq_hz,damping_ratio,whirl,kappa,curve`. One row per sorted mode
    /// (`mode` = frequency-order position) and speed, with `curve` the tracked curve through it (empty for a mode
    /// that entered from above and is on no reported curve); a curve that has risen above the sorted window adds
    /// its own rows.
    pub fn write_csv(&self, path: &Path) -> Result<(), LinearError> {
        let mut s = String::from("speed_rpm,mode,freq_hz,damping_ratio,whirl,kappa,curve\n");
        for (k, (rpm, pts)) in self.speeds_rpm.iter().zip(&self.points).enumerate() {
            let mut rows: std::collections::BTreeMap<usize, (CampbellPoint, Option<usize>)> =
                pts.iter().enumerate().map(|(i, p)| (i + 1, (*p, None))).collect();
            for c in &self.curves {
                if let (Some(&mode), Some(p)) = (c.mode.get(k), c.points.get(k)) {
                    rows.entry(mode).or_insert((*p, None)).1 = Some(c.curve);
                }
            }
            for (mode, (p, curve)) in rows {
                s.push_str(&format!(
                    "{},{},{},{},{},{},{}\n",
                    rpm,
                    mode,
                    p.freq_hz,
                    p.damping_ratio,
                    p.whirl.as_str(),
                    p.kappa,
                    curve.map_or(String::new(), |c| c.to_string())
                ));
            }
        }
        Ok(plot::write_text(path, &s)?)
    }

    /// The label of each critical speed on the diagram ([`CriticalSpeeds::labels`]).
    pub fn critical_labels(&self) -> Vec<(f64, f64, String)> {
        self.critical.labels()
    }

    /// Campbell diagram: one line per tracked curve (forward solid, backward dashed), markers at the grid speeds
    /// coloured by the logarithmic decrement band ([`LOG_DEC_BANDS`]), the 1x and 2x lines, the critical speeds
    /// labelled in rpm, the operating speed when known; the legend beside the plot.
    pub fn write_png(&self, path: &Path) -> Result<(), LinearError> {
        let mut chart = Chart::new("Campbell diagram", "speed [rpm]", "damped natural frequency [Hz]").size(1200, 750);
        let mut labelled = Vec::new();
        for c in &self.curves {
            let (color, dashed) = match c.whirl {
                Whirl::Forward => (0, false),
                Whirl::Backward => (0, true),
                Whirl::Planar => (7, false),
            };
            // one legend entry per whirl
            let label = if labelled.contains(&c.whirl) { String::new() } else { format!("{} whirl", c.whirl.as_str()) };
            labelled.push(c.whirl);
            let f: Vec<f64> = c.points.iter().map(|p| p.freq_hz).collect();
            let s = if dashed {
                Series::dashed(label, self.speeds_rpm.clone(), f)
            } else {
                Series::line(label, self.speeds_rpm.clone(), f)
            };
            chart.push(s.with_color(color));
        }
        for (k, &(lo, hi, name)) in LOG_DEC_BANDS.iter().enumerate() {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for c in &self.curves {
                for (rpm, p) in self.speeds_rpm.iter().zip(&c.points) {
                    let ld = log_dec(p.damping_ratio);
                    if ld >= lo && ld < hi {
                        x.push(*rpm);
                        y.push(p.freq_hz);
                    }
                }
            }
            chart.push(Series::points(format!("log dec {name}"), x, y).with_color(LOG_DEC_COLORS[k]));
        }
        let top = self.speeds_rpm.last().copied().unwrap_or(0.0);
        chart.push(Series::line("1x", vec![0.0, top], vec![0.0, top / 60.0]).with_color(7));
        chart.push(Series::dashed("2x", vec![0.0, top], vec![0.0, 2.0 * top / 60.0]).with_color(7));
        let labels = self.critical_labels();
        if !labels.is_empty() {
            chart.push(
                Series::points(
                    "critical speed (1x)",
                    labels.iter().map(|c| c.0).collect(),
                    labels.iter().map(|c| c.1).collect(),
                )
                .with_color(3),
            );
        }
        // alternate the label side so that the two members of a split pair do not overprint
        for (k, (rpm, f, text)) in labels.into_iter().enumerate() {
            let offset_px = if k % 2 == 0 { (-110, -22) } else { (10, 4) };
            chart.marks.push(Mark::Text { x: rpm, y: f, text, offset_px, dot: false, color: Some(3) });
        }
        if let Some(l) = &self.layout {
            if l.operating_rpm <= top {
                chart.marks.push(Mark::VLine {
                    x: l.operating_rpm,
                    label: format!("operating {:.0} rpm", l.operating_rpm),
                    color: None,
                });
            }
        }
        let curve_points = self.curves.iter().flat_map(|c| &c.points);
        let fmax = self.points.iter().flatten().chain(curve_points).map(|p| p.freq_hz).fold(top / 60.0, f64::max);
        let chart = chart.x_range(0.0, top.max(1.0)).y_range(0.0, 1.05 * fmax.max(1.0));
        Ok(plot::line_chart(path, &chart)?)
    }

    /// `campbell.csv`, `campbell.png`, `campbell.json` (sorted and tracked) and `critical_speeds.json` in `dir`.
    pub fn write_all(&self, dir: &Path) -> Result<(), LinearError> {
        self.write_csv(&dir.join("campbell.csv"))?;
        self.write_png(&dir.join("campbell.png"))?;
        let json = serde_json::to_string_pretty(&self.to_json()).unwrap_or_default();
        plot::write_text(&dir.join("campbell.json"), &json)?;
        let json = serde_json::to_string_pretty(&self.critical.to_json()).unwrap_or_default();
        Ok(plot::write_text(&dir.join("critical_speeds.json"), &json)?)
    }
}
