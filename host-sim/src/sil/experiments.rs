//! The three SIL studies behind the CLI: `compare` (the paper's Table 6 and Figs. 7-15, plus baselines and a
//! constant-current sweep), `robustness` (Figs. 16-18: the plant perturbed, the controller nominal) and `runup`
//! (every law through the first critical speed).

use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;

use super::cases::{compare_cases, controlled_cases, sweep_label, Case, LawSpec, Scenario};
use super::plots::{slug, write_case, write_summary, write_trace_csv};
use super::run::LoopRun;
pub use super::run::{revolutions, Revolution};
use super::stats::{reduction_pct, FrameCounters};
use super::table::{
    bounds_pct, fixed_current_for_radius, row_of, set_reductions, BoundsPct, CompareRow, FixedCurrentMatch,
    SteadyWindow,
};
use super::SilError;
use plots::{line_chart, orbit_plot, stacked_charts, write_table_csv, write_text, Chart, Mark, PlotError, Series};
use rotor::spec::RotorSpec;

/// The fixed currents of the sweep (A).
pub const SWEEP_A: [f64; 5] = [0.0, 0.5, 1.0, 1.5, 2.0];

/// Step of the fine constant-current sweep behind `vs_fixed_current` (A).
pub const FINE_SWEEP_STEP_A: f64 = 0.1;

/// The fine sweep's currents: 0, 0.1, ... up to and including `i_max_a`.
pub fn fine_sweep_a(i_max_a: f64) -> Vec<f64> {
    let n = (i_max_a / FINE_SWEEP_STEP_A + 1e-9).floor() as usize;
    let mut v: Vec<f64> = (0..=n).map(|k| k as f64 / (1.0 / FINE_SWEEP_STEP_A)).collect();
    if v.last().is_some_and(|&l| l < i_max_a - 1e-9) {
        v.push(i_max_a);
    }
    v
}

/// One point of the fine constant-current sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FixedSweepPoint {
    pub current_a: f64,
    pub radius_max_um: f64,
    pub power_w: f64,
    pub force_n: rotor::transmitted::ForceMaxima,
}

/// Runs the fine constant-current sweep from `prep` and returns its points over `window`.
pub fn fixed_current_sweep(
    scn: &Scenario,
    prep: &super::cases::Prepared,
    window: &SteadyWindow,
    progress: bool,
) -> Result<Vec<FixedSweepPoint>, SilError> {
    let currents = fine_sweep_a(scn.settings.actuator.i_max_a);
    let cases: Vec<Case> = currents.iter().map(|&i| Case::new(sweep_label(i), LawSpec::Constant(i))).collect();
    let runs = scn.run_cases(prep, &cases, progress)?;
    sweep_points(&currents, &runs, window, scn.settings.actuator.coil_resistance_ohm)
}

fn sweep_points(
    currents: &[f64],
    runs: &[LoopRun],
    window: &SteadyWindow,
    r_ohm: f64,
) -> Result<Vec<FixedSweepPoint>, SilError> {
    currents
        .iter()
        .zip(runs)
        .map(|(&i, run)| {
            let row = row_of("sweep", run, window, r_ohm)
                .ok_or_else(|| SilError::invalid("duration_s", "too short", "a run longer than the steady window"))?;
            Ok(FixedSweepPoint {
                current_a: i,
                radius_max_um: row.radius_um.max,
                power_w: row.coil_power_w,
                force_n: row.force_n,
            })
        })
        .collect()
}

/// Fills `vs_fixed_current` and `current_at_bounds_pct` of `row` from the fine sweep.
pub fn judge_row(
    row: &mut CompareRow,
    run: &LoopRun,
    window: &SteadyWindow,
    sweep: &[FixedSweepPoint],
    scn: &Scenario,
) {
    let pts: Vec<(f64, f64)> = sweep.iter().map(|p| (p.current_a, p.radius_max_um)).collect();
    let r_ohm = scn.settings.actuator.coil_resistance_ohm;
    row.vs_fixed_current = fixed_current_for_radius(&pts, row.radius_um.max)
        .map(|i| FixedCurrentMatch { current_a: i, power_w: r_ohm * i * i });
    row.current_at_bounds_pct = bounds_pct(run, window, scn.settings.actuator.i_max_a);
}

