//! `host-sim report [--config F] --out DIR`: one self-contained HTML page (`DIR/report.html`, its images and CSV
//! beside it, linked relatively) with what a rotordynamic report holds: the rotor drawing and data, the damped
//! modes and shapes at the operating speed, the Campbell diagram, the unbalance response (Bode, polar, deflected
//! shape at the first critical), API 684-style amplification factors (half-power method) and separation margins
//! of every critical speed against the operating speed, the SIL comparison (the `compare` code path, shortened),
//! the fidelity of the reduced model of the design, and the fault campaign.
//!
//! Every linear analysis includes the MRSFD at its field-off viscosity `mu_f` (the damper at 0 A), as the rig runs.

use super::compare::SilArgs;
use super::{prepare_out_dir, speed_grid};
use anyhow::Context;
use host_sim::faults::{run_campaign, CampaignSettings};
use host_sim::sil::experiments::{self, CompareResult};
use rotor::analysis::api684::{self, HalfPower, Margin};
use rotor::analysis::campbell::{log_dec, CriticalSpeeds};
use rotor::analysis::{LinearRotor, Whirl};
use rotor::drawing::RotorLayout;
use rotor::integrate::SpeedProfile;
use rotor::spec::run_limits::{CAMPBELL_POINTS, DURATION_S};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Rig file overriding the built-in rig (rotor/rotor-default.toml); default: the built-in rig.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Run this design (a directory written by `reduced-model design`) in the SIL comparison and the fault
    /// campaign, and report its fidelity, instead of deriving the rig's own; refused unless it is the rig's.
    #[arg(long, value_name = "DIR")]
    pub design: Option<PathBuf>,
    /// Output directory: report.html and the files it links (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Closed-loop time of each SIL run after the 0.5 s settle (s); the statistics cover the last 10 revolutions.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub sil_duration_s: f64,
    /// Controlled laws of the SIL comparison (the baselines and the constant-current sweep always run).
    #[arg(long, value_delimiter = ',', default_value = "fl,smc,fuzzy,limit")]
    pub laws: Vec<String>,
    /// Leave the SIL comparison out.
    #[arg(long)]
    pub no_sil: bool,
    /// Closed-loop time per fault class of the fault campaign (law fl) (s).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub fault_duration_s: f64,
    /// Leave the fault campaign out.
    #[arg(long)]
    pub no_faults: bool,
    /// Speeds of the Campbell diagram (each a full eigen-solve; the critical speeds are refined separately).
    #[arg(long, default_value_t = 41, allow_hyphen_values = true)]
    pub campbell_points: usize,
}

/// Half-width of the dense unbalance grid around each critical speed, relative.
const DENSE_HALF_WIDTH: f64 = 0.12;
/// Speeds of the dense grid around each critical speed.
const DENSE_POINTS: usize = 601;

/// One critical speed with its API 684 evaluation.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CriticalRow {
    pub mode: usize,
    pub whirl: Whirl,
    pub speed_rpm: f64,
    pub damping_ratio: f64,
    pub log_dec: f64,
    /// Half-power points of the disc response (`None`: no peak of the disc response near this critical speed).
    pub half_power: Option<HalfPower>,
    pub margin: Margin,
}

/// The API 684 table: every critical speed against the operating speed `op_rpm` (the rig gives one operating
/// speed; the range is that speed).
pub fn critical_rows(crit: &CriticalSpeeds, speeds: &[f64], disc_um: &[f64], op_rpm: f64) -> Vec<CriticalRow> {
    crit.critical_speeds_rpm
        .iter()
        .map(|c| {
            let hp = api684::half_power(
                speeds,
                disc_um,
                c.rpm * (1.0 - 0.5 * DENSE_HALF_WIDTH),
                c.rpm * (1.0 + 0.5 * DENSE_HALF_WIDTH),
            );
            // a peak that is another critical speed's (a backward mode the unbalance hardly excites) is not this one's
            let hp = hp.filter(|h| (h.peak_rpm / c.rpm - 1.0).abs() < 0.02);
            CriticalRow {
                mode: c.mode,
                whirl: c.whirl,
                speed_rpm: c.rpm,
                damping_ratio: c.damping_ratio,
                log_dec: log_dec(c.damping_ratio),
                half_power: hp,
                margin: api684::separation_margin(c.rpm, hp.map(|h| h.amplification_factor), op_rpm, op_rpm),
            }
        })
        .collect()
}

