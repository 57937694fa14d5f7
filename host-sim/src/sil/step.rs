//! The unbalance-step study: every law at one speed, the unbalance magnitude multiplied by `factor` at `at_s` after
//! the closed loop starts. Rows: the steady state before (max radius, power), the peak after the step, the steady
//! state at the end, and the settling time of the per-revolution envelope to within 5 % of the final one. Each
//! steady state is judged against the least constant current with the same max radius under its own unbalance (a
//! fine fixed-current sweep on the nominal plant and one on the plant with the changed unbalance).

use std::path::Path;

use serde::Serialize;

use super::cases::{controlled_cases, Case, LawSpec, Scenario};
use super::experiments::{fixed_current_sweep, judge_row, perturbed_spec, revolutions, FixedSweepPoint, RobustParam};
use super::plots::{slug, write_trace_csv};
use super::run::{LoopRun, UnbalanceStep};
use super::table::{row_of, CompareRow, SteadyWindow};
use super::SilError;
use plots::{line_chart, write_text, Chart, PlotError, Series};

/// The band of the settling time, relative to the final envelope.
pub const SETTLING_BAND: f64 = 0.05;

/// One law's step response.
#[derive(Debug, Clone, Serialize)]
pub struct StepRow {
    pub law: String,
    /// Steady state over the last revolutions before the step.
    pub before: CompareRow,
    /// Largest disc radius from the step to the end (um).
    pub peak_after_um: f64,
    /// Steady state over the last revolutions of the run.
    pub after: CompareRow,
    /// From the step to the end of the last revolution whose envelope is outside `SETTLING_BAND` of the final max
    /// radius (s); `None` if the final revolutions themselves are outside it (not settled).
    pub settling_s: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct StepResult {
    pub speed_rpm: f64,
    pub unbalance_factor: f64,
    /// Step time after the closed loop starts (s).
    pub at_s: f64,
    pub duration_s: f64,
    pub limit_um: f64,
    pub window_revolutions: f64,
    pub rows: Vec<StepRow>,
    pub fixed_current_sweep_before: Vec<FixedSweepPoint>,
    pub fixed_current_sweep_after: Vec<FixedSweepPoint>,
    #[serde(skip)]
    pub runs: Vec<LoopRun>,
}

/// Settling time of `run` after `step_s` to within `SETTLING_BAND` of `final_um` (s).
pub fn settling_time_s(run: &LoopRun, step_s: f64, final_um: f64) -> Option<f64> {
    let tr = &run.trace;
    let revs: Vec<_> = revolutions(tr).into_iter().filter(|v| tr.time_s[v.from] >= step_s - 1e-12).collect();
    let outside = |v: &super::experiments::Revolution| (v.radius_max_m * 1e6 / final_um - 1.0).abs() > SETTLING_BAND;
    // a partial last revolution is not a revolution
    let full = revs.len().saturating_sub(1);
    match revs[..full].iter().rposition(outside) {
        None => Some(0.0),
        Some(k) if k + 1 >= full => None,
        Some(k) => {
            let end = revs[k].to.min(tr.len() - 1);
            Some(tr.time_s[end] - step_s)
        }
    }
}

/// Runs the study. `scn.settings.duration_s` is the closed-loop time; `at_s` is counted from its start.
pub fn step(
    scn: &Scenario,
    factor: f64,
    at_s: f64,
    window_revolutions: f64,
    only: Option<&[String]>,
    progress: bool,
) -> Result<StepResult, SilError> {
    let i_max = scn.settings.actuator.i_max_a;
    let mut cases = vec![Case::new("none", LawSpec::Constant(0.0)), Case::new("passive-max", LawSpec::Constant(i_max))];
    cases.extend(controlled_cases().into_iter().filter(|c| matches!(c.law, LawSpec::Core(_))));
    if let Some(only) = only {
        let known: Vec<String> = cases.iter().skip(2).map(|c| c.label.clone()).collect();
        if let Some(bad) = only.iter().find(|l| !known.contains(l)) {
            return Err(SilError::invalid("laws", bad, &format!("one of {}", known.join(", "))));
        }
        cases.retain(|c| !known.contains(&c.label) || only.contains(&c.label));
    }
    let prep = scn.prepare()?;
    let judge = StepJudge::new(scn, &prep, factor, at_s, window_revolutions, progress)?;
    let runs = judge.stepped(scn).run_cases(&prep, &cases, progress)?;
    let rows = cases.iter().zip(&runs).map(|(c, run)| judge.row(&c.label, run, scn)).collect::<Result<Vec<_>, _>>()?;
    let StepJudge { speed_rad_s: speed, sweep_before, sweep_after, .. } = judge;
    Ok(StepResult {
        speed_rpm: speed * 60.0 / std::f64::consts::TAU,
        unbalance_factor: factor,
        at_s,
        duration_s: scn.settings.duration_s,
        limit_um: scn.gains.limit_r_set_m as f64 * 1e6,
        window_revolutions,
        rows,
        fixed_current_sweep_before: sweep_before,
        fixed_current_sweep_after: sweep_after,
        runs,
    })
}

/// How a step run is judged: the step instant, the two steady windows and the fixed-current frontiers of the
/// nominal plant (up to the step) and of the plant with the changed unbalance (for as long as after it). One
/// judge serves every law of the study and a processor-in-the-loop run of the same scenario.
pub struct StepJudge {
    pub factor: f64,
    pub at_s: f64,
    /// The step instant on the plant's clock (s).
    pub step_s: f64,
    pub speed_rad_s: f64,
    pub before_window: SteadyWindow,
    pub after_window: SteadyWindow,
    pub sweep_before: Vec<FixedSweepPoint>,
    pub sweep_after: Vec<FixedSweepPoint>,
}

impl StepJudge {
    /// `scn.settings.duration_s` is the closed-loop time; `at_s` is counted from its start (the settled plant of
    /// `prep`).
    pub fn new(
        scn: &Scenario,
        prep: &super::cases::Prepared,
        factor: f64,
        at_s: f64,
        window_revolutions: f64,
        progress: bool,
    ) -> Result<StepJudge, SilError> {
        if !(at_s.is_finite() && at_s > 0.0 && at_s < scn.settings.duration_s) {
            return Err(SilError::invalid("at_s", at_s, "0 < at_s < duration_s"));
        }
        let start = prep.plant.time_s();
        let step_s = start + at_s;
        let speed = scn.profile.speed_rad_s(start);
        let before_window = SteadyWindow::last_revolutions(step_s, speed, window_revolutions);
        let end = start + scn.settings.duration_s;
        let after_window = SteadyWindow::last_revolutions(end, speed, window_revolutions);
        let mut before_scn = scn.clone();
        before_scn.settings.duration_s = at_s;
        let sweep_before = fixed_current_sweep(&before_scn, prep, &before_window, progress)?;
        let mut after_scn = scn.clone();
        after_scn.plant_spec = perturbed_spec(&scn.plant_spec, RobustParam::Unbalance, factor)?;
        let after_prep = after_scn.prepare()?;
        let after_start = after_prep.plant.time_s();
        let after_sweep_window =
            SteadyWindow::last_revolutions(after_start + scn.settings.duration_s, speed, window_revolutions);
        let sweep_after = fixed_current_sweep(&after_scn, &after_prep, &after_sweep_window, progress)?;
        Ok(StepJudge {
            factor,
            at_s,
            step_s,
            speed_rad_s: speed,
            before_window,
            after_window,
            sweep_before,
            sweep_after,
        })
    }

