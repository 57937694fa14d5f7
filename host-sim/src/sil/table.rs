//! The compare table: one row per law over the steady part of its run, relative to the uncontrolled row, and the
//! verdict against fixed currents (amplitude per watt).

use serde::Serialize;

use super::run::LoopRun;
use super::stats::{reduction_pct, CurrentStats, FrameCounters, MinMeanMax};
use rotor::transmitted::ForceMaxima;

/// The steady part of a run: samples with `time >= from_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SteadyWindow {
    pub from_s: f64,
    pub to_s: f64,
    /// Revolutions at the run's final speed the window spans.
    pub revolutions: f64,
}

impl SteadyWindow {
    /// The last `revolutions` revolutions of a run ending at `end_s` at `speed_rad_s`.
    pub fn last_revolutions(end_s: f64, speed_rad_s: f64, revolutions: f64) -> Self {
        let span = revolutions * std::f64::consts::TAU / speed_rad_s;
        SteadyWindow { from_s: end_s - span, to_s: end_s, revolutions }
    }
}

/// One row of the compare table; field names are the CLI's JSON contract.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareRow {
    pub law: String,
    pub radius_um: MinMeanMax,
    pub reduction_max_pct: f64,
    pub reduction_mean_pct: f64,
    pub current_a: CurrentStats,
    pub coil_power_w: f64,
    pub damper_force_n_max: f64,
    pub frames: FrameCounters,
    /// Transmitted forces, max over the window (N).
    pub force_n: ForceMaxima,
    /// The constant current with the same max radius and its coil power (from a fine constant-current sweep);
    /// `None` where no sweep ran or no current up to `I_max` reaches the radius.
    pub vs_fixed_current: Option<FixedCurrentMatch>,
    /// Share of the window's periods commanded at 0 A and at `I_max` (%); `None` where not evaluated.
    pub current_at_bounds_pct: Option<BoundsPct>,
    /// Share of the window's periods in which the controller was not `Running` (the safe current applied), %,
    /// and the fault flags it reported in the window; `None` for host-side commanders.
    pub law_off_pct: Option<f64>,
    pub fault_flags: u16,
}

/// The constant current that gives a row's max radius.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FixedCurrentMatch {
    pub current_a: f64,
    pub power_w: f64,
}

/// Share of periods at the ends of the current range (%).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoundsPct {
    pub zero: f64,
    pub max: f64,
}

/// Share of the window's periods whose command was 0 A or `i_max_a` (%).
pub fn bounds_pct(run: &LoopRun, window: &SteadyWindow, i_max_a: f64) -> Option<BoundsPct> {
    let tr = &run.trace;
    let idx: Vec<usize> = (0..tr.len()).filter(|&i| tr.time_s[i] >= window.from_s - 1e-12).collect();
    if idx.is_empty() {
        return None;
    }
    // f32 commands of the controller: within 1e-6 A of an end is at it
    let share =
        |f: &dyn Fn(f64) -> bool| 100.0 * idx.iter().filter(|&&i| f(tr.command_a[i])).count() as f64 / idx.len() as f64;
    Some(BoundsPct { zero: share(&|c| c <= 1e-6), max: share(&|c| c >= i_max_a - 1e-6) })
}

/// The least constant current whose steady max radius is `radius_um`, from a sweep of `(current_a, radius_max_um)`
/// points, interpolated linearly in current between the first bracketing pair from 0 A up; `None` when no current of
/// the sweep is small enough. A radius at or above the 0 A orbit needs no current.
pub fn fixed_current_for_radius(sweep: &[(f64, f64)], radius_um: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = sweep.iter().copied().filter(|(i, r)| i.is_finite() && r.is_finite()).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let first = *pts.first()?;
    if radius_um >= first.1 {
        return Some(first.0);
    }
    pts.windows(2).find(|w| w[1].1 <= radius_um).map(|w| {
        let ((i0, r0), (i1, r1)) = (w[0], w[1]);
        if r0 > r1 {
            i0 + (r0 - radius_um) / (r0 - r1) * (i1 - i0)
        } else {
            i1
        }
    })
}

