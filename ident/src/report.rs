//! The identification report: the issue's JSON (`{"br":{"train":..,"test":..,"regression":..},"bt":..,"rules":4}`)
//! and a human-readable Table-1 style summary, which also gives the RMSE in the paper's likely units (N/(Pa s) at
//! the 1000 rpm design speed).

use crate::identify::{Identification, OutputFit, RULES};
use crate::metrics::{FitMetrics, Regression};
use serde::Serialize;
use std::fmt::Write as _;

/// Whirl rate at the paper's 1000 rpm operating speed, rad/s (synchronous whirl).
pub const DESIGN_WHIRL_RAD_S: f64 = 1000.0 * std::f64::consts::PI / 30.0;

/// The paper's Table 1 RMSE (training, test) for B_r and B_t, units unstated.
pub const PAPER_RMSE_BR: (f64, f64) = (0.056, 0.057);
pub const PAPER_RMSE_BT: (f64, f64) = (0.027, 0.027);

#[derive(Debug, Clone, Serialize)]
pub struct OutputReport {
    pub train: FitMetrics,
    pub test: FitMetrics,
    pub regression: Regression,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub br: OutputReport,
    pub bt: OutputReport,
    pub rules: usize,
}

impl Report {
    pub fn new(id: &Identification) -> Self {
        let o = |f: &OutputFit| OutputReport { train: f.train, test: f.test, regression: f.regression };
        Report { br: o(&id.br), bt: o(&id.bt), rules: RULES }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain numeric report serialises")
    }
}

fn row(out: &mut String, set: &str, name: &str, m: &FitMetrics, paper: f64) {
    let _ = writeln!(
        out,
        "  {set:<9} {name:<4} {:>11.4e} {:>9.5} % {:>11.4e} {:>11.4e}   {:>9.5}   {paper:>6}",
        m.rmse,
        100.0 * m.rmse_rel,
        m.err_min,
        m.err_max,
        m.rmse * DESIGN_WHIRL_RAD_S
    );
}

/// Human-readable summary.
pub fn human(id: &Identification) -> String {
    let c = &id.config;
    let mut s = String::new();
    let _ = writeln!(s, "Fuzzy identification of the MRSFD film coefficients (FCM + ANFIS, {RULES} rules per output)");
    let _ = writeln!(
        s,
        "data: B_r/omega, B_t/omega per unit viscosity from controller_core::damper (corrected, signed), eps in [0, {}],",
        c.eps_max
    );
    let _ = writeln!(
        s,
        "      {} uniform samples; split seed {}: {} training ({} fit + {} validation for the stopping rule), {} test",
        c.samples,
        c.seed,
        id.split.fit.len() + id.split.validation.len(),
        id.split.fit.len(),
        id.split.validation.len(),
        id.split.test.len()
    );
    let _ =
        writeln!(s, "units: N/(Pa s) per rad/s (= m^2); error = target - output; figures of the exported f32 model");
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  set       out         RMSE    RMSE/range     err min     err max   RMSE x {:.2} rad/s   paper RMSE",
        DESIGN_WHIRL_RAD_S
    );
    row(&mut s, "training", "B_r", &id.br.train, PAPER_RMSE_BR.0);
    row(&mut s, "training", "B_t", &id.bt.train, PAPER_RMSE_BT.0);
    row(&mut s, "test", "B_r", &id.br.test, PAPER_RMSE_BR.1);
    row(&mut s, "test", "B_t", &id.bt.test, PAPER_RMSE_BT.1);
    let _ = writeln!(s, "  (RMSE x omega: N/(Pa s) at the 1000 rpm design speed, the paper's likely units)");
    let _ = writeln!(s);
    for f in [&id.br, &id.bt] {
        let name = if f.name == "br" { "B_r" } else { "B_t" };
        let (r, rt) = (f.regression, f.regression_test);
        let _ = writeln!(
            s,
            "{name}: regression output = {:.6} target + {:.3e} (training), {:.6} target + {:.3e} (test)",
            r.slope, r.intercept, rt.slope, rt.intercept
        );
        // Relative accuracy where the law divides by these coefficients (away from eps = 0, where both vanish).
        let target = if f.name == "br" { &id.samples.br } else { &id.samples.bt };
        let worst = id
            .samples
            .eps
            .iter()
            .zip(target)
            .zip(&f.output)
            .filter(|((&e, _), _)| e >= 0.05)
            .map(|((_, t), o)| ((t - o) / t).abs())
            .fold(0.0, f64::max);
        let _ = writeln!(s, "     max |error / target| for eps >= 0.05: {:.3e}", worst);
        let t = &f.training;
        let _ = writeln!(
            s,
            "     FCM {} iterations; ANFIS best epoch {} of {} ({:?}), validation RMSE {:.3e}",
            f.fcm_iterations,
            t.best_epoch,
            t.history.len(),
            t.stop,
            t.best_validation_rmse
        );
        for (i, rule) in t.model.rules.iter().enumerate() {
            let _ = writeln!(
                s,
                "     R{}: IF eps is Gauss(c = {:.4}, sigma = {:.4}) THEN {name}/omega = {:.5} eps {:+.5}",
                i + 1,
                rule.center,
                rule.sigma,
                rule.slope,
                rule.offset
            );
        }
    }
    s
}
