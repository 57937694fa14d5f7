//! Fidelity of a reduced design against the full FE model, and the choice of the mode count from it.
//!
//! Metrics (the `fidelity --json` contract):
//! - `freq_error_max_pct[s]`: largest relative error of the retained modes' damped frequencies, at each speed in
//!   `speeds_rpm`, of the *exported* model (gyroscopics frozen at the design speed) against the full model spinning
//!   at that speed. The k-th lowest reduced frequency is compared with the k-th lowest full one.
//! - `frf_error_max_pct`: largest pointwise relative magnitude error `| |H_r| / |H_f| - 1 |` over the band, for the
//!   same-plane receptances of disc and damper displacement per unit force at the damper and at the disc (8 curves,
//!   both planes), at the design speed. Cross-plane terms exist only through the small gyroscopic coupling and are
//!   not part of the metric.
//! - `orbit_error_pct`: linear synchronous unbalance orbit of the disc at the design speed: the largest distance
//!   between the full and the reduced orbit points over a revolution, relative to the full orbit's largest radius
//!   (of the rig's unbalance, or of [`REFERENCE_UNBALANCE_KG_M`] for a balanced rig).
//!   The reduced side is the exported discrete model *after rounding to f32*, so the metric also covers the export.

use crate::reduce::{design, DesignOptions, ReduceError, ReducedDesign, ResidualCorrection};
use nalgebra::{Complex, DMatrix};
use rotor::analysis::{LinearError, LinearRotor};
use std::f64::consts::PI;

/// Fidelity targets of the reduction.
pub const TARGET_FREQ_PCT: f64 = 0.5;
pub const TARGET_FRF_PCT: f64 = 5.0;
pub const TARGET_ORBIT_PCT: f64 = 2.0;
/// State budget of the MCU step: the largest model the controller core accepts.
pub const MAX_STATES: usize = controller_core::MAX_STATES;

/// Error of a fidelity evaluation.
#[derive(Debug, thiserror::Error)]
pub enum FidelityError {
    #[error(transparent)]
    Rotor(#[from] LinearError),
    #[error(transparent)]
    Reduce(#[from] ReduceError),
    #[error(transparent)]
    Modes(#[from] crate::modes::ModesError),
    #[error(
        "no reduced model with at most {0} states meets the fidelity targets (`reduced-model table` lists every \
         candidate's errors); `reduced-model design --modes M --out DIR` designs one anyway, which the SIL commands \
         of `host-sim` and `cargo xtask pil` run with `--design DIR`"
    )]
    NoCandidate(usize),
    /// The spec is outside what the full reference can be computed for in bounded time or precision.
    #[error("invalid `{field}` = {value}: expected {expected}")]
    Input { field: String, value: String, expected: String },
    /// The rig is valid but the reduction cannot follow it; `hint` names the field most likely at fault.
    #[error(
        "the full model has only {found} oscillatory modes at {speed_rpm} rpm, fewer than the {needed} modes \
             retained; {hint}"
    )]
    TooFewModes { speed_rpm: f64, found: usize, needed: usize, hint: String },
    #[error("fidelity metric `{metric}` is not finite ({value}); {hint}")]
    NonFinite { metric: &'static str, value: f64, hint: String },
}

/// Where the metrics are evaluated.
#[derive(Debug, Clone, PartialEq)]
pub struct FidelityOptions {
    pub speeds_rpm: Vec<f64>,
    pub band_hz: [f64; 2],
    pub step_hz: f64,
}

impl Default for FidelityOptions {
    fn default() -> Self {
        FidelityOptions { speeds_rpm: vec![0.0, 1000.0, 2000.0], band_hz: [0.0, 50.0], step_hz: 0.05 }
    }
}

/// One receptance of the metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrfPair {
    pub plane: usize,
    /// 0 = disc, 1 = damper.
    pub output: usize,
    /// 0 = damper force, 1 = disc force.
    pub input: usize,
}

impl FrfPair {
    pub fn label(&self) -> String {
        let p = ["x", "y"][self.plane];
        let o = ["disc", "damper"][self.output];
        let i = ["damper", "disc"][self.input];
        format!("{o} {p} / force at {i} {p}")
    }
}

