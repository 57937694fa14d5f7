//! Files of a fault campaign (`host-sim faults --out DIR`): the rows and the episodes as tidy CSV, and per class a
//! supervisor timeline - disc radius, coil command, the controller's mode and the fault flags it reported against
//! time, the episodes shaded - with its CSV.

use std::path::Path;

use controller_core::supervisor::Faults;
use plots::{stacked_charts, write_csv_labelled, write_table_csv, Chart, Mark, PlotError, Series};

use super::Campaign;

/// One class's run, period by period (what the timeline plots).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timeline {
    pub class: String,
    pub time_s: Vec<f64>,
    pub radius_um: Vec<f64>,
    /// The command the coil driver applied (after the reply path and its watchdog), A.
    pub command_a: Vec<f64>,
    /// The controller's mode (`Mode as u8`; NaN for a period without a decoded reply).
    pub mode_code: Vec<f64>,
    pub fault_flags: Vec<u16>,
    /// The episodes, s from the start of the run: `(start, end)`.
    pub episodes_s: Vec<(f64, f64)>,
}

impl Campaign {
    /// `faults.csv` (one row per class), `episodes.csv`, and `timeline_<class>.png` / `.csv` per class.
    pub fn write_outputs(&self, dir: &Path) -> Result<(), PlotError> {
        let opt = |v: Option<u64>| v.map_or(String::new(), |v| v.to_string());
        let rows: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|r| {
                vec![
                    r.fault.clone(),
                    format!("{:?}", self.settings.law),
                    r.expected.name().into(),
                    r.seen.name().into(),
                    r.as_expected.to_string(),
                    r.injected.to_string(),
                    r.detected.to_string(),
                    opt(r.detection_delay_periods_max),
                    opt(r.failsafe_latency_periods_max),
                    opt(r.recovery_periods_max),
                    r.recovered.to_string(),
                    format!("{:.3}", r.radius_um_max),
                    format!("{:.3}", r.radius_end_um),
                    r.law_with_fault_periods.to_string(),
                    r.out_of_range_commands.to_string(),
                    r.panics.to_string(),
                    r.frozen_command_periods.to_string(),
                ]
            })
            .collect();
        write_table_csv(
            &dir.join("faults.csv"),
            &[
                "fault",
                "law",
                "expected",
                "seen",
                "as_expected",
                "episodes",
                "detected",
                "detection_delay_periods_max",
                "failsafe_latency_periods_max",
                "recovery_periods_max",
                "recovered",
                "radius_max_um",
                "radius_end_um",
                "law_with_fault_periods",
                "out_of_range_commands",
                "panics",
                "frozen_command_periods",
            ],
            &rows,
        )?;
        let eps: Vec<Vec<String>> = self
            .episodes
            .iter()
            .map(|e| {
                vec![
                    e.fault.clone(),
                    e.start.to_string(),
                    e.len.to_string(),
                    e.detected.to_string(),
                    flag_names(e.flags),
                    opt(e.detection_delay_periods),
                    opt(e.failsafe_latency_periods),
                    opt(e.recovery_periods),
                    e.reply_path.to_string(),
                ]
            })
            .collect();
        write_table_csv(
            &dir.join("episodes.csv"),
            &[
                "fault",
                "start_period",
                "length_periods",
                "detected",
                "flags",
                "detection_delay_periods",
                "failsafe_latency_periods",
                "recovery_periods",
                "reply_path",
            ],
            &eps,
        )?;
        for t in &self.timelines {
            write_timeline(dir, t, f64::from(self.safe_current_a))?;
        }
        Ok(())
    }
}

/// `a+b` names of a flag set (empty for none).
fn flag_names(bits: u16) -> String {
    Faults(bits).names().collect::<Vec<_>>().join("+")
}

/// The stacked timeline of one class and its CSV.
fn write_timeline(dir: &Path, t: &Timeline, safe_current_a: f64) -> Result<(), PlotError> {
    let flags: Vec<f64> = t.fault_flags.iter().map(|&f| f64::from(f)).collect();
    write_csv_labelled(
        &dir.join(format!("timeline_{}.csv", t.class)),
        &[("fault", &t.class)],
        &["time_s", "disc_radius_um", "command_a", "mode_code", "fault_flags"],
        &[&t.time_s, &t.radius_um, &t.command_a, &t.mode_code, &flags],
    )?;
    // one time axis for every panel (a panel's own data would set its range otherwise)
    let t_end = t.time_s.last().copied().unwrap_or(0.0).max(1e-6);
    let shade = |c: Chart, lo: f64, hi: f64| {
        t.episodes_s.iter().fold(c.x_range(0.0, t_end), |c, &(a, b)| {
            c.mark(Mark::Rect { x0: a, y0: lo, x1: b, y1: hi, color: None, grey: Some(225), filled: true })
        })
    };
    let r_hi = t.radius_um.iter().copied().fold(0.0, f64::max) * 1.1 + 1.0;
    let radius = shade(
        Chart::new(format!("Fault class {}: disc radius (episodes shaded)", t.class), "time (s)", "radius (um)")
            .y_range(0.0, r_hi)
            .with(Series::line("disc radius", t.time_s.clone(), t.radius_um.clone())),
        0.0,
        r_hi,
    );
    let i_hi = t.command_a.iter().copied().filter(|v| v.is_finite()).fold(safe_current_a, f64::max) * 1.1 + 0.1;
    let command = shade(
        Chart::new("Coil command applied", "time (s)", "current (A)")
            .y_range(0.0, i_hi)
            .with(Series::line("command", t.time_s.clone(), t.command_a.clone()))
            .mark(Mark::HLine { y: safe_current_a, label: "safe current".into(), color: None }),
        0.0,
        i_hi,
    );
    // the mode as a level: Startup 0, Running 1, Fault 2, Recovering 3 (`Mode as u8`)
    let mut mode = Chart::new("Controller mode (0 startup, 1 running, 2 fault, 3 recovering)", "time (s)", "mode")
        .y_range(-0.5, 3.5)
        .with(Series::line("mode", t.time_s.clone(), t.mode_code.clone()));
    mode = shade(mode, -0.5, 3.5);
    // each flag reported: a row of dots at its bit index, named in the legend
    let mut fl = Chart::new("Fault flags reported (bit index)", "time (s)", "flag bit").y_range(-0.5, 15.5);
    for (bit, (f, name)) in Faults::NAMES.iter().enumerate() {
        let (x, y): (Vec<f64>, Vec<f64>) = t
            .time_s
            .iter()
            .zip(&t.fault_flags)
            .filter(|(_, &b)| Faults(b).contains(*f))
            .map(|(&x, _)| (x, bit as f64))
            .unzip();
        if !x.is_empty() {
            fl.push(Series::points(*name, x, y).with_color(bit));
        }
    }
    let path = dir.join(format!("timeline_{}.png", t.class));
    if fl.series.is_empty() {
        // nothing was flagged (the reference run, a wrap): no flag panel to draw
        stacked_charts(&path, &[radius, command, mode], &[3, 2, 2])?;
    } else {
        stacked_charts(&path, &[radius, command, mode, shade(fl, -0.5, 15.5)], &[3, 2, 2, 2])?;
    }
    Ok(())
}