    /// The scenario with its unbalance step.
    pub fn stepped(&self, scn: &Scenario) -> Scenario {
        let mut stepped = scn.clone();
        stepped.settings.unbalance_step = Some(UnbalanceStep { at_s: self.step_s, factor: self.factor });
        stepped
    }

    /// The step response of one run of [`StepJudge::stepped`].
    pub fn row(&self, label: &str, run: &LoopRun, scn: &Scenario) -> Result<StepRow, SilError> {
        let r_ohm = scn.settings.actuator.coil_resistance_ohm;
        let short = || SilError::invalid("at_s", self.at_s, "a step after at least the statistics window");
        let before_run = clipped(run, self.step_s);
        let mut before = row_of(label, &before_run, &self.before_window, r_ohm).ok_or_else(short)?;
        judge_row(&mut before, &before_run, &self.before_window, &self.sweep_before, scn);
        let mut after = row_of(label, run, &self.after_window, r_ohm).ok_or_else(short)?;
        judge_row(&mut after, run, &self.after_window, &self.sweep_after, scn);
        let tr = &run.trace;
        let peak_after_um = (0..tr.len())
            .filter(|&i| tr.time_s[i] >= self.step_s - 1e-12)
            .map(|i| tr.disc_radius_m(i) * 1e6)
            .fold(0.0, f64::max);
        let settling_s = settling_time_s(run, self.step_s, after.radius_um.max);
        Ok(StepRow { law: label.to_string(), before, peak_after_um, after, settling_s })
    }
}

/// The part of a run before `t_s`.
fn clipped(run: &LoopRun, t_s: f64) -> LoopRun {
    let mut r = run.clone();
    let n = r.trace.time_s.iter().position(|&t| t >= t_s - 1e-12).unwrap_or(r.trace.len());
    let tr = &mut r.trace;
    for v in [
        &mut tr.time_s,
        &mut tr.speed_rad_s,
        &mut tr.disc_x_m,
        &mut tr.disc_y_m,
        &mut tr.command_a,
        &mut tr.coil_current_a,
        &mut tr.current_sq_a2,
        &mut tr.viscosity_pa_s,
        &mut tr.damper_force_n,
        &mut tr.bearing_force_n,
        &mut tr.total_force_n,
    ] {
        v.truncate(n);
    }
    tr.command_timed_out.truncate(n);
    r
}

impl StepResult {
    pub fn table(&self) -> String {
        let mut s = format!(
            "SIL unbalance step at {:.0} rpm: unbalance x{} at {:.2} s of {:.2} s closed loop; limit setpoint {:.1} um; \
             steady states over the last {:.0} revolutions before the step and of the run; settling to within {:.0} % \
             of the final envelope\n{:<14} {:>9} {:>8} {:>9} {:>9} {:>9} {:>8} {:>9} {:>9}\n",
            self.speed_rpm,
            self.unbalance_factor,
            self.at_s,
            self.duration_s,
            self.limit_um,
            self.window_revolutions,
            SETTLING_BAND * 100.0,
            "law",
            "r_pre um",
            "P_pre W",
            "P/P_fix",
            "peak um",
            "r_end um",
            "P_end W",
            "P/P_fix",
            "settle s"
        );
        let ratio = |r: &CompareRow| match r.vs_fixed_current {
            Some(m) if m.power_w > 0.0 => format!("{:.3}", r.coil_power_w / m.power_w),
            _ => "-".into(),
        };
        for r in &self.rows {
            s.push_str(&format!(
                "{:<14} {:>9.2} {:>8.3} {:>9} {:>9.2} {:>9.2} {:>8.3} {:>9} {:>9}\n",
                r.law,
                r.before.radius_um.max,
                r.before.coil_power_w,
                ratio(&r.before),
                r.peak_after_um,
                r.after.radius_um.max,
                r.after.coil_power_w,
                ratio(&r.after),
                r.settling_s.map_or("not settled".into(), |t| format!("{t:.3}"))
            ));
        }
        s.push_str("P/P_fix: coil power over that of the least constant current with the same max radius under the same unbalance.\n");
        s
    }