/// The full model's side of every metric, computed once and reused for each candidate reduction.
#[derive(Debug, Clone)]
pub struct FullReference {
    pub options: FidelityOptions,
    pub design_speed_rad_s: f64,
    /// Damped frequencies (Hz) of the full model, one list per speed.
    pub freqs_hz: Vec<Vec<f64>>,
    pub f_hz: Vec<f64>,
    pub pairs: Vec<FrfPair>,
    /// `frf[pair][k]`, m/N.
    pub frf: Vec<Vec<Complex<f64>>>,
    /// Disc `[x, y]` unbalance response amplitude at the design speed.
    pub orbit: [Complex<f64>; 2],
    /// The unbalance force `[F_x, F_y]` it answers: the rig's, or that of [`REFERENCE_UNBALANCE_KG_M`] at the rig's
    /// unbalance node for a balanced rig.
    pub orbit_force_n: [Complex<f64>; 2],
}

/// `m_u r_u` the orbit error of a balanced rig is measured with (the built-in rig's): the error is relative and
/// the response linear in the unbalance, so its size does not matter, only that it is not zero (0 / 0).
pub const REFERENCE_UNBALANCE_KG_M: f64 = 1e-4;

fn pairs() -> Vec<FrfPair> {
    let mut v = Vec::new();
    for plane in 0..2 {
        for output in 0..2 {
            for input in 0..2 {
                v.push(FrfPair { plane, output, input });
            }
        }
    }
    v
}

fn dof_of(rotor: &LinearRotor, pair: FrfPair) -> (usize, usize) {
    let out = if pair.output == 0 { rotor.disc_probe_dofs() } else { rotor.damper_dofs() }[pair.plane];
    let inp = if pair.input == 0 { rotor.damper_dofs() } else { rotor.unbalance_dofs() }[pair.plane];
    (out, inp)
}

/// Force DOFs of the receptances, `[damper x, unbalance x, damper y, unbalance y]`.
fn frf_inputs(rotor: &LinearRotor) -> [usize; 4] {
    let ([jx, jy], [ux, uy]) = (rotor.damper_dofs(), rotor.unbalance_dofs());
    [jx, ux, jy, uy]
}

impl FullReference {
    pub fn compute(
        rotor: &LinearRotor,
        design_speed_rad_s: f64,
        options: &FidelityOptions,
    ) -> Result<Self, FidelityError> {
        let mut freqs_hz = Vec::new();
        for &rpm in &options.speeds_rpm {
            freqs_hz.push(rotor.damped_frequencies_hz(rpm * PI / 30.0)?);
        }
        let n = ((options.band_hz[1] - options.band_hz[0]) / options.step_hz).round() as usize;
        let f_hz: Vec<f64> = (0..=n).map(|k| options.band_hz[0] + k as f64 * options.step_hz).collect();
        let pairs = pairs();
        let inputs = frf_inputs(rotor);
        let outputs = rotor.probe_dofs();
        let mut frf = vec![Vec::with_capacity(f_hz.len()); pairs.len()];
        for &f in &f_hz {
            let h = rotor.receptance(2.0 * PI * f, design_speed_rad_s, &inputs, &outputs)?;
            for (p, pair) in pairs.iter().enumerate() {
                let (o, i) = dof_of(rotor, *pair);
                let (ro, ci) =
                    (outputs.iter().position(|&d| d == o).unwrap(), inputs.iter().position(|&d| d == i).unwrap());
                frf[p].push(h[(ro, ci)]);
            }
        }
        let balanced;
        let forced = if rotor.unbalance.1 == 0.0 {
            let mut r = rotor.clone();
            r.unbalance.1 = REFERENCE_UNBALANCE_KG_M;
            balanced = r;
            &balanced
        } else {
            rotor
        };
        let q = forced.unbalance_response(design_speed_rad_s)?;
        let u = rotor.disc_probe_dofs().map(|i| q[i]);
        Ok(FullReference {
            options: options.clone(),
            design_speed_rad_s,
            freqs_hz,
            f_hz,
            pairs,
            frf,
            orbit: [u[0], u[1]],
            orbit_force_n: forced.unbalance_force_xy(design_speed_rad_s),
        })
    }
}