/// Sorted union of a coarse grid and a dense grid around each critical speed.
fn sweep_speeds(max_rpm: f64, crit: &CriticalSpeeds) -> Vec<f64> {
    let mut v = rotor::analysis::campbell::speed_grid_rpm(max_rpm, 401);
    for c in &crit.critical_speeds_rpm {
        let (lo, hi) = (c.rpm * (1.0 - DENSE_HALF_WIDTH), (c.rpm * (1.0 + DENSE_HALF_WIDTH)).min(max_rpm));
        v.extend((0..DENSE_POINTS).map(|k| lo + (hi - lo) * k as f64 / (DENSE_POINTS - 1) as f64));
    }
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// An HTML table from a header and rows of cells (escaped).
fn html_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table>\n<tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s.push_str("</tr>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", esc(c));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
    s
}

fn figure(file: &str, caption: &str) -> String {
    format!(
        "<figure><a href=\"{f}\"><img src=\"{f}\" alt=\"{c}\"></a><figcaption>{c} (<code>{f}</code>)</figcaption></figure>\n",
        f = esc(file),
        c = esc(caption)
    )
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

pub fn run(a: Args) -> anyhow::Result<()> {
    // every flag and the rig first: nothing long runs before a bad input is reported
    prepare_out_dir("--out", &a.out)?;
    DURATION_S.check_as("--sil-duration-s", a.sil_duration_s)?;
    DURATION_S.check_as("--fault-duration-s", a.fault_duration_s)?;
    CAMPBELL_POINTS.check_count(a.campbell_points).map_err(|e| anyhow::anyhow!("`--campbell-points`: {e}"))?;
    let known: Vec<String> = host_sim::sil::cases::controlled_cases().into_iter().map(|c| c.label).collect();
    if let Some(bad) = a.laws.iter().find(|l| !known.contains(l)) {
        anyhow::bail!("invalid `--laws` = {bad}: expected one of {}", known.join(", "));
    }
    let sil = SilArgs {
        config: a.config.clone(),
        paper: false,
        seed: 1,
        noise_um: None,
        period_us: None,
        settle_s: 0.5,
        window_rev: 10.0,
        full_modes: 4,
        limit_um: None,
        limit_attack_gain: None,
        limit_release_gain: None,
        limit_base_viscosity_pa_s: None,
        design: a.design.clone(),
        json: false,
        out: None,
    };
    let spec = sil.spec()?;
    // checked before the linear analyses; the SIL comparison loads it again through `sil.design`
    let given = a.design.as_ref().map(|dir| host_sim::sil::design_in(dir, &spec)).transpose()?;
    let op = spec.operation.speed_rpm;
    if !a.no_faults {
        check_fault_duration(a.fault_duration_s, spec.controller.period_s())?;
    }
    let layout = RotorLayout::of(&spec);
    let dir = &a.out;
    let mu_f = spec.sfd.mu_f_pa_s;
    let lr = LinearRotor::new(&spec, Some(mu_f))?;
    let max_rpm = super::unbalance::default_max_rpm(&lr, op)?;
    eprintln!("report: linear analyses up to {max_rpm:.0} rpm (damper at mu_f = {mu_f} Pa s)");
    let crit = lr.critical_speeds(max_rpm, 21)?;
    let camp = lr.campbell(&speed_grid(max_rpm, a.campbell_points, CAMPBELL_POINTS)?, 8)?;
    camp.write_all(dir)?;
    let modal = lr.damped_modes_rpm(op, 8)?;
    modal.write_all(dir)?;
    let speeds = sweep_speeds(max_rpm, &crit);
    let mut sweep = lr.unbalance_sweep(&speeds)?;
    sweep.critical_rpm = crit.labels().into_iter().map(|(rpm, _, t)| (rpm, t)).collect();
    sweep.write_all(dir)?;
    let first = crit.first_forward().map(|c| c.rpm);
    if let Some(rpm) = first {
        lr.write_deflected_shape(dir, "first_critical", rpm, &format!("first forward critical, {rpm:.0} rpm"))?;
    }
    let disc_um: Vec<f64> = sweep.disc.iter().map(|o| o.major_m * 1e6).collect();
    let rows = critical_rows(&crit, &speeds, &disc_um, op);
    let op_response = lr.unbalance_sweep(&[op])?;

    // the SIL comparison through the compare code path, and the design's fidelity
    let (compare, design) = if a.no_sil {
        (None, given.map_or_else(|| host_sim::sil::design_for(&spec), Ok)?)
    } else {
        eprintln!("report: SIL comparison at {op:.0} rpm, {} s closed loop per law", a.sil_duration_s);
        let scn = sil.scenario(spec.clone(), SpeedProfile::constant_rpm(op)?, a.sil_duration_s, "--sil-duration-s")?;
        let res = experiments::compare(&scn, sil.window_rev, Some(&a.laws), false)?;
        let json = serde_json::to_string_pretty(&res)?;
        plots::write_text(&dir.join("sil_compare.json"), &json)?;
        (Some(res), scn.design.clone())
    };
    let faults = if a.no_faults {
        None
    } else {
        eprintln!("report: fault campaign (fl, {} s per class)", a.fault_duration_s);
        let s = CampaignSettings {
            speed_rpm: op,
            rig: spec.clone(),
            design: Some(design.clone()),
            duration_s: a.fault_duration_s,
            ..Default::default()
        };
        let res = run_campaign(&s)?;
        plots::write_text(&dir.join("faults.json"), &serde_json::to_string_pretty(&res)?)?;
        Some(res)
    };
    let json = serde_json::json!({
        "operating_rpm": op,
        "damper_c_ns_m": lr.damper_c_ns_m,
        "critical_speeds": rows,
        "design": design.summary,
    });
    plots::write_text(&dir.join("report.json"), &serde_json::to_string_pretty(&json)?)?;

    let mut h = String::new();
    let rig =
        a.config.as_ref().map_or("built-in rig (rotor/rotor-default.toml)".to_string(), |p| p.display().to_string());
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Rotordynamic report: {r}</title>\n\
         <style>body{{font-family:sans-serif;max-width:1150px;margin:auto;padding:1em}}table{{border-collapse:collapse;\
         margin:0.5em 0}}td,th{{border:1px solid #999;padding:3px 8px;text-align:right}}th{{background:#eee}}\
         td:first-child{{text-align:left}}img{{max-width:100%}}figure{{margin:1em 0}}</style>\n</head>\n<body>\n\
         <h1>Rotordynamic report</h1>\n<p>Rig: <code>{r}</code>. Produced by <code>host-sim report</code>. Linear analyses \
         include the MRSFD at its field-off viscosity mu_f = {mu_f} Pa s (small-motion damping {c:.3} N s/m).</p>\n",
        r = esc(&rig),
        c = lr.damper_c_ns_m
    );
    h.push_str("<h2>Rotor</h2>\n");
    h.push_str(&figure("rotor_geometry.png", "Rotor geometry: shaft sections, disc, MRSFD journal and bearings"));
    let data: Vec<Vec<String>> = layout.data_rows().into_iter().map(|(k, v)| vec![k, v]).collect();
    h.push_str(&html_table(&["quantity", "value"], &data));

    let _ = writeln!(h, "<h2>Damped modes at the operating speed ({op:.0} rpm)</h2>");
    let mrows: Vec<Vec<String>> = modal
        .modes
        .iter()
        .map(|m| {
            vec![
                m.index.to_string(),
                format!("{:.3}", m.freq_hz),
                format!("{:.3e}", m.damping_ratio),
                format!("{:.4}", m.log_dec),
                m.whirl.as_str().into(),
            ]
        })
        .collect();
    h.push_str(&html_table(&["mode", "frequency [Hz]", "damping ratio", "log dec", "whirl"], &mrows));
    h.push_str(&figure("mode_shapes.png", "Signed mode shapes with the bearings (B1, B2), disc and MRSFD marked"));
    h.push_str("<p>Data: <a href=\"modes.csv\">modes.csv</a>, <a href=\"mode_shapes.csv\">mode_shapes.csv</a>.</p>\n");

    let _ = writeln!(h, "<h2>Campbell diagram and critical speeds (0 to {max_rpm:.0} rpm)</h2>");
    h.push_str(&figure("campbell.png", "Campbell diagram: markers coloured by log decrement, 1x and 2x lines"));
    h.push_str("<p>Data: <a href=\"campbell.csv\">campbell.csv</a>.</p>\n");

    h.push_str("<h2>Unbalance response</h2>\n");
    let o = &op_response.disc[0];
    let _ = writeln!(
        h,
        "<p>Unbalance {:.3e} kg m at node {}. At the operating speed the disc orbit semi-major axis is {:.2} um, the \
         damper journal's {:.2} um (clearance {:.0} um).</p>",
        layout.unbalance_kg_m,
        layout.unbalance_node,
        o.major_m * 1e6,
        op_response.damper[0].major_m * 1e6,
        layout.damper_clearance_m * 1e6
    );
    let (k_max, j_max) = sweep
        .damper
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.major_m.total_cmp(&b.1.major_m))
        .map_or((0, 0.0), |(k, o)| (k, o.major_m));
    let share = j_max / layout.damper_clearance_m;
    let _ = writeln!(
        h,
        "<p>Largest damper journal orbit of the sweep: {:.1} um at {:.0} rpm, eccentricity {:.2} of the clearance. \
         On a centred circular orbit of that eccentricity the short-bearing pi-film damps {:.2} times its \
         small-motion value ((1 - eps^2)^-3/2): {}</p>",
        j_max * 1e6,
        speeds[k_max],
        share,
        (1.0 - share.min(0.99).powi(2)).powf(-1.5),
        if share > 0.4 {
            "the linear response is outside its range there; the nonlinear plant of the SIL runs is the reference."
        } else {
            "the linear model holds."
        }
    );
    h.push_str(&figure("unbalance_bode.png", "Unbalance response, Bode: amplitude (log) and phase lag"));
    h.push_str(&figure("unbalance_polar.png", "Unbalance response of the disc, polar"));
    h.push_str(&figure("transmitted_force.png", "Force transmitted to ground (bearings, damper housing, total)"));
    if first.is_some() {
        h.push_str(&figure(
            "deflected_shape_first_critical.png",
            "Deflected shape at the first forward critical speed",
        ));
    }
    h.push_str(
        "<p>Data: <a href=\"unbalance.csv\">unbalance.csv</a>, <a href=\"transmitted_force.csv\">transmitted_force.csv</a>.</p>\n",
    );

    let _ = writeln!(
        h,
        "<h2>Separation margins and amplification factors (API 684 style)</h2>\n<p>Operating speed {op:.0} rpm (the \
         rig gives one speed; the operating range is that speed). Amplification factor AF = N_c / (N_2 - N_1) from the \
         half-power points of the disc's unbalance response; required margin: none for AF &lt; 2.5, else \
         17 (1 - 1/(AF - 1.5)) % below and 10 + 17 (1 - 1/(AF - 1.5)) % (at most 26 %) above the operating range. \
         \"-\": the disc response has no peak at this critical speed (a mode the unbalance does not excite). The \
         members of a pair closer than the half-power bandwidth share one peak (the same peak speed in the table).</p>"
    );
    let crows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let hp = r.half_power;
            vec![
                format!("{} ({})", r.mode, r.whirl.as_str()),
                format!("{:.1}", r.speed_rpm),
                format!("{:.4}", r.log_dec),
                opt(hp.map(|h| h.peak_rpm), 1),
                opt(hp.map(|h| h.peak_amplitude), 1),
                opt(hp.map(|h| h.n1_rpm), 1),
                opt(hp.map(|h| h.n2_rpm), 1),
                opt(hp.map(|h| h.amplification_factor), 2),
                format!("{:.1}", 1.0 / (2.0 * r.damping_ratio)),
                format!("{:?}", r.margin.side).to_lowercase(),
                format!("{:.1}", r.margin.actual_pct),
                format!("{:.1}", r.margin.required_pct),
                if r.margin.meets { "yes".into() } else { "no".into() },
            ]
        })
        .collect();
    h.push_str(&html_table(
        &[
            "mode",
            "critical [rpm]",
            "log dec",
            "peak at [rpm]",
            "peak [um]",
            "N1 [rpm]",
            "N2 [rpm]",
            "AF",
            "1/(2 zeta)",
            "vs operating",
            "margin [%]",
            "required [%]",
            "meets",
        ],
        &crows,
    ));

    h.push_str("<h2>Software-in-the-loop comparison</h2>\n");
    match &compare {
        Some(res) => h.push_str(&compare_section(res, &a)),
        None => h.push_str("<p>Not run (<code>--no-sil</code>).</p>\n"),
    }

    let f = &design.summary.fidelity;
    let d = &design.summary;
    let _ = writeln!(
        h,
        "<h2>Design: reduced model fidelity</h2>\n<p>Design {} ({}), {} states ({} modes retained, residual {}), \
         period {:.0} us, designed at {:.0} rpm, {} TS rules.</p>",
        esc(&d.fingerprint),
        if d.built_in { "built-in" } else { "designed for this rig" },
        d.states,
        f.modes_retained,
        esc(&f.residual),
        d.period_s * 1e6,
        d.design_speed_rpm,
        d.rules
    );
    let mut frows: Vec<Vec<String>> = f
        .speeds_rpm
        .iter()
        .zip(&f.freq_error_max_pct)
        .map(|(s, e)| vec![format!("max frequency error at {s:.0} rpm [%]"), format!("{e:.4}")])
        .collect();
    frows.push(vec!["max FRF error [%]".into(), format!("{:.4}", f.frf_error_max_pct)]);
    frows.push(vec!["unbalance orbit error [%]".into(), format!("{:.4}", f.orbit_error_pct)]);
    frows.push(vec!["observer spectral radius".into(), format!("{:.6}", f.observer_spectral_radius)]);
    frows.push(vec!["retained frequencies [Hz]".into(), fmt_list(&d.retained_freq_hz, 3)]);
    frows.push(vec![
        "TS model test RMSE (B_r, B_t) [% of range]".into(),
        fmt_list(&d.ts_test_rmse_rel.map(|v| v * 100.0), 5),
    ]);
    frows.push(vec!["meets the fidelity targets".into(), if f.meets_targets { "yes".into() } else { "no".into() }]);
    h.push_str(&html_table(&["quantity", "value"], &frows));
    plots::write_text(&dir.join(reduced_model::design::FIDELITY_CSV_FILE), &f.csv())?;
    let _ = writeln!(
        h,
        "<p>Data: <a href=\"{0}\">{0}</a> (metric, speed, value, unit, target, met).</p>",
        reduced_model::design::FIDELITY_CSV_FILE
    );

    h.push_str("<h2>Fault campaign</h2>\n");
    match &faults {
        Some(c) => {
            let _ = writeln!(
                h,
                "<p>Law fl at {:.0} rpm, {} s per class, safe current {} A, recovery {} frames; one fault class at a \
                 time. Data: <a href=\"faults.json\">faults.json</a>.</p>",
                c.settings.speed_rpm, c.settings.duration_s, c.safe_current_a, c.recovery_frames
            );
            let dash = |v: Option<u64>| v.map_or("-".to_string(), |v| v.to_string());
            let rows: Vec<Vec<String>> = c
                .rows
                .iter()
                .map(|r| {
                    vec![
                        r.fault.clone(),
                        r.injected.to_string(),
                        r.detected.to_string(),
                        dash(r.detection_delay_periods_max),
                        dash(r.failsafe_latency_periods_max),
                        r.out_of_range_commands.to_string(),
                        r.panics.to_string(),
                        r.recovered.to_string(),
                        format!("{:.1}", r.radius_um_max),
                    ]
                })
                .collect();
            h.push_str(&html_table(
                &[
                    "fault",
                    "injected",
                    "detected",
                    "delay [periods]",
                    "fail-safe latency [periods]",
                    "commands out of range",
                    "panics",
                    "recovered",
                    "max radius [um]",
                ],
                &rows,
            ));
        }
        None => h.push_str("<p>Not run (<code>--no-faults</code>).</p>\n"),
    }
    h.push_str("</body>\n</html>\n");
    let path = dir.join("report.html");
    std::fs::write(&path, h).with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

