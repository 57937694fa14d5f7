//! Tidy CSV: the time series of `simulate` and of the SIL traces share the column names and units (`time_s`,
//! `speed_rpm`, `disc_x_um`, ...), carry the law as a column, and the values agree with each other (radius from
//! x and y); the unbalance CSV is long format with the location as a column.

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