/// The same-radius comparison with the fixed currents, one line per controlled row, and what the limit law's
/// setpoint could and could not get.
pub fn same_radius_table(rows: &[CompareRow], is_baseline: impl Fn(&str) -> bool, limit_um: f64) -> String {
    let mut s = format!(
        "same max radius with a fixed current (fine sweep, {FINE_SWEEP_STEP_A} A steps, interpolated):\n{:<14} {:>8} \
         {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9}  {}\n",
        "law", "r_max um", "I_fix A", "P_fix W", "P W", "P/P_fix", "F_tot N", "at 0 A %", "at max %", "note"
    );
    for r in rows.iter().filter(|r| !is_baseline(&r.law)) {
        let b = r.current_at_bounds_pct.unwrap_or(BoundsPct { zero: f64::NAN, max: f64::NAN });
        let (i_fix, p_fix, ratio) = match r.vs_fixed_current {
            Some(m) => (
                format!("{:.3}", m.current_a),
                format!("{:.3}", m.power_w),
                if m.power_w > 0.0 { format!("{:.3}", r.coil_power_w / m.power_w) } else { "-".into() },
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        let note = if let Some(off) = r.law_off_pct.filter(|&p| p > 1.0) {
            // the controller held the safe current: nothing of the row is the law's doing
            let flags: Vec<&str> = controller_core::supervisor::Faults(r.fault_flags).names().collect();
            format!("law off {off:.0} % of the window, safe current ({})", flags.join("+"))
        } else if holds_limit(&r.law) {
            limit_note(r, limit_um, &b)
        } else if r.vs_fixed_current.is_none() {
            "no fixed current up to I_max is this small".into()
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{:<14} {:>8.2} {:>8} {:>8} {:>8.3} {:>8} {:>9.3} {:>9.1} {:>9.1}  {}\n",
            r.law, r.radius_um.max, i_fix, p_fix, r.coil_power_w, ratio, r.force_n.total_max, b.zero, b.max, note
        ));
    }
    s
}

/// Whether the row's law holds the vibration limit (a core law of that kind; baselines and sweeps do not).
pub fn holds_limit(law: &str) -> bool {
    controller_core::law::LawKind::from_name(law).is_some_and(|k| k.holds_limit())
}

/// Within this of the setpoint the limit law holds it (um); the tolerance.
pub const LIMIT_TOLERANCE_UM: f64 = 3.0;

fn limit_note(r: &CompareRow, limit_um: f64, b: &BoundsPct) -> String {
    let err = r.radius_um.max - limit_um;
    if err > LIMIT_TOLERANCE_UM && b.max > 50.0 {
        format!("setpoint {limit_um:.1} um below what I_max reaches: saturated at I_max ({err:+.1} um)")
    } else if err < -LIMIT_TOLERANCE_UM && b.zero > 50.0 {
        format!("setpoint {limit_um:.1} um above the 0 A orbit: no current needed")
    } else if err.abs() <= LIMIT_TOLERANCE_UM {
        format!("holds {limit_um:.1} um ({err:+.2} um)")
    } else {
        format!("misses {limit_um:.1} um by {err:+.1} um (not settled?)")
    }
}

/// Run `cases`, running each distinct law once (the sweep's 0 A and I_max rows are `none` and `passive-max`).
fn run_unique(
    scn: &Scenario,
    prep: &super::cases::Prepared,
    cases: &[Case],
    progress: bool,
) -> Result<Vec<LoopRun>, SilError> {
    let mut unique: Vec<Case> = Vec::new();
    let mut index = Vec::with_capacity(cases.len());
    for c in cases {
        match unique.iter().position(|u| u.law == c.law) {
            Some(i) => index.push(i),
            None => {
                index.push(unique.len());
                unique.push(c.clone());
            }
        }
    }
    let runs = scn.run_cases(prep, &unique, progress)?;
    Ok(index.into_iter().map(|i| runs[i].clone()).collect())
}

/// Speed of one case's closed loop.
#[derive(Debug, Clone, Serialize)]
pub struct RealtimeFactor {
    pub law: String,
    pub cpu: f64,
    pub wall: f64,
}

/// Result of a compare.
#[derive(Debug, Clone, Serialize)]
pub struct CompareResult {
    pub speed_rpm: f64,
    pub duration_s: f64,
    pub settle_s: f64,
    pub steady_window: SteadyWindow,
    pub paper_actuator: bool,
    pub seed: u64,
    pub rows: Vec<CompareRow>,
    /// Radial clearance of the damper (um): the journal's orbit stays inside it.
    pub damper_clearance_um: f64,
    /// The `limit` law's setpoint (um).
    pub limit_um: f64,
    /// The fine constant-current sweep behind every row's `vs_fixed_current`.
    pub fixed_current_sweep: Vec<FixedSweepPoint>,
    /// Per case: simulated seconds per CPU second of its thread (one core) and per wall second, for the whole
    /// closed loop (plant + sensors + frames + controller).
    pub realtime_factor: Vec<RealtimeFactor>,
    #[serde(skip)]
    pub runs: Vec<LoopRun>,
    #[serde(skip)]
    pub sweep_labels: Vec<String>,
}

impl CompareResult {
    /// `(power_w, radius_max_um)` of the constant-current sweep.
    pub fn sweep(&self) -> Vec<(f64, f64)> {
        self.rows
            .iter()
            .filter(|r| self.sweep_labels.contains(&r.law))
            .map(|r| (r.coil_power_w, r.radius_um.max))
            .collect()
    }

    pub fn is_baseline(&self, law: &str) -> bool {
        law == "none" || law == "passive-max" || self.sweep_labels.iter().any(|s| s == law)
    }

    pub fn table(&self) -> String {
        let mut s = format!(
            "SIL compare at {:.0} rpm: {:.2} s closed loop after {:.2} s open-loop settling; statistics over the last \
             {:.0} revolutions ({:.3}..{:.3} s); actuator lags {}; seed {}\n",
            self.speed_rpm,
            self.duration_s,
            self.settle_s,
            self.steady_window.revolutions,
            self.steady_window.from_s,
            self.steady_window.to_s,
            if self.paper_actuator { "off (--paper)" } else { "on (coil 1 ms, fluid 2 ms)" },
            self.seed
        );
        s.push_str(&super::table::format_table(&self.rows, &self.sweep(), |l| self.is_baseline(l)));
        s.push_str(
            "vs fixed current: the law's max radius against the fixed-current curve at the same coil power \
             (interpolated along the sweep); \"worse\" means a fixed current does better for the same energy.\n",
        );
        s.push_str(&same_radius_table(&self.rows, |l| self.is_baseline(l), self.limit_um));
        let slowest = |f: fn(&RealtimeFactor) -> f64| self.realtime_factor.iter().map(f).fold(f64::INFINITY, f64::min);
        s.push_str(&format!(
            "closed-loop realtime factor, slowest case: {:.1}x per CPU core ({:.1}x wall clock on this machine)\n",
            slowest(|r| r.cpu),
            slowest(|r| r.wall)
        ));
        s
    }

    pub fn write_outputs(&self, dir: &Path) -> Result<(), PlotError> {
        let none = self.runs.first().ok_or_else(|| PlotError::NoData("compare".into()))?;
        let items: Vec<(&CompareRow, &LoopRun)> = self.rows.iter().zip(&self.runs).collect();
        items
            .par_iter()
            .map(|(row, run)| {
                let setpoint = holds_limit(&row.law).then_some(self.limit_um);
                let orbit =
                    super::plots::OrbitFrame { window: &self.steady_window, clearance_um: self.damper_clearance_um };
                write_case(dir, &row.law, run, none, &orbit, setpoint)
            })
            .collect::<Result<Vec<()>, PlotError>>()?;
        write_summary(dir, &self.rows, &self.sweep_labels)?;
        // the spectra of the laws and the two baselines (the sweep's constant currents would crowd them)
        let spectra: Vec<(&str, &LoopRun)> = items
            .iter()
            .filter(|(r, _)| !self.sweep_labels.contains(&r.law))
            .map(|(r, run)| (r.law.as_str(), *run))
            .collect();
        super::plots::write_spectra(dir, &spectra, &self.steady_window)?;
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| PlotError::Io { path: "compare.json".into(), msg: e.to_string() })?;
        write_text(&dir.join("compare.json"), &json)
    }
}