impl CompareRow {
    /// Names of [`Self::values`], for CSV headers.
    pub const CSV_COLUMNS: [&'static str; 12] = [
        "radius_min_um",
        "radius_mean_um",
        "radius_max_um",
        "reduction_max_pct",
        "reduction_mean_pct",
        "current_rms_a",
        "current_max_a",
        "coil_power_w",
        "damper_force_n_max",
        "frames_sent",
        "frames_received",
        "frames_rejected",
    ];

    /// Every number of the row, in [`Self::CSV_COLUMNS`] order.
    pub fn values(&self) -> [f64; 12] {
        let f = &self.frames;
        [
            self.radius_um.min,
            self.radius_um.mean,
            self.radius_um.max,
            self.reduction_max_pct,
            self.reduction_mean_pct,
            self.current_a.rms,
            self.current_a.max,
            self.coil_power_w,
            self.damper_force_n_max,
            f.sent as f64,
            f.received as f64,
            f.rejected as f64,
        ]
    }
}

/// Statistics of a run over a window, before the reductions (which need the uncontrolled row).
pub fn row_of(law: &str, run: &LoopRun, window: &SteadyWindow, coil_resistance_ohm: f64) -> Option<CompareRow> {
    let tr = &run.trace;
    let idx: Vec<usize> = (0..tr.len()).filter(|&i| tr.time_s[i] >= window.from_s - 1e-12).collect();
    let radius = MinMeanMax::of(idx.iter().map(|&i| tr.disc_radius_m(i)))?.scaled(1e6);
    let sq_mean = idx.iter().map(|&i| tr.current_sq_a2[i]).sum::<f64>() / idx.len() as f64;
    let i_max = idx.iter().map(|&i| tr.coil_current_a[i]).fold(0.0, f64::max);
    let f_max = idx.iter().map(|&i| tr.damper_force_n[i]).fold(0.0, f64::max);
    let force_n = ForceMaxima {
        bearing_max: idx.iter().map(|&i| tr.bearing_force_n[i]).fold(0.0, f64::max),
        damper_max: f_max,
        total_max: idx.iter().map(|&i| tr.total_force_n[i]).fold(0.0, f64::max),
    };
    let modes: Vec<f64> = idx.iter().filter_map(|&i| tr.mode_code.get(i).copied()).filter(|m| m.is_finite()).collect();
    let running = f64::from(controller_core::supervisor::Mode::Running as u8);
    let law_off_pct = (!modes.is_empty())
        .then(|| 100.0 * modes.iter().filter(|&&m| m != running).count() as f64 / modes.len() as f64);
    let fault_flags = idx
        .iter()
        .filter_map(|&i| tr.fault_flags.get(i).copied())
        .filter(|f| f.is_finite())
        .fold(0u16, |acc, f| acc | f as u16);
    Some(CompareRow {
        law: law.to_string(),
        law_off_pct,
        fault_flags,
        radius_um: radius,
        reduction_max_pct: 0.0,
        reduction_mean_pct: 0.0,
        current_a: CurrentStats { rms: sq_mean.sqrt(), max: i_max },
        coil_power_w: sq_mean * coil_resistance_ohm,
        damper_force_n_max: f_max,
        frames: run.frames,
        force_n,
        vs_fixed_current: None,
        current_at_bounds_pct: None,
    })
}

/// Fill the reductions of every row relative to `reference` (the uncontrolled row).
pub fn set_reductions(rows: &mut [CompareRow], reference: &MinMeanMax) {
    for r in rows {
        r.reduction_max_pct = reduction_pct(r.radius_um.max, reference.max);
        r.reduction_mean_pct = reduction_pct(r.radius_um.mean, reference.mean);
    }
}

/// Max radius a fixed current achieves for a given coil power, interpolated along the constant-current sweep
/// (`(power_w, radius_max_um)` points). Beyond the sweep's ends the end values hold: more power than the largest
/// fixed current buys nothing a fixed current could show.
pub fn fixed_current_radius_at(sweep: &[(f64, f64)], power_w: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = sweep.iter().copied().filter(|(p, r)| p.is_finite() && r.is_finite()).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (first, last) = (*pts.first()?, *pts.last()?);
    if power_w <= first.0 {
        return Some(first.1);
    }
    if power_w >= last.0 {
        return Some(last.1);
    }
    let j = pts.iter().position(|p| p.0 >= power_w)?;
    let (a, b) = (pts[j - 1], pts[j]);
    let w = if b.0 > a.0 { (power_w - a.0) / (b.0 - a.0) } else { 0.0 };
    Some(a.1 + w * (b.1 - a.1))
}

