//! `host-sim simulate --rpm R --duration-s T --viscosity-pa-s MU [--json] [--out DIR]`: open-loop nonlinear run at
//! constant speed and constant damper viscosity.
//!
//! The run starts on the linear unbalance steady state (damper linearised at MU), which removes most of the start-up
//! transient so that short runs already show the nonlinear orbit; `--from-rest` starts from the undeformed rotor
//! at rest instead. Statistics are over the last `integration.steady_window_revolutions` (5) revolutions; `wall_s`
//! and `realtime_factor` time the integration loop only (not the set-up or the output files).

use super::{check_step, load_spec, prepare_out_dir};
use plots::{line_chart, orbit_plot, write_csv, Chart, Series};
use rotor::integrate::plant_failure_hint;
use rotor::integrate::{Plant, SpeedProfile};
use rotor::spec::run_limits::{DT_US, DURATION_S, RUN_RPM, VISCOSITY_PA_S};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Shaft speed, rpm (constant).
    #[arg(long, allow_hyphen_values = true)]
    pub rpm: f64,
    /// Simulated time, s.
    #[arg(long, allow_hyphen_values = true)]
    pub duration_s: f64,
    /// Damper fluid viscosity, Pa s (default: the spec's sfd.mu_f_pa_s, the field-off value).
    #[arg(long, value_name = "MU", allow_hyphen_values = true)]
    pub viscosity_pa_s: Option<f64>,
    /// Time step in microseconds (default: one revolution / integration.steps_per_revolution; 100 us at 1000 rpm).
    #[arg(long, allow_hyphen_values = true)]
    pub dt_us: Option<f64>,
    /// Start from rest instead of the linear steady state.
    #[arg(long)]
    pub from_rest: bool,
    /// Write simulate.csv (time series: time_s, disc/damper x, y in um, eps, film forces, speed_rpm, viscosity_pa_s), simulate.json, orbit.png and radius.png into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// JSON on stdout instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Partial TOML overriding any subset of the built-in rotor (rotor-default.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

/// At most this many rows in the CSV (longer runs are decimated evenly).
const MAX_ROWS: usize = 200_000;