/// Window of the last `revolutions` revolutions at the final speed.
fn window_of(scn: &Scenario, start_s: f64, revolutions: f64) -> SteadyWindow {
    let end = start_s + scn.settings.duration_s;
    SteadyWindow::last_revolutions(end, scn.profile.speed_rad_s(end), revolutions)
}

/// The compare study at the scenario's speed.
///
/// `only`: if given, the controlled laws to run (by label); `none`, `passive-max` and the sweep always run.
pub fn compare(
    scn: &Scenario,
    window_revolutions: f64,
    only: Option<&[String]>,
    progress: bool,
) -> Result<CompareResult, SilError> {
    let i_max = scn.settings.actuator.i_max_a;
    let sweep: Vec<f64> = SWEEP_A.iter().map(|&i| i.min(i_max)).collect();
    let mut cases = compare_cases(i_max, &sweep);
    if let Some(only) = only {
        let known: Vec<String> = controlled_cases().into_iter().map(|c| c.label).collect();
        if let Some(bad) = only.iter().find(|l| !known.contains(l)) {
            return Err(SilError::invalid("laws", bad, &format!("one of {}", known.join(", "))));
        }
        cases.retain(|c| !known.contains(&c.label) || only.contains(&c.label));
    }
    let prep = scn.prepare()?;
    // the fine sweep runs with the cases (shared currents run once); its runs are not rows
    let fine = fine_sweep_a(i_max);
    let mut all = cases.clone();
    all.extend(fine.iter().map(|&i| Case::new(sweep_label(i), LawSpec::Constant(i))));
    let mut runs = run_unique(scn, &prep, &all, progress)?;
    let fine_runs = runs.split_off(cases.len());
    let start = prep.plant.time_s();
    let window = window_of(scn, start, window_revolutions);
    let r_ohm = scn.settings.actuator.coil_resistance_ohm;
    let fixed_current_sweep = sweep_points(&fine, &fine_runs, &window, r_ohm)?;
    let mut rows = Vec::with_capacity(cases.len());
    for (c, run) in cases.iter().zip(&runs) {
        let mut row = row_of(&c.label, run, &window, r_ohm).ok_or_else(|| {
            SilError::invalid("duration_s", scn.settings.duration_s, "a run longer than the steady window")
        })?;
        judge_row(&mut row, run, &window, &fixed_current_sweep, scn);
        rows.push(row);
    }
    let none = rows[0].radius_um;
    set_reductions(&mut rows, &none);
    Ok(CompareResult {
        speed_rpm: scn.profile.speed_rad_s(start) * 60.0 / std::f64::consts::TAU,
        duration_s: scn.settings.duration_s,
        settle_s: scn.settle_s,
        steady_window: window,
        paper_actuator: scn.settings.actuator.coil_lag_s == 0.0 && scn.settings.actuator.fluid_lag_s == 0.0,
        seed: scn.settings.seed,
        realtime_factor: cases
            .iter()
            .zip(&runs)
            .map(|(c, r)| RealtimeFactor {
                law: c.label.clone(),
                cpu: r.realtime_factor_cpu(scn.settings.control_period_s),
                wall: r.realtime_factor(scn.settings.control_period_s),
            })
            .collect(),
        rows,
        damper_clearance_um: scn.plant_spec.sfd.clearance_m * 1e6,
        limit_um: scn.gains.limit_r_set_m as f64 * 1e6,
        fixed_current_sweep,
        runs,
        sweep_labels: sweep.iter().map(|&i| sweep_label(i)).collect(),
    })
}

