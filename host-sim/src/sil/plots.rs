//! CSV and PNG output of SIL runs, after the paper's Figs. 7-15 (disc orbit against the uncontrolled one, radius
//! and coil current against time) plus the summary charts of a compare (amplitude per law, amplitude against coil
//! power with the fixed-current curve).

use std::path::Path;

use super::run::{LoopRun, Trace};
use super::table::{CompareRow, SteadyWindow};
use plots::{
    bar_chart, line_chart, orbit_plot, stacked_charts, write_csv_labelled, write_text, BarChart, Chart, Mark,
    PlotError, Series,
};

/// File-name-safe form of a label.
pub fn slug(label: &str) -> String {
    label.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect()
}

/// Samples of `trace` at or after `from_s`, in um: `(x, y)`.
fn orbit_um(trace: &Trace, from_s: f64) -> (Vec<f64>, Vec<f64>) {
    let idx = (0..trace.len()).filter(|&i| trace.time_s[i] >= from_s);
    idx.map(|i| (trace.disc_x_m[i] * 1e6, trace.disc_y_m[i] * 1e6)).unzip()
}

fn radius_um(trace: &Trace) -> Vec<f64> {
    (0..trace.len()).map(|i| trace.disc_radius_m(i) * 1e6).collect()
}

/// The full time series of a run as tidy CSV: the run's `labels` (law, and parameter and value where varied) as
/// leading columns, then `time_s, speed_rpm, disc_x_um, disc_y_um, disc_radius_um, command_a, ...` (the units of
/// every other command's CSV).
pub fn write_trace_csv(path: &Path, labels: &[(&str, &str)], trace: &Trace) -> Result<(), PlotError> {
    let um = |v: &[f64]| v.iter().map(|x| x * 1e6).collect::<Vec<f64>>();
    let r: Vec<f64> = (0..trace.len()).map(|i| trace.disc_radius_m(i) * 1e6).collect();
    // rounded to 1e-6 rpm: 1000 rpm reads 1000, not the 999.9999999999999 of the rad/s round trip
    let rpm: Vec<f64> =
        trace.speed_rad_s.iter().map(|w| (w * 60.0 / std::f64::consts::TAU * 1e6).round() / 1e6).collect();
    write_csv_labelled(
        path,
        labels,
        &[
            "time_s",
            "speed_rpm",
            "disc_x_um",
            "disc_y_um",
            "disc_radius_um",
            "command_a",
            "coil_current_a",
            "viscosity_pa_s",
            "damper_force_n",
            "damper_x_um",
            "damper_y_um",
            "disc_radius_est_um",
            "mode_code",
            "fault_flags",
        ],
        &[
            &trace.time_s,
            &rpm,
            &um(&trace.disc_x_m),
            &um(&trace.disc_y_m),
            &r,
            &trace.command_a,
            &trace.coil_current_a,
            &trace.viscosity_pa_s,
            &trace.damper_force_n,
            &um(&trace.damper_x_m),
            &um(&trace.damper_y_m),
            &um(&trace.radius_est_m),
            &trace.mode_code,
            &trace.fault_flags,
        ],
    )
}

/// Orbit, radius, envelope and current plots of one law against the uncontrolled run, plus its CSV. A law that
/// holds a vibration limit gets its setpoint (`setpoint_um`) drawn on the envelope.
/// A SIL orbit plot draws the damper clearance circle once the journal's orbit exceeds this share of it (the
/// title always gives the share).
pub const CLEARANCE_CIRCLE_SHARE: f64 = 0.4;

/// The steady window an orbit is drawn over and the damper clearance drawn with it.
pub struct OrbitFrame<'a> {
    pub window: &'a SteadyWindow,
    pub clearance_um: f64,
}