/// Fidelity of one reduced design.
#[derive(Debug, Clone)]
pub struct FidelityReport {
    pub modes_retained: usize,
    pub residual: ResidualCorrection,
    pub states: usize,
    pub speeds_rpm: Vec<f64>,
    pub freq_error_max_pct: Vec<f64>,
    /// Same basis with `Omega G` re-projected at each speed (what a speed-scheduled model would reach).
    pub freq_error_reprojected_pct: Vec<f64>,
    /// Retained modes' reduced frequencies at the design speed, Hz.
    pub reduced_freqs_hz: Vec<f64>,
    /// Full frequencies of the same modes, per speed, Hz.
    pub full_freqs_hz: Vec<Vec<f64>>,
    /// Per mode and speed, percent (exported model).
    pub mode_errors_pct: Vec<Vec<f64>>,
    pub frf_error_max_pct: f64,
    /// Worst FRF of the metric and the frequency where it peaks.
    pub frf_worst: (String, f64),
    pub frf_band_hz: [f64; 2],
    pub f_hz: Vec<f64>,
    /// Reduced-model receptances of the metric, `frf_reduced[pair][k]`.
    pub frf_reduced: Vec<Vec<Complex<f64>>>,
    pub orbit_error_pct: f64,
    /// Largest radius of the disc orbit, full and reduced (f32 export), m.
    pub orbit_full_m: f64,
    pub orbit_reduced_m: f64,
    pub observer_spectral_radius: f64,
}

impl FidelityReport {
    /// Whether every target is met.
    pub fn meets_targets(&self) -> bool {
        self.freq_error_max_pct.iter().all(|&e| e <= TARGET_FREQ_PCT)
            && self.frf_error_max_pct <= TARGET_FRF_PCT
            && self.orbit_error_pct <= TARGET_ORBIT_PCT
            && self.observer_spectral_radius < 1.0
    }

    /// The `fidelity --json` contract, keys in the documented order.
    pub fn to_json(&self) -> String {
        let list = |v: &[f64]| v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(",");
        format!(
            "{{\"modes_retained\":{},\"states\":{},\"freq_error_max_pct\":[{}],\"speeds_rpm\":[{}],\"frf_error_max_pct\":{},\"frf_band_hz\":[{}],\"orbit_error_pct\":{}}}",
            self.modes_retained,
            self.states,
            list(&self.freq_error_max_pct),
            list(&self.speeds_rpm),
            self.frf_error_max_pct,
            list(&self.frf_band_hz),
            self.orbit_error_pct
        )
    }
}

/// Samples of a synchronous orbit `Re(X e^{i theta})` over one revolution.
fn orbit_points(x: [Complex<f64>; 2]) -> Vec<[f64; 2]> {
    (0..720)
        .map(|k| {
            let e = Complex::from_polar(1.0, k as f64 * PI / 360.0);
            [(x[0] * e).re, (x[1] * e).re]
        })
        .collect()
}

/// Rounds a matrix to f32 and back (what the core will hold).
pub fn f32_rounded(a: &DMatrix<f64>) -> DMatrix<f64> {
    a.map(|v| v as f32 as f64)
}