/// Which plant parameter a robustness study perturbs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RobustParam {
    /// Unbalance `m_u r_u` (Fig. 16).
    Unbalance,
    /// Every element length (the shaft length; Fig. 17).
    Length,
    /// Field-off (Newtonian) viscosity of the fluid (Fig. 18).
    Viscosity,
}

/// The plant of a robustness case: the nominal spec with one parameter scaled by `alpha`.
pub fn perturbed_spec(nominal: &RotorSpec, param: RobustParam, alpha: f64) -> Result<RotorSpec, SilError> {
    if !(alpha.is_finite() && alpha > 0.0 && alpha <= 10.0) {
        return Err(SilError::invalid("alpha", alpha, "a factor in (0, 10]"));
    }
    let mut s = nominal.clone();
    match param {
        RobustParam::Unbalance => s.unbalance.mass_radius_kg_m *= alpha,
        RobustParam::Length => {
            s.shaft.length_m *= alpha;
            s.shaft.element_length_m = s.shaft.element_length_m.map(|l| l * alpha);
        }
        RobustParam::Viscosity => {
            s.sfd.mu_f_pa_s *= alpha;
            // The derived small-motion damping is proportional to the viscosity.
            s.sfd.c0_ns_m = s.sfd.c0_ns_m.map(|c| c * alpha);
        }
    }
    s.validate().map_err(|e| SilError::Plant(e.to_string()))?;
    Ok(s)
}

/// One alpha of a robustness study.
#[derive(Debug, Clone, Serialize)]
pub struct RobustAlpha {
    pub alpha: f64,
    pub rows: Vec<CompareRow>,
    #[serde(skip)]
    pub runs: Vec<LoopRun>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RobustnessResult {
    pub param: RobustParam,
    pub speed_rpm: f64,
    pub duration_s: f64,
    pub steady_window_revolutions: f64,
    pub results: Vec<RobustAlpha>,
}

/// Cases of a robustness study: the baselines and every controlled law.
pub fn robustness_cases(i_max_a: f64) -> Vec<Case> {
    let mut v = vec![Case::new("none", LawSpec::Constant(0.0)), Case::new("passive-max", LawSpec::Constant(i_max_a))];
    v.extend(controlled_cases());
    v
}

/// The robustness study: for each alpha the plant is perturbed, the controllers keep the nominal model.
pub fn robustness(
    base: &Scenario,
    param: RobustParam,
    alphas: &[f64],
    window_revolutions: f64,
    progress: bool,
) -> Result<RobustnessResult, SilError> {
    let cases = robustness_cases(base.settings.actuator.i_max_a);
    let scenarios: Vec<Scenario> = alphas
        .iter()
        .map(|&a| {
            let plant_spec = perturbed_spec(&base.nominal_spec, param, a)?;
            let mut s = base.clone();
            s.settings.plant_mu_f_pa_s = plant_spec.sfd.mu_f_pa_s;
            s.plant_spec = plant_spec;
            Ok(s)
        })
        .collect::<Result<_, SilError>>()?;
    let preps = scenarios.par_iter().map(|s| s.prepare()).collect::<Result<Vec<_>, SilError>>()?;
    let mut results = Vec::with_capacity(alphas.len());
    for ((scn, prep), &alpha) in scenarios.iter().zip(&preps).zip(alphas) {
        let runs = scn.run_cases(prep, &cases, progress)?;
        let window = window_of(scn, prep.plant.time_s(), window_revolutions);
        let r_ohm = scn.settings.actuator.coil_resistance_ohm;
        let mut rows: Vec<CompareRow> = cases
            .iter()
            .zip(&runs)
            .map(|(c, r)| row_of(&c.label, r, &window, r_ohm))
            .collect::<Option<_>>()
            .ok_or_else(|| SilError::invalid("duration_s", scn.settings.duration_s, "a run longer than the window"))?;
        let none = rows[0].radius_um;
        set_reductions(&mut rows, &none);
        results.push(RobustAlpha { alpha, rows, runs });
    }
    let t_end = base.settings.duration_s + base.settle_s;
    Ok(RobustnessResult {
        param,
        speed_rpm: base.profile.speed_rad_s(t_end) * 60.0 / std::f64::consts::TAU,
        duration_s: base.settings.duration_s,
        steady_window_revolutions: window_revolutions,
        results,
    })
}

impl RobustnessResult {
    pub fn table(&self) -> String {
        let mut s = format!(
            "SIL robustness: plant {:?} x alpha, controllers on the nominal model; {:.0} rpm, {:.2} s, last {:.0} rev\n",
            self.param, self.speed_rpm, self.duration_s, self.steady_window_revolutions
        );
        s.push_str(&format!("{:<14}", "law \\ alpha"));
        for a in &self.results {
            s.push_str(&format!(" {:>22}", format!("{:.3}: max um (red %)", a.alpha)));
        }
        s.push('\n');
        let n = self.results.first().map_or(0, |a| a.rows.len());
        for i in 0..n {
            s.push_str(&format!("{:<14}", self.results[0].rows[i].law));
            for a in &self.results {
                let r = &a.rows[i];
                s.push_str(&format!(" {:>22}", format!("{:.2} ({:+.1})", r.radius_um.max, r.reduction_max_pct)));
            }
            s.push('\n');
        }
        s
    }

