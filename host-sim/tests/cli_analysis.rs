//! The analysis CLI contract: `modal`, `critical`, `campbell` on the built-in rotor, JSON shape, `--config`
//! overrides, and errors on stderr with a non-zero exit code instead of a panic.

use std::process::Command;

fn host_sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_host-sim")).args(args).output().expect("run host-sim")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = host_sim(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn modal_json_has_twelve_sorted_modes_with_the_contract_fields() {
    let v = json(&["modal", "--rpm", "1000", "--json"]);
    assert_eq!(v["speed_rpm"], 1000.0);
    let modes = v["modes"].as_array().unwrap();
    assert!(modes.len() >= 12);
    let mut last = 0.0;
    for (i, m) in modes.iter().enumerate() {
        assert_eq!(m["index"], i + 1);
        let f = m["freq_hz"].as_f64().unwrap();
        assert!(f >= last);
        last = f;
        assert!(m["damping_ratio"].as_f64().is_some());
        assert!(["forward", "backward", "planar"].contains(&m["whirl"].as_str().unwrap()));
    }
    assert_eq!(modes[0]["whirl"], "backward");
    assert_eq!(modes[1]["whirl"], "forward");
}

#[test]
fn critical_json_and_config_override() {
    let v = json(&["critical", "--max-rpm", "2000", "--json"]);
    let c = v["critical_speeds_rpm"].as_array().unwrap();
    let fwd = c.iter().find(|c| c["whirl"] == "forward").unwrap();
    let rpm = fwd["rpm"].as_f64().unwrap();
    assert!((1250.0..1330.0).contains(&rpm), "{rpm}");
    assert!(fwd["mode"].as_u64().is_some());
    // a stiffer (thicker) mid-shaft raises the first critical speed
    let cfg = std::env::temp_dir().join(format!("host-sim-cli-{}.toml", std::process::id()));
    std::fs::write(&cfg, "[shaft]\nsegments = [{first_element = 1, last_element = 80, diameter_mm = 12.0}]\n").unwrap();
    let v = json(&["critical", "--max-rpm", "3000", "--json", "--config", cfg.to_str().unwrap()]);
    let c = v["critical_speeds_rpm"].as_array().unwrap();
    let stiff = c.iter().find(|c| c["whirl"] == "forward").unwrap()["rpm"].as_f64().unwrap();
    assert!(stiff > rpm * 1.2, "{stiff} vs {rpm}");
}

#[test]
fn campbell_writes_png_and_csv() {
    let dir = std::env::temp_dir().join(format!("host-sim-cli-campbell-{}", std::process::id()));
    let out = host_sim(&["campbell", "--max-rpm", "2000", "--points", "3", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let png = std::fs::read(dir.join("campbell.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let csv = std::fs::read_to_string(dir.join("campbell.csv")).unwrap();
    assert!(csv.starts_with("speed_rpm,mode,freq_hz,damping_ratio,whirl,kappa,curve\n"));
    // 3 speeds x 8 modes, each on a tracked curve
    assert_eq!(csv.lines().count(), 1 + 3 * 8);
    for line in csv.lines().skip(1) {
        let curve: usize = line.split(',').nth(6).and_then(|c| c.parse().ok()).expect("curve number");
        assert!((1..=8).contains(&curve), "{line}");
    }
    let camp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campbell.json")).unwrap()).unwrap();
    let curves = camp["curves"].as_array().unwrap();
    assert_eq!(curves.len(), 8);
    assert_eq!(curves[0]["whirl"], "backward");
    assert_eq!(curves[1]["whirl"], "forward");
    assert_eq!(curves[0]["points"].as_array().unwrap().len(), 3);
    // tables without --json
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("Critical speeds") && stdout.contains("Tracked modes"), "{stdout}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let cfg = std::env::temp_dir().join(format!("host-sim-cli-bad-{}.toml", std::process::id()));
    std::fs::write(&cfg, "[bearings]\nnodes = [6, 40]\n").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["modal", "--rpm=-5"], "rpm"),
        (vec!["modal", "--rpm", "100", "--config", cfg.to_str().unwrap()], "bearings.nodes[1]"),
        (vec!["modal", "--rpm", "100", "--config", "/nonexistent/rotor.toml"], "cannot read"),
        (vec!["critical", "--max-rpm", "0"], "--max-rpm"),
        (vec!["modal", "--rpm", "100", "--damper-viscosity-pa-s=-1"], "viscosity"),
    ];
    for (args, needle) in cases {
        let out = host_sim(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: stderr {err:?} lacks {needle:?}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
}

/// Without `--max-rpm` the unbalance sweep covers the critical speeds near the operating range with margin: the
/// response peak (the first critical, found independently by `critical`) lies inside the sweep, not at its end.
#[test]
fn unbalance_picks_its_range_from_the_critical_speeds() {
    let out = host_sim(&["unbalance", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["response"].as_array().unwrap();
    let rpm = |r: &serde_json::Value| r["rpm"].as_f64().unwrap();
    let amp = |r: &serde_json::Value| r["disc_major_um"].as_f64().unwrap();
    let peak = rows.iter().max_by(|a, b| amp(a).total_cmp(&amp(b))).unwrap();
    let top = rpm(rows.last().unwrap());
    let dir = std::env::temp_dir().join(format!("crit-out-{}", std::process::id()));
    let out = host_sim(&["critical", "--max-rpm", &top.to_string(), "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("critical.csv")).unwrap();
    let first: f64 = csv.lines().nth(1).unwrap().split(',').nth(2).unwrap().parse().unwrap();
    assert!(csv.starts_with("mode,whirl,speed_rpm,"), "{csv}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("critical.json")).unwrap()).unwrap();
    assert!(json.is_object());
    assert!(top >= 1.4 * first, "the sweep ends at {top} rpm, the first critical is at {first} rpm");
    assert!((rpm(peak) - first).abs() < 0.05 * first, "peak at {} rpm vs critical {first} rpm", rpm(peak));
    let _ = std::fs::remove_dir_all(&dir);
}