pub fn write_case(
    dir: &Path,
    label: &str,
    run: &LoopRun,
    uncontrolled: &LoopRun,
    orbit: &OrbitFrame,
    setpoint_um: Option<f64>,
) -> Result<(), PlotError> {
    let window = orbit.window;
    let s = slug(label);
    write_trace_csv(&dir.join(format!("trace_{s}.csv")), &[("law", label)], &run.trace)?;
    let (ux, uy) = orbit_um(&uncontrolled.trace, window.from_s);
    let (lx, ly) = orbit_um(&run.trace, window.from_s);
    let tr = &run.trace;
    let (jx, jy): (Vec<f64>, Vec<f64>) = (0..tr.len())
        .filter(|&i| tr.time_s[i] >= window.from_s)
        .map(|i| (tr.damper_x_m[i] * 1e6, tr.damper_y_m[i] * 1e6))
        .unzip();
    let c = orbit.clearance_um;
    let journal_max = jx.iter().zip(&jy).map(|(x, y)| x.hypot(*y)).fold(0.0, f64::max);
    let mut orbit = Chart::new(
        format!(
            "Orbits, steady part: {label} vs I = 0 (journal at {:.0} % of the {c:.0} um clearance)",
            100.0 * journal_max / c
        ),
        "x (um)",
        "y (um)",
    )
    .with(Series::dashed("disc, I = 0", ux, uy))
    .with(Series::line(format!("disc, {label}"), lx, ly))
    .with(Series::line(format!("damper journal, {label}"), jx, jy));
    // the circle only where the journal comes near it: drawn always, it shrinks a 10 % orbit to a dot
    if journal_max > CLEARANCE_CIRCLE_SHARE * c {
        let turn: Vec<f64> = (0..=180).map(|i| f64::from(i) * std::f64::consts::TAU / 180.0).collect();
        orbit.push(Series::dashed(
            "damper clearance",
            turn.iter().map(|t| c * t.cos()).collect(),
            turn.iter().map(|t| c * t.sin()).collect(),
        ));
    }
    orbit_plot(&dir.join(format!("orbit_{s}.png")), &orbit)?;
    let radius = Chart::new(format!("Disc radius: {label} vs I = 0"), "time (s)", "radius (um)")
        .with(Series::dashed("I = 0", uncontrolled.trace.time_s.clone(), radius_um(&uncontrolled.trace)))
        .with(Series::line(label, run.trace.time_s.clone(), radius_um(&run.trace)));
    line_chart(&dir.join(format!("radius_{s}.png")), &radius)?;
    let current = Chart::new(format!("Coil current: {label}"), "time (s)", "current (A)")
        .with(Series::dashed("command", run.trace.time_s.clone(), run.trace.command_a.clone()))
        .with(Series::line("coil", run.trace.time_s.clone(), run.trace.coil_current_a.clone()));
    line_chart(&dir.join(format!("current_{s}.png")), &current)?;
    write_observer(dir, label, &run.trace)?;
    write_envelope(dir, label, run, uncontrolled, setpoint_um)?;
    // seconds of switching fill the whole-run plot: the last two revolutions show the switching itself
    let t = &run.trace.time_s;
    let (Some(&end), Some(&w)) = (t.last(), run.trace.speed_rad_s.last()) else { return Ok(()) };
    let from = if w > 0.0 { end - 2.0 * std::f64::consts::TAU / w } else { window.from_s };
    let last: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= from).collect();
    let pick = |v: &[f64]| last.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let zoom = Chart::new(format!("Coil current, last 2 revolutions: {label}"), "time (s)", "current (A)")
        .with(Series::dashed("command", pick(t), pick(&run.trace.command_a)))
        .with(Series::line("coil", pick(t), pick(&run.trace.coil_current_a)));
    line_chart(&dir.join(format!("current_zoom_{s}.png")), &zoom)
}

/// The per-revolution envelope (maximum) of the disc radius against time with the setpoint line, over the coil
/// current (commanded and in the coil), on one time axis: how a limit law reaches and holds its setpoint and what
/// it spends on it.
fn write_envelope(
    dir: &Path,
    label: &str,
    run: &LoopRun,
    uncontrolled: &LoopRun,
    setpoint_um: Option<f64>,
) -> Result<(), PlotError> {
    let env = |tr: &Trace| -> (Vec<f64>, Vec<f64>) {
        super::run::revolutions(tr).iter().map(|v| (v.end_s(tr), v.radius_max_m * 1e6)).unzip()
    };
    let tr = &run.trace;
    let (Some(&first), Some(&last)) = (tr.time_s.first(), tr.time_s.last()) else { return Ok(()) };
    let (t0, r0) = env(&uncontrolled.trace);
    let (t, r) = env(tr);
    let mut top = Chart::new(format!("Disc radius envelope (max per revolution): {label}"), "time (s)", "radius (um)")
        .x_range(first, last)
        .with(Series::dashed("I = 0", t0, r0))
        .with(Series::line(label, t, r));
    if let Some(sp) = setpoint_um {
        top = top.mark(Mark::HLine { y: sp, label: format!("setpoint {sp:.1} um"), color: Some(3) });
    }
    let current = Chart::new("Coil current", "time (s)", "current (A)")
        .x_range(first, last)
        .with(Series::dashed("command", tr.time_s.clone(), tr.command_a.clone()))
        .with(Series::line("coil", tr.time_s.clone(), tr.coil_current_a.clone()));
    stacked_charts(&dir.join(format!("envelope_{}.png", slug(label))), &[top, current], &[3, 2]).map(|_| ())
}