    /// Per law: the steady orbits for every alpha on one chart (Figs. 16-18), and each run's CSV.
    pub fn write_outputs(&self, dir: &Path) -> Result<(), PlotError> {
        let Some(first) = self.results.first() else { return Err(PlotError::NoData("robustness".into())) };
        for (i, row) in first.rows.iter().enumerate() {
            let mut chart =
                Chart::new(format!("Disc orbit, {}: plant {:?} x alpha", row.law, self.param), "x (um)", "y (um)");
            for a in &self.results {
                let tr = &a.runs[i].trace;
                let from =
                    tr.time_s.last().copied().unwrap_or(0.0) - self.steady_window_revolutions * 60.0 / self.speed_rpm;
                let (x, y): (Vec<f64>, Vec<f64>) = (0..tr.len())
                    .filter(|&k| tr.time_s[k] >= from)
                    .map(|k| (tr.disc_x_m[k] * 1e6, tr.disc_y_m[k] * 1e6))
                    .unzip();
                chart.push(Series::line(format!("alpha = {}", a.alpha), x, y));
                let (param, alpha) = (format!("{:?}", self.param).to_lowercase(), a.alpha.to_string());
                let labels = [("law", row.law.as_str()), ("parameter", &param), ("alpha", &alpha)];
                write_trace_csv(&dir.join(format!("trace_{}_alpha{}.csv", slug(&row.law), a.alpha)), &labels, tr)?;
            }
            orbit_plot(&dir.join(format!("orbit_{}.png", slug(&row.law))), &chart)?;
        }
        // every row of every alpha, the parameter and alpha as columns
        let mut csv = format!("parameter,alpha,law,{}\n", CompareRow::CSV_COLUMNS.join(","));
        let param = format!("{:?}", self.param).to_lowercase();
        for a in &self.results {
            for r in &a.rows {
                let v: Vec<String> = r.values().iter().map(|x| x.to_string()).collect();
                csv.push_str(&format!("{param},{},{},{}\n", a.alpha, r.law, v.join(",")));
            }
        }
        write_text(&dir.join("robustness.csv"), &csv)?;
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| PlotError::Io { path: "robustness.json".into(), msg: e.to_string() })?;
        write_text(&dir.join("robustness.json"), &json)
    }
}

/// One law of a run-up.
#[derive(Debug, Clone, Serialize)]
pub struct RunupRow {
    pub law: String,
    pub peak_radius_um: f64,
    pub peak_speed_rpm: f64,
    pub peak_reduction_pct: f64,
    pub mean_coil_power_w: f64,
    pub coil_energy_j: f64,
    pub frames: FrameCounters,
}

#[derive(Debug, Clone, Serialize)]
pub struct RunupResult {
    pub from_rpm: f64,
    pub to_rpm: f64,
    pub rate_rpm_s: f64,
    /// Plant time at which the ramp starts (s); the rows cover `[ramp_start_s, end]`.
    pub ramp_start_s: f64,
    pub rows: Vec<RunupRow>,
    #[serde(skip)]
    pub runs: Vec<LoopRun>,
}