/// The fault campaign needs every class's last episode inside the run: refused here, before the long work, with
/// the shortest duration that fits.
fn check_fault_duration(duration_s: f64, period_s: f64) -> anyhow::Result<()> {
    let d = CampaignSettings::default();
    let (start, gap) = ((d.window_start_s / period_s).round() as u64, (d.episode_gap_s / period_s).round() as u64);
    let periods = (duration_s / period_s).round() as u64;
    let needed = host_sim::faults::FaultClass::ALL
        .iter()
        .filter_map(|c| c.episodes(gap).last().map(|&(s0, l)| start + s0 + l + 3))
        .max()
        .unwrap_or(0);
    if periods < needed {
        anyhow::bail!(
            "invalid `--fault-duration-s` = {duration_s}: the fault campaign's last episode ends at {:.3} s; expected at \
             least that (or `--no-faults`)",
            needed as f64 * period_s
        );
    }
    Ok(())
}

/// A law's coil power `p_w` against the power `p_fix_w` of the fixed current with the same max radius.
fn verdict(p_w: f64, p_fix_w: f64) -> String {
    // below 1 mW both are "no current" (the command's f32 rounding and the coil's ripple)
    const NONE_W: f64 = 1e-3;
    match (p_w < NONE_W, p_fix_w < NONE_W) {
        (true, true) => "equal: neither needs current for this radius".into(),
        (false, true) => format!("worse: {p_w:.3} W where 0 A gives the same radius"),
        (true, false) => format!("better: no current where the fixed current needs {p_fix_w:.3} W"),
        (false, false) => {
            let ratio = p_w / p_fix_w;
            let word = if ratio < 0.99 {
                "better"
            } else if ratio <= 1.01 {
                "equal"
            } else {
                "worse"
            };
            format!("{word}: {ratio:.2} x the fixed current's power")
        }
    }
}