    /// Per law the envelope against time with the setpoint, and the coil current; CSV traces and the JSON.
    pub fn write_outputs(&self, dir: &Path) -> Result<(), PlotError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| PlotError::Io { path: dir.display().to_string(), msg: e.to_string() })?;
        let title = format!("Unbalance x{} at {:.0} rpm: disc radius envelope", self.unbalance_factor, self.speed_rpm);
        let mut env = Chart::new(title, "t (s)", "radius (um)");
        let mut cur = Chart::new("Unbalance step: coil current", "t (s)", "current (A)");
        for (row, run) in self.rows.iter().zip(&self.runs) {
            let tr = &run.trace;
            let (t, r): (Vec<f64>, Vec<f64>) =
                revolutions(tr).iter().map(|v| (v.end_s(tr), v.radius_max_m * 1e6)).unzip();
            env.push(Series::line(row.law.clone(), t, r));
            cur.push(Series::line(row.law.clone(), tr.time_s.clone(), tr.coil_current_a.clone()));
            write_trace_csv(&dir.join(format!("trace_{}.csv", slug(&row.law))), &[("law", &row.law)], tr)?;
        }
        if let (Some(first), Some(last)) = (
            self.runs.first().and_then(|r| r.trace.time_s.first()),
            self.runs.first().and_then(|r| r.trace.time_s.last()),
        ) {
            env.push(Series::line("setpoint", vec![*first, *last], vec![self.limit_um, self.limit_um]));
        }
        line_chart(&dir.join("step_envelope.png"), &env)?;
        line_chart(&dir.join("step_current.png"), &cur)?;
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| PlotError::Io { path: "step.json".into(), msg: e.to_string() })?;
        write_text(&dir.join("step.json"), &json)
    }
}