/// Per-revolution envelope of the disc radius against speed: `(rpm, max radius um)`.
pub fn envelope(run: &LoopRun) -> (Vec<f64>, Vec<f64>) {
    let tr = &run.trace;
    revolutions(tr).iter().map(|v| (v.speed_rpm(tr), v.radius_max_m * 1e6)).unzip()
}

/// Most slices of a run-up's waterfall.
pub const WATERFALL_SLICES: usize = 24;

/// Fewest revolutions (at the slowest speed of the ramp) in one waterfall slice: a slice of N revolutions resolves
/// 1/N of the running speed, and fewer than three smear the 1x line into its neighbours.
pub const WATERFALL_MIN_REVOLUTIONS: f64 = 3.0;

/// One slice of a waterfall: the amplitude spectrum of disc x over part of a ramp, at the slice's mean speed.
#[derive(Debug, Clone, PartialEq)]
pub struct WaterfallSlice {
    pub speed_rpm: f64,
    pub frequency_hz: Vec<f64>,
    pub amplitude_um: Vec<f64>,
}

/// The samples from `from_s` on cut into at most `n` equal time slices of at least [`WATERFALL_MIN_REVOLUTIONS`]
/// at the slowest speed, each analysed up to 4 times the fastest speed of the trace (an amplitude spectrum on a
/// grid of a quarter of one over the slice length).
pub fn waterfall(tr: &super::run::Trace, from_s: f64, n: usize) -> Vec<WaterfallSlice> {
    let Some(&end) = tr.time_s.last() else { return Vec::new() };
    let ramp: Vec<f64> = (0..tr.len()).filter(|&i| tr.time_s[i] >= from_s).map(|i| tr.speed_rad_s[i]).collect();
    let w_min = ramp.iter().copied().fold(f64::INFINITY, f64::min);
    let w_max = ramp.iter().copied().fold(0.0, f64::max);
    if !(w_min > 0.0 && end > from_s) {
        return Vec::new();
    }
    let min_len = WATERFALL_MIN_REVOLUTIONS * std::f64::consts::TAU / w_min;
    let n = n.min(((end - from_s) / min_len).floor() as usize);
    if n == 0 {
        return Vec::new();
    }
    let max_hz = 4.0 * w_max / std::f64::consts::TAU;
    let len = (end - from_s) / n as f64;
    (0..n)
        .filter_map(|k| {
            let (a, b) = (from_s + k as f64 * len, from_s + (k + 1) as f64 * len);
            let idx: Vec<usize> = (0..tr.len()).filter(|&i| tr.time_s[i] >= a && tr.time_s[i] < b).collect();
            let mean_w = idx.iter().map(|&i| tr.speed_rad_s[i]).sum::<f64>() / idx.len().max(1) as f64;
            let (hz, amp) = super::tracking::amplitude_spectrum_between(&tr.time_s, &tr.disc_x_m, (a, b), max_hz, 4);
            (!hz.is_empty()).then(|| WaterfallSlice {
                speed_rpm: mean_w * 60.0 / std::f64::consts::TAU,
                frequency_hz: hz,
                amplitude_um: amp.iter().map(|a| a * 1e6).collect(),
            })
        })
        .collect()
}

/// Every law through the run-up; rows over the samples from `ramp_start_s` on (each law runs closed loop at the
/// start speed before it).
pub fn runup(scn: &Scenario, ramp_start_s: f64, progress: bool) -> Result<RunupResult, SilError> {
    let prep = scn.prepare()?;
    let cases = robustness_cases(scn.settings.actuator.i_max_a);
    let runs = scn.run_cases(&prep, &cases, progress)?;
    let r_ohm = scn.settings.actuator.coil_resistance_ohm;
    let t = scn.settings.control_period_s * scn.settings.record_every as f64;
    let mut rows: Vec<RunupRow> = cases
        .iter()
        .zip(&runs)
        .map(|(c, run)| {
            let tr = &run.trace;
            let ramp: Vec<usize> = (0..tr.len()).filter(|&i| tr.time_s[i] >= ramp_start_s - 1e-12).collect();
            let (k, r) =
                ramp.iter().map(|&i| (i, tr.disc_radius_m(i))).fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            let sq_sum: f64 = ramp.iter().map(|&i| tr.current_sq_a2[i]).sum();
            let sq_mean = sq_sum / ramp.len().max(1) as f64;
            RunupRow {
                law: c.label.clone(),
                peak_radius_um: r * 1e6,
                peak_speed_rpm: tr.speed_rad_s.get(k).copied().unwrap_or(0.0) * 60.0 / std::f64::consts::TAU,
                peak_reduction_pct: 0.0,
                mean_coil_power_w: sq_mean * r_ohm,
                coil_energy_j: sq_sum * r_ohm * t,
                frames: run.frames,
            }
        })
        .collect();
    let peak0 = rows[0].peak_radius_um;
    for r in &mut rows {
        r.peak_reduction_pct = reduction_pct(r.peak_radius_um, peak0);
    }
    let pts = scn.profile.points();
    let (from, to) = (pts[0].1, pts[pts.len() - 1].1);
    let rpm = |w: f64| w * 60.0 / std::f64::consts::TAU;
    let ramp_s = pts[pts.len() - 1].0 - pts[pts.len() - 2.min(pts.len())].0;
    Ok(RunupResult {
        from_rpm: rpm(from),
        to_rpm: rpm(to),
        rate_rpm_s: if ramp_s > 0.0 { (rpm(to) - rpm(from)) / ramp_s } else { 0.0 },
        ramp_start_s,
        rows,
        runs,
    })
}