fn fmt_list(v: &[f64], digits: usize) -> String {
    v.iter().map(|x| format!("{x:.digits$}")).collect::<Vec<_>>().join(", ")
}

/// The SIL table of the report: every row of `compare` with the verdict against the fixed current of the same
/// max radius.
fn compare_section(res: &CompareResult, a: &Args) -> String {
    let mut h = format!(
        "<p>What ran: <code>host-sim compare --laws {} --duration-s {}</code> (the compare code path): {:.0} rpm, \
         {:.2} s closed loop after {:.2} s open-loop settling, statistics over the last {:.0} revolutions \
         ({:.3} to {:.3} s), seed {}. The baselines and the constant-current sweep always run. Verdict: the coil \
         power of the law against a fixed current giving the same max radius (from a fine sweep in 0.1 A steps). \
         Data: <a href=\"sil_compare.json\">sil_compare.json</a>.</p>\n",
        esc(&a.laws.join(",")),
        a.sil_duration_s,
        res.speed_rpm,
        res.duration_s,
        res.settle_s,
        res.steady_window.revolutions,
        res.steady_window.from_s,
        res.steady_window.to_s,
        res.seed
    );
    let rows: Vec<Vec<String>> = res
        .rows
        .iter()
        .map(|r| {
            let (i_fix, p_fix, verdict) = match (res.is_baseline(&r.law), r.vs_fixed_current) {
                (true, _) => ("-".into(), "-".into(), "baseline".to_string()),
                (false, None) => ("-".into(), "-".into(), "no fixed current up to I_max is this small".into()),
                (false, Some(m)) => {
                    (format!("{:.3}", m.current_a), format!("{:.3}", m.power_w), verdict(r.coil_power_w, m.power_w))
                }
            };
            vec![
                r.law.clone(),
                format!("{:.2}", r.radius_um.max),
                format!("{:.2}", r.radius_um.mean),
                format!("{:.1}", r.reduction_max_pct),
                format!("{:.3}", r.coil_power_w),
                format!("{:.2}", r.force_n.total_max),
                i_fix,
                p_fix,
                verdict,
            ]
        })
        .collect();
    h.push_str(&html_table(
        &[
            "law",
            "max radius [um]",
            "mean radius [um]",
            "reduction of max [%]",
            "coil power [W]",
            "transmitted force [N]",
            "fixed current, same radius [A]",
            "its power [W]",
            "verdict",
        ],
        &rows,
    ));
    h
}

#[cfg(test)]
mod tests {
    use super::verdict;

    #[test]
    fn verdict_against_the_fixed_current() {
        assert_eq!(verdict(0.0, 0.0), "equal: neither needs current for this radius");
        assert_eq!(verdict(8.697, 0.0), "worse: 8.697 W where 0 A gives the same radius");
        assert_eq!(verdict(0.0, 2.0), "better: no current where the fixed current needs 2.000 W");
        assert_eq!(verdict(8.847, 3.360), "worse: 2.63 x the fixed current's power");
        assert_eq!(verdict(4.172, 4.170), "equal: 1.00 x the fixed current's power");
        assert_eq!(verdict(1.0, 2.0), "better: 0.50 x the fixed current's power");
    }
}
