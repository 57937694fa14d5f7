//! PNG figures of the fidelity report (through host-sim's plot helpers, embedded font).
//!
//! - `frf_<pair>.png`: full vs reduced receptance magnitude over the band, one file per same-plane pair.
//! - `freq_error.png`: retained modes' frequency errors at each speed (bars).
//! - `time_response.png`: disc x from rest under the unbalance at the design speed, full linear FE model
//!   (Newmark average acceleration, one control period per step) against the exported f32 discrete model.

use crate::fidelity::{f32_rounded, FidelityReport, FullReference};
use crate::reduce::ReducedDesign;
use nalgebra::DVector;
use plots::{bar_chart, line_chart, BarChart, Chart, PlotError, Series};
use rotor::analysis::LinearRotor;
use rotor::band_lu::BandLu;
use std::path::Path;

/// Probe displacements `[disc x, disc y, damper x, damper y]` from rest under the unbalance, full linear model:
/// Newmark average acceleration (unconditionally stable, period error `(omega dt)^2 / 12` ~ 1.5e-5 for the first
/// mode at 100 us). One entry per step, starting with `t = 0`.
pub fn full_time_response(rotor: &LinearRotor, spin_rad_s: f64, dt_s: f64, steps: usize) -> Vec<[f64; 4]> {
    let n = rotor.ndof();
    let m = &rotor.model.m;
    let mut cg = rotor.c.clone();
    cg.axpy(spin_rad_s, &rotor.model.g).expect("C and G share the model's band");
    let a0 = 4.0 / (dt_s * dt_s);
    let a1 = 2.0 / dt_s;
    let mut keff = rotor.model.k.clone();
    keff.axpy(a0, m).expect("K and M share the model's band");
    keff.axpy(a1, &cg).expect("K and C share the model's band");
    // the plant's banded solver: the symmetric part of K_eff is positive definite, so no pivoting is needed
    let mut lu = BandLu::factor(&keff).expect("Newmark effective stiffness is regular");
    let (udofs, (_, mr, phase)) = (rotor.unbalance_dofs(), rotor.unbalance);
    let force = |t: f64| {
        let mut f = vec![0.0; n];
        let fu = mr * spin_rad_s * spin_rad_s;
        let th = spin_rad_s * t + phase;
        f[udofs[0]] = fu * th.cos();
        f[udofs[1]] = fu * th.sin();
        f
    };
    let mut q = vec![0.0; n];
    let mut v = vec![0.0; n];
    // Initial acceleration from M a = f(0) (q = v = 0).
    let mut a = BandLu::factor(m).and_then(|mut l| l.solve(&force(0.0))).expect("M is positive definite");
    let probes = rotor.probe_dofs();
    let mut out = Vec::with_capacity(steps + 1);
    out.push([0.0; 4]);
    for k in 1..=steps {
        let mut rhs = force(k as f64 * dt_s);
        let mv: Vec<f64> = (0..n).map(|i| q[i] * a0 + v[i] * (2.0 * a1) + a[i]).collect();
        let cv: Vec<f64> = (0..n).map(|i| q[i] * a1 + v[i]).collect();
        m.mul_add(1.0, &mv, &mut rhs);
        cg.mul_add(1.0, &cv, &mut rhs);
        lu.solve_in_place(&mut rhs).expect("vector of the model's size");
        for i in 0..n {
            let vn = (rhs[i] - q[i]) * a1 - v[i];
            a[i] = (rhs[i] - q[i]) * a0 - v[i] * (2.0 * a1) - a[i];
            v[i] = vn;
        }
        q = rhs;
        out.push(probes.map(|d| q[d]));
    }
    out
}

/// Disc x response from rest of the exported (f32-rounded) discrete model, unbalance states started at `t = 0`.
pub fn reduced_time_response(rotor: &LinearRotor, d: &ReducedDesign, steps: usize) -> Vec<f64> {
    let a = f32_rounded(&d.a_d);
    let c = f32_rounded(&d.disc_pos);
    let nst = d.states();
    let mut x = DVector::zeros(nst);
    let f = rotor.unbalance_force_xy(d.options.design_speed_rad_s);
    x[nst - 2] = f[0].re;
    x[nst - 1] = f[1].re;
    let mut out = Vec::with_capacity(steps + 1);
    for _ in 0..=steps {
        out.push((c.row(0) * &x)[0]);
        x = &a * x;
    }
    out
}

fn io(e: PlotError) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// Writes every figure into `dir`.
pub fn write_all(
    dir: &Path,
    rotor: &LinearRotor,
    d: &ReducedDesign,
    report: &FidelityReport,
    full: &FullReference,
) -> std::io::Result<Vec<String>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for (p, pair) in full.pairs.iter().enumerate() {
        let mag = |v: &[nalgebra::Complex<f64>]| v.iter().map(|h| h.norm() * 1e6).collect::<Vec<_>>();
        let chart = Chart::new(
            format!("Receptance {} ({} modes, {} states)", pair.label(), report.modes_retained, report.states),
            "frequency (Hz)",
            "|H| (um/N)",
        )
        .with(Series::line("full FE (324 DOF)", full.f_hz.clone(), mag(&full.frf[p])))
        .with(Series::dashed("reduced", full.f_hz.clone(), mag(&report.frf_reduced[p])));
        let name = format!(
            "frf_{}_{}_by_{}.png",
            ["disc", "damper"][pair.output],
            ["x", "y"][pair.plane],
            ["damper", "disc"][pair.input]
        );
        line_chart(&dir.join(&name), &chart).map_err(io)?;
        written.push(name);
    }
    let cats: Vec<String> =
        report.reduced_freqs_hz.iter().enumerate().map(|(i, f)| format!("mode {} ({f:.2} Hz)", i + 1)).collect();
    let mut bars = BarChart::new("Retained-mode frequency error of the exported model", "error (%)", cats);
    for (s, rpm) in report.speeds_rpm.iter().enumerate() {
        bars = bars.group(format!("{rpm} rpm"), report.mode_errors_pct.iter().map(|m| m[s]).collect());
    }
    bar_chart(&dir.join("freq_error.png"), &bars).map_err(io)?;
    written.push("freq_error.png".into());

    let steps = (0.4 / d.options.period_s).round() as usize;
    let full_t = full_time_response(rotor, d.options.design_speed_rad_s, d.options.period_s, steps);
    let red_t = reduced_time_response(rotor, d, steps);
    let t: Vec<f64> = (0..=steps).map(|k| k as f64 * d.options.period_s).collect();
    let um = |v: Vec<f64>| v.into_iter().map(|x| x * 1e6).collect::<Vec<_>>();
    let chart = Chart::new(
        format!("Disc x from rest, unbalance at {:.0} rpm", d.options.design_speed_rad_s * 30.0 / std::f64::consts::PI),
        "time (s)",
        "disc x (um)",
    )
    .with(Series::line("full FE, Newmark", t.clone(), um(full_t.iter().map(|p| p[0]).collect())))
    .with(Series::dashed("reduced, exported f32 ZOH", t, um(red_t)));
    line_chart(&dir.join("time_response.png"), &chart).map_err(io)?;
    written.push("time_response.png".into());
    Ok(written)
}