impl RunupResult {
    /// 1x tracking through the ramp: the synchronous amplitude and phase lag per revolution against speed, every
    /// law (`runup_1x.png`, stacked amplitude over phase) and as tidy CSV (`runup_1x.csv`).
    fn write_one_x(&self, dir: &Path) -> Result<(), PlotError> {
        let mut amp = Chart::new("Run-up, 1x tracking: synchronous amplitude", "speed (rpm)", "1x amplitude (um)");
        let mut phase =
            Chart::new("1x phase lag behind the spin angle", "speed (rpm)", "phase lag (deg)").y_range(0.0, 360.0);
        let mut csv = String::from("law,speed_rpm,amplitude_um,phase_lag_deg\n");
        for (i, (row, run)) in self.rows.iter().zip(&self.runs).enumerate() {
            let ramp: Vec<super::tracking::OneX> = super::tracking::one_x_per_revolution(&run.trace)
                .into_iter()
                .filter(|o| o.speed_rpm >= self.from_rpm.min(self.to_rpm) - 1.0)
                .collect();
            for o in &ramp {
                csv.push_str(&format!("{},{},{},{}\n", row.law, o.speed_rpm, o.amplitude_um, o.phase_lag_deg));
            }
            let rpm: Vec<f64> = ramp.iter().map(|o| o.speed_rpm).collect();
            amp.push(
                Series::line(row.law.clone(), rpm.clone(), ramp.iter().map(|o| o.amplitude_um).collect()).with_color(i),
            );
            phase.push(
                Series::points(row.law.clone(), rpm, ramp.iter().map(|o| o.phase_lag_deg).collect()).with_color(i),
            );
        }
        stacked_charts(&dir.join("runup_1x.png"), &[amp, phase], &[1, 1])?;
        write_text(&dir.join("runup_1x.csv"), &csv)
    }

    /// The force transmitted to ground (bearings + damper, vector sum) against speed: its maximum per revolution,
    /// every law (`runup_force.png`), and as tidy CSV with the bearing share (`runup_force.csv`). Above the
    /// critical speed more damping raises it, so this is what a limit law's least current buys.
    fn write_force(&self, dir: &Path) -> Result<(), PlotError> {
        let mut chart = Chart::new(
            "Run-up: force transmitted to ground (max per revolution)",
            "speed (rpm)",
            "total transmitted force (N)",
        );
        let mut csv = String::from("law,speed_rpm,total_force_n,bearing_force_n\n");
        for (i, (row, run)) in self.rows.iter().zip(&self.runs).enumerate() {
            let tr = &run.trace;
            let (mut rpm, mut total) = (Vec::new(), Vec::new());
            for v in revolutions(tr) {
                let max = |f: &[f64]| f[v.from..v.to].iter().copied().fold(0.0, f64::max);
                let w = v.speed_rpm(tr);
                let (ft, fb) = (max(&tr.total_force_n), max(&tr.bearing_force_n));
                csv.push_str(&format!("{},{w},{ft},{fb}\n", row.law));
                rpm.push(w);
                total.push(ft);
            }
            chart.push(Series::line(row.law.clone(), rpm, total).with_color(i));
        }
        line_chart(&dir.join("runup_force.png"), &chart)?;
        write_text(&dir.join("runup_force.csv"), &csv)
    }