/// Evaluates `d` against `full`.
pub fn evaluate(rotor: &LinearRotor, d: &ReducedDesign, full: &FullReference) -> FidelityReport {
    let nm = d.options.modes;
    let reduced = d.damped_frequencies_hz();
    let reduced_freqs_hz: Vec<f64> = reduced.iter().take(nm).copied().collect();
    let mut freq_error_max_pct = Vec::new();
    let mut freq_error_reprojected_pct = Vec::new();
    let mut full_freqs_hz = Vec::new();
    let mut mode_errors_pct = vec![Vec::new(); nm];
    // A mode missing on either side (over-damped, so not oscillatory) is an infinite error: that candidate fails.
    let rel_err_pct = |a: Option<&f64>, b: Option<&f64>| match (a, b) {
        (Some(a), Some(b)) => (a / b - 1.0).abs() * 100.0,
        _ => f64::INFINITY,
    };
    for (s, &rpm) in full.options.speeds_rpm.iter().enumerate() {
        let ff = &full.freqs_hz[s];
        let rep = d.reprojected_frequencies_hz(rotor, rpm * PI / 30.0);
        let mut emax: f64 = 0.0;
        let mut erep: f64 = 0.0;
        for (i, errors) in mode_errors_pct.iter_mut().enumerate() {
            let e = rel_err_pct(reduced_freqs_hz.get(i), ff.get(i));
            errors.push(e);
            emax = emax.max(e);
            erep = erep.max(rel_err_pct(rep.get(i), ff.get(i)));
        }
        freq_error_max_pct.push(emax);
        freq_error_reprojected_pct.push(erep);
        full_freqs_hz.push(ff.iter().take(nm).copied().collect());
    }

    let mut frf_reduced = vec![Vec::with_capacity(full.f_hz.len()); full.pairs.len()];
    let inputs = frf_inputs(rotor);
    let outputs = rotor.probe_dofs();
    let mut frf_err: f64 = 0.0;
    let mut worst = (String::new(), 0.0);
    for (k, &f) in full.f_hz.iter().enumerate() {
        let h = d.receptance(2.0 * PI * f, &inputs, &outputs);
        for (p, pair) in full.pairs.iter().enumerate() {
            let (o, i) = dof_of(rotor, *pair);
            let hr = h[(outputs.iter().position(|&x| x == o).unwrap(), inputs.iter().position(|&x| x == i).unwrap())];
            frf_reduced[p].push(hr);
            let e = (hr.norm() / full.frf[p][k].norm() - 1.0).abs() * 100.0;
            if e > frf_err {
                frf_err = e;
                worst = (pair.label(), f);
            }
        }
    }

    let a32 = f32_rounded(&d.a_d);
    let c32 = f32_rounded(&d.disc_pos);
    let red = d.discrete_unbalance_response(&a32, &c32, full.orbit_force_n);
    let pf = orbit_points(full.orbit);
    let pr = orbit_points([red[0], red[1]]);
    let rmax = |p: &[[f64; 2]]| p.iter().map(|q| q[0].hypot(q[1])).fold(0.0, f64::max);
    let dist = pf.iter().zip(&pr).map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).fold(0.0, f64::max);
    let orbit_full_m = rmax(&pf);

    FidelityReport {
        modes_retained: nm,
        residual: d.options.residual,
        states: d.states(),
        speeds_rpm: full.options.speeds_rpm.clone(),
        freq_error_max_pct,
        freq_error_reprojected_pct,
        reduced_freqs_hz,
        full_freqs_hz,
        mode_errors_pct,
        frf_error_max_pct: frf_err,
        frf_worst: worst,
        frf_band_hz: full.options.band_hz,
        f_hz: full.f_hz.clone(),
        frf_reduced,
        // no forcing at all (standstill): both orbits are the point at the centre, which the reduction keeps
        orbit_error_pct: if orbit_full_m > 0.0 || dist > 0.0 { dist / orbit_full_m * 100.0 } else { 0.0 },
        orbit_full_m,
        orbit_reduced_m: rmax(&pr),
        observer_spectral_radius: d.observer_spectral_radius,
    }
}

/// Candidate reductions in order of cost: fewer states first; at equal states, fewer static shapes first (a real
/// mode is preferred to a residual shape when both pass).
pub fn candidates(max_states: usize, ndof: usize) -> Vec<(usize, ResidualCorrection)> {
    let mut v = Vec::new();
    for states in (4..=max_states).step_by(2) {
        for res in [ResidualCorrection::None, ResidualCorrection::Damper, ResidualCorrection::DamperAndDisc] {
            let modes = crate::reduce::most_modes(states, res);
            if (1..=ndof).contains(&modes) {
                v.push((modes, res));
            }
        }
    }
    v
}

/// One row of the "what each extra mode buys" table.
#[derive(Debug, Clone)]
pub struct SweepRow {
    pub report: FidelityReport,
    pub passes: bool,
}

/// Markdown table of a sweep: one row per candidate.
pub fn markdown_table(rows: &[SweepRow]) -> String {
    // the speeds and the band the rows were measured at (every row of a sweep shares them)
    let defaults = FidelityOptions::default();
    let (speeds, band) = rows
        .first()
        .map_or((defaults.speeds_rpm.as_slice(), defaults.band_hz), |r| (&r.report.speeds_rpm, r.report.frf_band_hz));
    let speeds: Vec<String> = speeds.iter().map(|v| format!("{v}")).collect();
    let mut s = format!(
        "| modes | residual shapes | states | freq err % ({} rpm) | FRF err % {}-{} Hz | orbit err % | observer rho | meets targets |\n|---|---|---|---|---|---|---|---|\n",
        speeds.join(" / "),
        band[0],
        band[1]
    );
    for row in rows {
        let r = &row.report;
        let res = match r.residual {
            ResidualCorrection::None => "none",
            ResidualCorrection::Damper => "damper x,y",
            ResidualCorrection::DamperAndDisc => "damper + disc x,y",
        };
        let f: Vec<String> = r.freq_error_max_pct.iter().map(|e| format!("{e:.3}")).collect();
        s += &format!(
            "| {} | {res} | {} | {} | {:.3} | {:.4} | {:.5} | {} |\n",
            r.modes_retained,
            r.states,
            f.join(" / "),
            r.frf_error_max_pct,
            r.orbit_error_pct,
            r.observer_spectral_radius,
            if row.passes { "yes" } else { "no" }
        );
    }
    s
}