/// Verdict of a law against fixed currents: `Some(margin_um)` = fixed-current max radius at the law's power minus
/// the law's max radius (positive: the law does better than a fixed current of the same power).
pub fn margin_vs_fixed_um(row: &CompareRow, sweep: &[(f64, f64)]) -> Option<f64> {
    fixed_current_radius_at(sweep, row.coil_power_w).map(|r| r - row.radius_um.max)
}

/// The human-readable table. `sweep` is the constant-current `(power_w, radius_max_um)` curve; rows named in
/// `baselines` are marked as such instead of judged.
pub fn format_table(rows: &[CompareRow], sweep: &[(f64, f64)], is_baseline: impl Fn(&str) -> bool) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<14} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>6} {:>7} {:>7} {:>17}  {}\n",
        "law",
        "r_min",
        "r_mean",
        "r_max",
        "red_max",
        "red_mean",
        "I_rms",
        "I_max",
        "P_coil",
        "F_max",
        "frames s/r/rej",
        "vs fixed current (same power)"
    ));
    s.push_str(&format!(
        "{:<14} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>6} {:>7} {:>7} {:>17}\n",
        "", "um", "um", "um", "%", "%", "A", "A", "W", "N", ""
    ));
    for r in rows {
        let verdict = if is_baseline(&r.law) {
            "baseline".to_string()
        } else {
            match margin_vs_fixed_um(r, sweep) {
                // Within 0.05 um the law is indistinguishable from a fixed current of the same power.
                Some(m) if m.abs() < 0.05 => "same as fixed current".to_string(),
                Some(m) if m > 0.0 => format!("BETTER by {m:.1} um"),
                Some(m) => format!("worse by {:.1} um", -m),
                None => "-".into(),
            }
        };
        s.push_str(&format!(
            "{:<14} {:>8.2} {:>8.2} {:>8.2} {:>8.1} {:>8.1} {:>7.3} {:>6.3} {:>7.3} {:>7.3} {:>17}  {}\n",
            r.law,
            r.radius_um.min,
            r.radius_um.mean,
            r.radius_um.max,
            r.reduction_max_pct,
            r.reduction_mean_pct,
            r.current_a.rms,
            r.current_a.max,
            r.coil_power_w,
            r.damper_force_n_max,
            format!("{}/{}/{}", r.frames.sent, r.frames.received, r.frames.rejected),
            verdict
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_along_the_fixed_current_curve() {
        let sweep = [(0.0, 100.0), (1.25, 80.0), (5.0, 60.0), (20.0, 50.0)];
        assert_eq!(fixed_current_radius_at(&sweep, 0.0), Some(100.0));
        assert_eq!(fixed_current_radius_at(&sweep, 3.125), Some(70.0));
        assert_eq!(fixed_current_radius_at(&sweep, 50.0), Some(50.0));
        assert_eq!(fixed_current_radius_at(&[], 1.0), None);
    }

    #[test]
    fn least_fixed_current_for_a_radius() {
        let sweep = [(0.5, 90.0), (0.0, 120.0), (1.0, 70.0), (1.5, 60.0)];
        assert_eq!(fixed_current_for_radius(&sweep, 130.0), Some(0.0));
        assert_eq!(fixed_current_for_radius(&sweep, 105.0), Some(0.25));
        assert_eq!(fixed_current_for_radius(&sweep, 80.0), Some(0.75));
        assert_eq!(fixed_current_for_radius(&sweep, 60.0), Some(1.5));
        assert_eq!(fixed_current_for_radius(&sweep, 59.0), None, "beyond I_max");
        // a radius the curve passes twice: the smaller current
        let bump = [(0.0, 100.0), (1.0, 80.0), (2.0, 90.0), (3.0, 70.0)];
        assert_eq!(fixed_current_for_radius(&bump, 85.0), Some(0.75));
    }
}