    /// A waterfall per law (`runup_waterfall_<law>.png`): the disc-x amplitude spectrum of consecutive slices of
    /// the ramp, each drawn at its mean speed, with the 1x and 2x order lines; all slices of all laws as tidy CSV
    /// (`runup_waterfall.csv`: law, slice speed, frequency, amplitude).
    fn write_waterfalls(&self, dir: &Path) -> Result<(), PlotError> {
        let mut csv = String::from("law,slice_speed_rpm,frequency_hz,disc_x_um\n");
        for (row, run) in self.rows.iter().zip(&self.runs) {
            let slices = waterfall(&run.trace, self.ramp_start_s, WATERFALL_SLICES);
            let Some(top_rpm) = slices.iter().map(|s| s.speed_rpm).reduce(f64::max) else { continue };
            let peak = slices.iter().flat_map(|s| s.amplitude_um.iter().copied()).fold(0.0, f64::max);
            let spacing = (self.to_rpm - self.from_rpm).abs() / slices.len() as f64;
            // the tallest line spans three slice spacings, so neighbouring spectra overlap only at the resonance
            let scale = if peak > 0.0 { 3.0 * spacing / peak } else { 0.0 };
            let mut chart = Chart::new(
                format!("Run-up waterfall, disc x: {} ({:.0} um = {:.0} rpm of offset)", row.law, peak, 3.0 * spacing),
                "frequency (Hz)",
                "slice speed (rpm) + amplitude",
            )
            .legend(plots::Legend::Hidden);
            for s in &slices {
                for (f, a) in s.frequency_hz.iter().zip(&s.amplitude_um) {
                    csv.push_str(&format!("{},{},{f},{a}\n", row.law, s.speed_rpm));
                }
                let y: Vec<f64> = s.amplitude_um.iter().map(|a| s.speed_rpm + scale * a).collect();
                chart.push(Series::line(format!("{:.0} rpm", s.speed_rpm), s.frequency_hz.clone(), y).with_color(0));
            }
            let bottom = slices.iter().map(|s| s.speed_rpm).fold(f64::INFINITY, f64::min);
            for (order, color) in [(1.0, 1), (2.0, 2)] {
                let f = |rpm: f64| order * rpm / 60.0;
                chart.push(
                    Series::dashed(format!("{order}x"), vec![f(bottom), f(top_rpm)], vec![bottom, top_rpm])
                        .with_color(color),
                );
                chart = chart.mark(Mark::Text {
                    x: f(top_rpm),
                    y: top_rpm,
                    text: format!("{order}x"),
                    offset_px: (4, -14),
                    dot: false,
                    color: Some(color),
                });
            }
            line_chart(&dir.join(format!("runup_waterfall_{}.png", slug(&row.law))), &chart.size(900, 700))?;
        }
        write_text(&dir.join("runup_waterfall.csv"), &csv)
    }

    pub fn table(&self) -> String {
        let mut s = format!(
            "SIL run-up {:.0} -> {:.0} rpm at {:.0} rpm/s, each law settled closed loop at the start speed; rows over \
             the ramp (from {:.2} s)\n{:<14} {:>10} {:>10} {:>9} {:>9} {:>9} {:>17}\n",
            self.from_rpm,
            self.to_rpm,
            self.rate_rpm_s,
            self.ramp_start_s,
            "law",
            "peak um",
            "at rpm",
            "red %",
            "P_mean W",
            "E_coil J",
            "frames s/r/rej"
        );
        for r in &self.rows {
            s.push_str(&format!(
                "{:<14} {:>10.2} {:>10.1} {:>9.1} {:>9.3} {:>9.2} {:>17}\n",
                r.law,
                r.peak_radius_um,
                r.peak_speed_rpm,
                r.peak_reduction_pct,
                r.mean_coil_power_w,
                r.coil_energy_j,
                format!("{}/{}/{}", r.frames.sent, r.frames.received, r.frames.rejected)
            ));
        }
        s
    }

    pub fn write_outputs(&self, dir: &Path) -> Result<(), PlotError> {
        let mut chart =
            Chart::new("Run-up: disc radius (per-revolution max) against speed", "speed (rpm)", "radius (um)");
        for (row, run) in self.rows.iter().zip(&self.runs) {
            let (rpm, r) = envelope(run);
            chart.push(Series::line(format!("{} ({:.1} J)", row.law, row.coil_energy_j), rpm, r));
            write_trace_csv(&dir.join(format!("trace_{}.csv", slug(&row.law))), &[("law", &row.law)], &run.trace)?;
        }
        if let Some(none) = self.rows.first() {
            // the uncontrolled run's peak is where this ramp crosses the critical speed
            chart = chart.mark(Mark::VLine {
                x: none.peak_speed_rpm,
                label: format!("I = 0 peak {:.0} rpm", none.peak_speed_rpm),
                color: None,
            });
        }
        line_chart(&dir.join("runup_amplitude.png"), &chart)?;
        self.write_one_x(dir)?;
        self.write_force(dir)?;
        self.write_waterfalls(dir)?;
        let rows: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|r| {
                vec![
                    r.law.clone(),
                    format!("{}", self.from_rpm),
                    format!("{}", self.to_rpm),
                    format!("{}", self.rate_rpm_s),
                    format!("{:.4}", r.peak_radius_um),
                    format!("{:.2}", r.peak_speed_rpm),
                    format!("{:.3}", r.peak_reduction_pct),
                    format!("{:.5}", r.mean_coil_power_w),
                    format!("{:.4}", r.coil_energy_j),
                ]
            })
            .collect();
        write_table_csv(
            &dir.join("runup.csv"),
            &[
                "law",
                "from_rpm",
                "to_rpm",
                "rate_rpm_s",
                "peak_radius_um",
                "peak_speed_rpm",
                "peak_reduction_pct",
                "mean_coil_power_w",
                "coil_energy_j",
            ],
            &rows,
        )?;
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| PlotError::Io { path: "runup.json".into(), msg: e.to_string() })?;
        write_text(&dir.join("runup.json"), &json)
    }
}