pub fn run(a: Args) -> anyhow::Result<()> {
    RUN_RPM.check(a.rpm)?;
    DURATION_S.check(a.duration_s)?;
    if let Some(mu) = a.viscosity_pa_s {
        VISCOSITY_PA_S.check(mu)?;
    }
    if let Some(us) = a.dt_us {
        DT_US.check(us)?;
    }
    if let Some(dir) = &a.out {
        prepare_out_dir("--out", dir)?;
    }
    let spec = load_spec(&a.config)?;
    let mu = a.viscosity_pa_s.unwrap_or(spec.sfd.mu_f_pa_s);
    let rev_s = 60.0 / a.rpm;
    let spr = spec.integration.steps_per_revolution.max(1) as f64;
    let (dt_s, dt_source) = match a.dt_us {
        Some(us) => (us * 1e-6, "--dt-us"),
        None => (rev_s / spr, "integration.steps_per_revolution"),
    };
    check_step(dt_source, dt_s, rev_s, a.duration_s)?;
    let steps = (a.duration_s / dt_s).round().max(1.0) as usize;
    let window_revs = spec.integration.steady_window_revolutions.max(1);
    let window_steps = ((window_revs as f64 * rev_s / dt_s).round() as usize).clamp(1, steps);
    // a run shorter than the configured window reports the revolutions it really averaged
    let window_label = if (window_revs as f64 * rev_s / dt_s).round() as usize <= steps {
        window_revs.to_string()
    } else {
        format!("{:.2}", window_steps as f64 * dt_s / rev_s)
    };

    let explain = |e: rotor::integrate::PlantError| anyhow::anyhow!("{e}; {}", plant_failure_hint(&spec, &e));
    let mut plant = Plant::new(&spec, SpeedProfile::constant_rpm(a.rpm)?).map_err(explain)?;
    if !a.from_rest {
        plant.start_from_linear_steady_state(mu).map_err(explain)?;
    }
    let every = steps.div_ceil(MAX_ROWS).max(1);
    let cols = 9;
    let mut rec: Vec<Vec<f64>> = (0..cols).map(|_| Vec::with_capacity(steps / every + 2)).collect();
    let record = |p: &Plant, rec: &mut Vec<Vec<f64>>| {
        let (d, j, f) = (p.disc_xy_m(), p.damper_xy_m(), p.sfd_force_n());
        let row = [p.time_s(), d[0] * 1e6, d[1] * 1e6, d[0].hypot(d[1]) * 1e6, j[0] * 1e6, j[1] * 1e6];
        for (c, v) in row.into_iter().chain([p.damper_eccentricity(), f[0], f[1]]).enumerate() {
            rec[c].push(v);
        }
    };
    if a.out.is_some() {
        record(&plant, &mut rec);
    }
    let (mut rmin, mut rmax, mut rsum) = (f64::INFINITY, 0.0f64, 0.0);
    let (mut emin, mut emax) = (f64::INFINITY, 0.0f64);
    let mut forces = rotor::transmitted::ForceMaxima::default();
    let t0 = Instant::now();
    for k in 1..=steps {
        plant.advance(dt_s, mu).map_err(explain)?;
        if k > steps - window_steps {
            let r = plant.disc_xy_m()[0].hypot(plant.disc_xy_m()[1]);
            let e = plant.damper_eccentricity();
            rmin = rmin.min(r);
            rmax = rmax.max(r);
            rsum += r;
            emin = emin.min(e);
            emax = emax.max(e);
            forces.include(&rotor::transmitted::transmitted_force(&plant));
        }
        if a.out.is_some() && (k % every == 0 || k == steps) {
            record(&plant, &mut rec);
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let simulated_s = steps as f64 * dt_s;
    let out = json!({
        "speed_rpm": a.rpm,
        "duration_s": simulated_s,
        "viscosity_pa_s": mu,
        "dt_s": dt_s,
        "start": if a.from_rest { "rest" } else { "linear_steady_state" },
        "window_revolutions": window_steps as f64 * dt_s / rev_s,
        "disc_radius_um": {"min": rmin * 1e6, "mean": rsum / window_steps as f64 * 1e6, "max": rmax * 1e6},
        "damper_eccentricity": {"min": emin, "max": emax},
        "force_n": forces,
        "steps": steps,
        "wall_s": wall_s,
        "realtime_factor": simulated_s / wall_s,
    });
    if let Some(dir) = &a.out {
        // tidy: the run's speed and viscosity as columns, so that files of several runs concatenate
        let header = [
            "time_s",
            "disc_x_um",
            "disc_y_um",
            "disc_r_um",
            "damper_x_um",
            "damper_y_um",
            "damper_eps",
            "sfd_fx_n",
            "sfd_fy_n",
            "speed_rpm",
            "viscosity_pa_s",
        ];
        let n = rec[0].len();
        let (speed, visc) = (vec![a.rpm; n], vec![mu; n]);
        let columns: Vec<&[f64]> =
            rec.iter().map(|c| c.as_slice()).chain([speed.as_slice(), visc.as_slice()]).collect();
        write_csv(&dir.join("simulate.csv"), &header, &columns)?;
        let json_path = dir.join("simulate.json");
        std::fs::write(&json_path, serde_json::to_string_pretty(&out)?)
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", json_path.display()))?;
        // Orbit over the statistics window, radius over the whole run.
        let first = rec[0].len().saturating_sub(window_steps / every + 1);
        let title = format!("Orbits at {} rpm, mu {mu} Pa s (last {window_label} rev)", a.rpm);
        // the journal's limit: the damper clearance circle
        let c_um = spec.sfd.clearance_m * 1e6;
        let turn: Vec<f64> = (0..=180).map(|i| f64::from(i) * std::f64::consts::TAU / 180.0).collect();
        let orbit = Chart::new(title, "x (um)", "y (um)")
            .with(Series::line(
                format!("disc (node {})", spec.disc_probe_node()),
                rec[1][first..].to_vec(),
                rec[2][first..].to_vec(),
            ))
            .with(Series::line("damper journal", rec[4][first..].to_vec(), rec[5][first..].to_vec()))
            .with(Series::dashed(
                "damper clearance",
                turn.iter().map(|t| c_um * t.cos()).collect(),
                turn.iter().map(|t| c_um * t.sin()).collect(),
            ));
        orbit_plot(&dir.join("orbit.png"), &orbit)?;
        let radius = Chart::new(format!("Disc radius ({} rpm, mu {mu} Pa s)", a.rpm), "t (s)", "radius (um)")
            .with(Series::line("disc", rec[0].clone(), rec[3].clone()));
        line_chart(&dir.join("radius.png"), &radius)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} rpm, mu {mu} Pa s, {} s ({steps} steps of {:.1} us): disc radius over the last {window_label} rev \
             min {:.3} mean {:.3} max {:.3} um, damper eccentricity {:.4}..{:.4}; transmitted force max: bearing {:.3} N, damper {:.3} N, total {:.3} N; \
             {wall_s:.3} s wall ({:.1}x real time)",
            a.rpm,
            // rounded to the microsecond: the sum of the steps is not a decimal number
            (simulated_s * 1e6).round() / 1e6,
            dt_s * 1e6,
            rmin * 1e6,
            rsum / window_steps as f64 * 1e6,
            rmax * 1e6,
            emin,
            emax,
            forces.bearing_max,
            forces.damper_max,
            forces.total_max,
            simulated_s / wall_s
        );
    }
    Ok(())
}