/// Designs and evaluates every candidate up to `max_states`.
pub fn sweep(
    rotor: &LinearRotor,
    base: &DesignOptions,
    full: &FullReference,
    max_states: usize,
) -> Result<Vec<SweepRow>, FidelityError> {
    let mut rows = Vec::new();
    for (modes, residual) in candidates(max_states, rotor.ndof()) {
        let d = design(rotor, &DesignOptions { modes, residual, ..base.clone() })?;
        let report = evaluate(rotor, &d, full);
        rows.push(SweepRow { passes: report.meets_targets(), report });
    }
    Ok(rows)
}

/// The cheapest candidate (fewest states, see [`candidates`]) that meets every target.
pub fn choose(
    rotor: &LinearRotor,
    base: &DesignOptions,
    full: &FullReference,
) -> Result<(ReducedDesign, FidelityReport), FidelityError> {
    for (modes, residual) in candidates(MAX_STATES, rotor.ndof()) {
        let d = design(rotor, &DesignOptions { modes, residual, ..base.clone() })?;
        let report = evaluate(rotor, &d, full);
        if report.meets_targets() {
            return Ok((d, report));
        }
    }
    Err(FidelityError::NoCandidate(MAX_STATES))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::small_rotor;

    #[test]
    fn complete_basis_has_zero_error_and_truncation_does_not() {
        let rotor = small_rotor();
        let opts = FidelityOptions { speeds_rpm: vec![0.0, 3000.0], band_hz: [0.0, 60.0], step_hz: 1.0 };
        let base = DesignOptions { design_speed_rad_s: 3000.0 * PI / 30.0, ..Default::default() };
        let full = FullReference::compute(&rotor, base.design_speed_rad_s, &opts).unwrap();
        let all = design(&rotor, &DesignOptions { modes: rotor.ndof(), ..base.clone() }).unwrap();
        let r = evaluate(&rotor, &all, &full);
        assert!(r.frf_error_max_pct < 1e-6 && r.freq_error_max_pct[1] < 1e-6, "{r:?}");
        assert!(r.orbit_error_pct < 1e-3, "f32 export of a complete basis: {}", r.orbit_error_pct);
        // The frozen gyroscopics make the exported model slightly wrong at another speed, never exactly right.
        assert!(r.freq_error_max_pct[0] > 0.0 && r.freq_error_reprojected_pct[0] < 1e-6);
        let two = design(&rotor, &DesignOptions { modes: 2, ..base }).unwrap();
        let r2 = evaluate(&rotor, &two, &full);
        assert!(r2.frf_error_max_pct > 1e-3);
        let json: serde_json::Value = serde_json::from_str(&r2.to_json()).unwrap();
        assert_eq!(json["modes_retained"], 2);
        assert_eq!(json["states"], 6);
        assert_eq!(json["speeds_rpm"].as_array().unwrap().len(), 2);
        // the table's header names the speeds and the band the rows were measured at
        let table = markdown_table(&[SweepRow { report: r2, passes: false }]);
        let header = table.lines().next().unwrap();
        assert!(header.contains("(0 / 3000 rpm)") && header.contains("0-60 Hz"), "{header}");
    }

    #[test]
    fn candidates_are_ordered_by_states() {
        let c = candidates(10, 100);
        assert_eq!(c[0], (1, ResidualCorrection::None));
        let states: Vec<usize> = c.iter().map(|&(m, r)| crate::reduce::state_count(m, r)).collect();
        assert!(states.windows(2).all(|w| w[0] <= w[1]) && *states.last().unwrap() == 10);
    }
}
