//! Tidy CSV: the time series of `simulate` and of the SIL traces share the column names and units (`time_s`,
//! `speed_rpm`, `disc_x_um`, ...), carry the law as a column, and the values agree with each other (radius from
//! x and y); the unbalance CSV is long format with the location as a column. Beyond the tables: the run-up's 1x
//! tracking against its envelope (a circular synchronous orbit's 1x amplitude is its radius) and its phase through
//! the critical speed; the steady spectrum's running-speed line against the orbit radius; the fault campaign's CSVs
//! and supervisor timelines against its JSON.

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

fn host_sim(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_host-sim")).args(args).output().expect("run host-sim");
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// Header and rows of a CSV without quoted fields.
fn read(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows: Vec<Vec<String>> = lines.map(|l| l.split(',').map(str::to_string).collect()).collect();
    assert!(rows.iter().all(|r| r.len() == header.len()), "{}: ragged", path.display());
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

#[test]
fn time_series_share_names_units_and_carry_the_law() {
    let dir = std::env::temp_dir().join(format!("host-sim-tidy-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    host_sim(&["simulate", "--rpm", "1000", "--duration-s", "0.2", "--out", &format!("{d}/sim")]);
    host_sim(&["compare", "--laws", "fl", "--duration-s", "0.7", "--out", &format!("{d}/cmp")]);
    host_sim(&["unbalance", "--max-rpm", "2000", "--points", "21", "--out", &format!("{d}/unb")]);
    let (hs, rs) = read(&dir.join("sim/simulate.csv"));
    let (ht, rt) = read(&dir.join("cmp/trace_fl.csv"));
    assert_eq!(ht[0], "law");
    assert!(rt.iter().all(|r| r[0] == "fl"));
    for name in ["time_s", "speed_rpm", "disc_x_um", "disc_y_um"] {
        let (a, b) = (col(&hs, name), col(&ht, name));
        // same quantity, same unit: the first samples of both runs start from the same linear steady state
        let (va, vb): (f64, f64) = (rs[0][a].parse().unwrap(), rt[0][b].parse().unwrap());
        if name == "speed_rpm" {
            assert_eq!(va, vb);
        } else if name != "time_s" {
            assert!(va.abs() > 10.0 && vb.abs() > 10.0, "{name} in um: {va} {vb}");
        }
    }
    let (x, y, r) = (col(&ht, "disc_x_um"), col(&ht, "disc_y_um"), col(&ht, "disc_radius_um"));
    for row in rt.iter().step_by(97) {
        let v = |i: usize| row[i].parse::<f64>().unwrap();
        assert!((v(x).hypot(v(y)) - v(r)).abs() < 1e-9 * v(r).max(1.0), "{row:?}");
    }
    // the controller's side of the trace: mode, flags and the observer's radius against the true one
    let (mc, ff, est) = (col(&ht, "mode_code"), col(&ht, "fault_flags"), col(&ht, "disc_radius_est_um"));
    let (dx, dy) = (col(&ht, "damper_x_um"), col(&ht, "damper_y_um"));
    let last = rt.last().unwrap();
    let v = |row: &Vec<String>, i: usize| row[i].parse::<f64>().unwrap();
    assert_eq!(v(last, mc), 1.0, "Running at the end");
    assert_eq!(v(last, ff), 0.0, "no fault flags at the end");
    // the last tenth of the run: the estimate within 2 % of the true disc radius (probe noise 0.5 um on ~80 um),
    // the damper journal moving, inside its clearance
    let clearance_um = rotor::spec::RotorSpec::default().sfd.clearance_m * 1e6;
    for row in rt.iter().skip(rt.len() * 9 / 10) {
        let (truth, e) = (v(row, r), v(row, est));
        assert!((e - truth).abs() <= 0.02 * truth, "estimate {e} um vs {truth} um");
        let dr = v(row, dx).hypot(v(row, dy));
        assert!(dr > 1.0 && dr < clearance_um, "damper {dr} um, clearance {clearance_um} um");
    }
    let (hu, ru) = read(&dir.join("unb/unbalance.csv"));
    let loc = col(&hu, "location");
    let mut per: HashMap<&str, usize> = HashMap::new();
    for row in &ru {
        *per.entry(row[loc].as_str()).or_default() += 1;
    }
    assert_eq!(per.get("disc"), Some(&21));
    assert_eq!(per.get("damper"), Some(&21));
    // the damper is in by default: its linearised damping is a column
    let c: f64 = ru[0][col(&hu, "damper_c_ns_m")].parse().unwrap();
    assert!((c - 17.857516359758787).abs() < 1e-9, "{c}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn num(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s}"))
}

#[test]
fn runup_tracking_and_spectrum_agree_with_the_orbit() {
    let dir = std::env::temp_dir().join(format!("host-sim-outputs-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    host_sim(&["runup", "--from-rpm", "1000", "--to-rpm", "1600", "--rate-rpm-s", "300", "--out", &format!("{d}/ru")]);
    // the uncontrolled rotor: 1x amplitude per revolution = its per-revolution max radius (isotropic, circular)
    let (h, rows) = read(&dir.join("ru/runup_1x.csv"));
    let (law, rpm, amp, lag) =
        (col(&h, "law"), col(&h, "speed_rpm"), col(&h, "amplitude_um"), col(&h, "phase_lag_deg"));
    let none: Vec<&Vec<String>> = rows.iter().filter(|r| r[law] == "none").collect();
    assert!(none.len() > 30, "{} revolutions", none.len());
    let (hs, summary) = read(&dir.join("ru/runup.csv"));
    let s0 = summary.iter().find(|r| r[col(&hs, "law")] == "none").expect("none row");
    let (peak_um, peak_rpm) = (num(&s0[col(&hs, "peak_radius_um")]), num(&s0[col(&hs, "peak_speed_rpm")]));
    let (best, at) =
        none.iter().map(|r| (num(&r[amp]), num(&r[rpm]))).fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    assert!((best - peak_um).abs() < 0.03 * peak_um, "1x peak {best} um vs envelope peak {peak_um} um");
    assert!((at - peak_rpm).abs() < 30.0, "1x peak at {at} rpm vs envelope at {peak_rpm} rpm");
    // through the critical speed the lag rises by about 90 degrees or more (a lightly damped mode: towards 180)
    // (the zero of the angle is the trace's first sample, so only the change is physical: unwrapped)
    let lags: Vec<f64> = none.iter().map(|r| num(&r[lag])).collect();
    let change: f64 = lags.windows(2).map(|w| (w[1] - w[0] + 540.0).rem_euclid(360.0) - 180.0).sum();
    assert!(change > 60.0 && change < 180.0, "phase lag change {change} deg through the critical speed");

    // the waterfall: each slice's tallest line is its running speed's 1x line, as tall as the 1x tracking there
    let (h, rows) = read(&dir.join("ru/runup_waterfall.csv"));
    let (law_w, slice, hz, a) =
        (col(&h, "law"), col(&h, "slice_speed_rpm"), col(&h, "frequency_hz"), col(&h, "disc_x_um"));
    let mut slices: Vec<(f64, f64, f64)> = Vec::new(); // (slice rpm, peak Hz, peak um) of `none`
    for r in rows.iter().filter(|r| r[law_w] == "none") {
        let (s_rpm, f, v) = (num(&r[slice]), num(&r[hz]), num(&r[a]));
        match slices.last_mut() {
            Some(l) if l.0 == s_rpm => {
                if v > l.2 {
                    (l.1, l.2) = (f, v);
                }
            }
            _ => slices.push((s_rpm, f, v)),
        }
    }
    // 2 s of ramp in slices of at least 3 revolutions at 1000 rpm (0.18 s): 11 slices
    assert_eq!(slices.len(), 11, "waterfall slices");
    for &(s_rpm, f, v) in &slices {
        // slices of 0.18 s: a grid of 1.4 Hz; the speed moves 55 rpm (0.9 Hz) inside one
        assert!((f - s_rpm / 60.0).abs() < 2.0, "slice at {s_rpm} rpm: peak at {f} Hz, 1x is {} Hz", s_rpm / 60.0);
        let near = none.iter().min_by(|x, y| (num(&x[rpm]) - s_rpm).abs().total_cmp(&(num(&y[rpm]) - s_rpm).abs()));
        let one_x = num(&near.unwrap()[amp]);
        assert!((v - one_x).abs() < 0.15 * one_x, "slice at {s_rpm} rpm: {v} um vs 1x tracking {one_x} um");
    }
    // the transmitted force per revolution: the uncontrolled peak sits at the speed of the orbit's peak (the force
    // to ground of a lightly damped rotor on its bearings goes with the journal orbit)
    let (h, rows) = read(&dir.join("ru/runup_force.csv"));
    let (law_f, rpm_f, tot, brg) =
        (col(&h, "law"), col(&h, "speed_rpm"), col(&h, "total_force_n"), col(&h, "bearing_force_n"));
    let force: Vec<(f64, f64, f64)> =
        rows.iter().filter(|r| r[law_f] == "none").map(|r| (num(&r[rpm_f]), num(&r[tot]), num(&r[brg]))).collect();
    let (at_f, _, _) = force.iter().copied().fold((0.0, 0.0, 0.0), |m, b| if b.1 > m.1 { b } else { m });
    assert!((at_f - peak_rpm).abs() < 40.0, "force peak at {at_f} rpm vs orbit peak at {peak_rpm} rpm");
    assert!(force.iter().all(|f| f.1 > 0.0 && f.2 > 0.0), "positive forces");
    assert!(dir.join("ru/runup_force.png").is_file() && dir.join("ru/runup_waterfall_none.png").is_file());

    host_sim(&["compare", "--laws", "limit", "--duration-s", "1", "--out", &format!("{d}/cmp")]);
    assert!(dir.join("cmp/envelope_limit.png").is_file() && dir.join("cmp/envelope_none.png").is_file());
    let (h, rows) = read(&dir.join("cmp/spectrum.csv"));
    let (law, hz, a) = (col(&h, "law"), col(&h, "frequency_hz"), col(&h, "disc_x_um"));
    let cmp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cmp/compare.json")).unwrap()).unwrap();
    for name in ["none", "limit"] {
        let line: Vec<(f64, f64)> = rows.iter().filter(|r| r[law] == name).map(|r| (num(&r[hz]), num(&r[a]))).collect();
        let (f, peak) = line.iter().copied().fold((0.0, 0.0), |m, b| if b.1 > m.1 { b } else { m });
        // 1000 rpm is 16.67 Hz; the x amplitude of the (near-circular) orbit is its mean radius
        assert!((f - 1000.0 / 60.0).abs() < 1.0, "{name}: spectrum peak at {f} Hz");
        let row = cmp["rows"].as_array().unwrap().iter().find(|r| r["law"] == name).unwrap();
        let mean = row["radius_um"]["mean"].as_f64().unwrap();
        assert!((peak - mean).abs() < 0.05 * mean, "{name}: 1x line {peak} um vs mean radius {mean} um");
    }
    assert!(dir.join("cmp/observer_limit.png").is_file() && !dir.join("cmp/observer_none.png").exists());
}

#[test]
fn fault_campaign_files_match_its_json() {
    let dir = std::env::temp_dir().join(format!("host-sim-fault-files-{}", std::process::id()));
    let d = format!("{}/f", dir.to_str().unwrap());
    host_sim(&["faults", "--classes", "probe-dropout,channel-swap-from-boot", "--out", &d]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("f/faults.json")).unwrap()).unwrap();
    let (h, rows) = read(&dir.join("f/faults.csv"));
    let jrows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), jrows.len());
    for (r, j) in rows.iter().zip(jrows) {
        assert_eq!(r[col(&h, "fault")], j["fault"].as_str().unwrap());
        assert_eq!(r[col(&h, "seen")], j["seen"].as_str().unwrap());
        assert_eq!(num(&r[col(&h, "law_with_fault_periods")]), j["law_with_fault_periods"].as_f64().unwrap());
    }
    let (he, eps) = read(&dir.join("f/episodes.csv"));
    assert_eq!(eps.len(), json["episodes"].as_array().unwrap().len());
    // the dropout's episodes flag the jump; the timeline shows the safe current and Fault while each lasts
    assert!(eps
        .iter()
        .filter(|e| e[col(&he, "fault")] == "probe-dropout")
        .all(|e| e[col(&he, "flags")].contains("probe-jump")));
    let (ht, tl) = read(&dir.join("f/timeline_channel-swap-from-boot.csv"));
    let (mode, flags) = (col(&ht, "mode_code"), col(&ht, "fault_flags"));
    let period_s = json["control_period_s"].as_f64().unwrap();
    let swap_end =
        (json["episodes"].as_array().unwrap().iter().find(|e| e["fault"] == "channel-swap-from-boot").unwrap()["len"])
            .as_u64()
            .unwrap() as usize;
    assert!((swap_end as f64 * period_s) > 0.1);
    // the law never ran while the swap lasted, and the cross-check said why
    assert!(tl[..swap_end].iter().all(|r| num(&r[mode]) != 1.0));
    assert!(tl[..swap_end].iter().any(|r| (num(&r[flags]) as u16) & (1 << 15) != 0));
    assert!(tl[tl.len() - 1][mode] == "1", "running again at the end");
    for class in ["none", "probe-dropout", "channel-swap-from-boot"] {
        assert!(dir.join(format!("f/timeline_{class}.png")).is_file(), "{class}");
    }
}