/// The observer's disc radius against the plant's, over the whole run and the last two revolutions (a controller
/// that reports no estimate - the host-side rows - has no such plot).
fn write_observer(dir: &Path, label: &str, trace: &Trace) -> Result<(), PlotError> {
    let est: Vec<f64> = trace.radius_est_m.iter().map(|r| r * 1e6).collect();
    if !est.iter().any(|r| r.is_finite()) {
        return Ok(());
    }
    let t = &trace.time_s;
    let truth = radius_um(trace);
    let (Some(&end), Some(&w)) = (t.last(), trace.speed_rad_s.last()) else { return Ok(()) };
    let from = if w > 0.0 { end - 2.0 * std::f64::consts::TAU / w } else { t[0] };
    let last: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= from).collect();
    let pick = |v: &[f64]| last.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let whole = Chart::new(format!("Observer: disc radius, estimate vs plant: {label}"), "time (s)", "radius (um)")
        .with(Series::line("plant", t.clone(), truth.clone()))
        .with(Series::dashed("observer", t.clone(), est.clone()));
    let zoom = Chart::new("Last 2 revolutions", "time (s)", "radius (um)")
        .with(Series::line("plant", pick(t), pick(&truth)))
        .with(Series::dashed("observer", pick(t), pick(&est)));
    stacked_charts(&dir.join(format!("observer_{}.png", slug(label))), &[whole, zoom], &[1, 1]).map(|_| ())
}

/// Amplitude spectra of the disc-x probe over the steady window, every run on one chart (log amplitude) up to ten
/// times the running speed, and the same as tidy CSV (`law, frequency_hz, disc_x_um`).
pub fn write_spectra(dir: &Path, runs: &[(&str, &LoopRun)], window: &SteadyWindow) -> Result<(), PlotError> {
    let mut chart = Chart::new("Disc x spectrum, steady window", "frequency (Hz)", "amplitude (um)").log_y();
    let mut csv = String::from("law,frequency_hz,disc_x_um\n");
    for (i, (label, run)) in runs.iter().enumerate() {
        let tr = &run.trace;
        let Some(&w) = tr.speed_rad_s.last() else { continue };
        let max_hz = 10.0 * w / std::f64::consts::TAU;
        let (hz, amp) = super::tracking::amplitude_spectrum(&tr.time_s, &tr.disc_x_m, window.from_s, max_hz);
        let um: Vec<f64> = amp.iter().map(|a| (a * 1e6).max(1e-6)).collect();
        for (f, a) in hz.iter().zip(&um) {
            csv.push_str(&format!("{label},{f},{a}\n"));
        }
        if !hz.is_empty() {
            chart.push(Series::line(*label, hz, um).with_color(i));
        }
    }
    if chart.series.is_empty() {
        return Ok(());
    }
    line_chart(&dir.join("spectrum.png"), &chart)?;
    write_text(&dir.join("spectrum.csv"), &csv)
}

/// Summary bar chart (max and mean radius per law), the amplitude-vs-power chart with the fixed-current curve, and
/// the table as CSV.
pub fn write_summary(dir: &Path, rows: &[CompareRow], sweep_labels: &[String]) -> Result<(), PlotError> {
    let cats: Vec<String> = rows.iter().map(|r| r.law.clone()).collect();
    let bars = BarChart::new("Steady disc radius per law", "radius (um)", cats)
        .group("max", rows.iter().map(|r| r.radius_um.max).collect())
        .group("mean", rows.iter().map(|r| r.radius_um.mean).collect());
    bar_chart(&dir.join("summary_radius.png"), &bars)?;
    let (sweep, laws): (Vec<&CompareRow>, Vec<&CompareRow>) = rows.iter().partition(|r| sweep_labels.contains(&r.law));
    let mut chart = Chart::new("Max disc radius against coil power", "coil power (W)", "max radius (um)");
    chart.push(Series::line(
        "fixed current",
        sweep.iter().map(|r| r.coil_power_w).collect(),
        sweep.iter().map(|r| r.radius_um.max).collect(),
    ));
    for (i, r) in laws.iter().enumerate() {
        chart.push(Series::points(r.law.clone(), vec![r.coil_power_w], vec![r.radius_um.max]).with_color(i + 1));
    }
    line_chart(&dir.join("summary_power.png"), &chart)?;
    let mut csv = String::from("law,");
    csv.push_str(&CompareRow::CSV_COLUMNS.join(","));
    csv.push('\n');
    for r in rows {
        let v: Vec<String> = r.values().iter().map(|x| x.to_string()).collect();
        csv.push_str(&format!("{},{}\n", r.law, v.join(",")));
    }
    write_text(&dir.join("compare.csv"), &csv)
}
