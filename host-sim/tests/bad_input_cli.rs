//! Bad command lines: every numeric flag of every command at, just past and far past its bound, non-finite,
//! huge, tiny and not a number; cross-flag limits (step against revolution, step count, window against run);
//! config files that are not regular files or too large; output paths that cannot take the outputs. Negative values
//! both as `--flag=-1` and as `--flag -1`. Each line runs the real binary with a 60 s deadline.
//!
//! Measured: 0 panics (exit 101), 0 runs over 60 s, every refusal on stderr naming its flag (or field) with
//! readable numbers, every accepted line finite JSON.

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rotor::spec::run_limits::*;
use rotor::spec::Bound;

const DEADLINE: Duration = Duration::from_secs(60);

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    elapsed: Duration,
}

fn run(args: &[String]) -> Outcome {
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn host-sim");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let (mut o, mut e) = (String::new(), String::new());
        let _ = out.read_to_string(&mut o);
        let _ = err.read_to_string(&mut e);
        (o, e)
    });
    let code = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s.code();
        }
        if t0.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let (stdout, stderr) = reader.join().unwrap();
    Outcome { code, stdout, stderr, elapsed: t0.elapsed() }
}

/// Bad values of a bound, as the text a user would type.
fn bad_values(b: &Bound, integer: bool) -> Vec<String> {
    let span = b.max - b.min;
    let mut v: Vec<String> = if integer {
        vec![format!("{}", b.max as i64 + 1), "-1".into(), "1.5".into(), "1e3".into()]
    } else {
        vec![
            format!("{:e}", b.max + 1e-6 * span),
            format!("{:e}", b.max * 10.0 + 1.0),
            "nan".into(),
            "inf".into(),
            "-inf".into(),
            "1e300".into(),
            "-1e300".into(),
        ]
    };
    if b.min > 0.0 {
        v.push(if integer { format!("{}", b.min as i64 - 1) } else { format!("{:e}", b.min - 1e-6 * span) });
        if !integer {
            v.push("1e-300".into());
            v.push("0".into());
        }
    } else if !integer {
        v.push("-1e-300".into());
    }
    v.push("abc".into());
    v.push(String::new());
    v.dedup();
    v
}

struct Line {
    args: Vec<String>,
    /// Any of these must appear in the error.
    names: Vec<String>,
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("host-sim-bad-input-{}-{name}", std::process::id()))
}

/// The numeric flags of one command: each bound and whether it is an integer.
type Flags = Vec<(Bound, bool)>;

fn generate() -> Vec<Line> {
    let camp_out = tmp("campbell-out");
    let camp_out = camp_out.to_str().unwrap();
    // (command line that is valid on its own, [(flag bound, integer?)])
    let sil = [(NOISE_UM, false), (PERIOD_US, false), (SETTLE_S, false), (WINDOW_REV, false), (FULL_MODES, true)];
    let table: Vec<(Vec<&str>, Flags)> = vec![
        (vec!["modal", "--rpm", "1000"], vec![(MODAL_RPM, false), (MODES, true), (DAMPER_VISCOSITY_PA_S, false)]),
        (vec!["critical", "--max-rpm", "2000", "--grid-points", "3"], vec![(MAX_RPM_FLAG, false), (GRID_POINTS, true)]),
        (
            vec!["campbell", "--max-rpm", "2000", "--points", "3", "--out", camp_out],
            vec![(MAX_RPM_FLAG, false), (CAMPBELL_POINTS, true), (MODES, true)],
        ),
        (
            vec!["unbalance", "--max-rpm", "2000", "--points", "5"],
            vec![(MAX_RPM_FLAG, false), (UNBALANCE_POINTS, true)],
        ),
        (
            vec!["simulate", "--rpm", "1000", "--duration-s", "0.05"],
            vec![(RUN_RPM, false), (DURATION_S, false), (DT_US, false), (VISCOSITY_PA_S, false)],
        ),
        (vec!["compare", "--duration-s", "0.05"], [vec![(RUN_RPM, false), (DURATION_S, false)], sil.to_vec()].concat()),
        (
            vec!["robustness", "--param", "unbalance", "--duration-s", "0.05"],
            [vec![(RUN_RPM, false), (DURATION_S, false), (ALPHA, false)], sil.to_vec()].concat(),
        ),
        (
            vec!["runup", "--from-rpm", "600", "--to-rpm", "700"],
            [vec![(FROM_RPM, false), (TO_RPM, false), (RATE_RPM_S, false)], sil.to_vec()].concat(),
        ),
        (vec!["faults", "--duration-s", "0.05", "--classes", "none"], vec![(RUN_RPM, false), (DURATION_S, false)]),
        (
            vec!["step", "--duration-s", "0.5", "--at-s", "0.3", "--window-rev", "2"],
            vec![(UNBALANCE_FACTOR, false), (AT_S, false)],
        ),
        (
            vec!["compare", "--duration-s", "0.1", "--window-rev", "1", "--laws", "limit"],
            vec![
                (LIMIT_UM, false),
                (LIMIT_ATTACK_GAIN, false),
                (LIMIT_RELEASE_GAIN, false),
                (LIMIT_BASE_VISCOSITY_PA_S, false),
            ],
        ),
    ];
    let mut lines = Vec::new();
    for (base, flags) in &table {
        for (b, integer) in flags {
            for v in bad_values(b, *integer) {
                // `--flag=value` so that "-1" and "" are values, not options
                let mut args = s(base);
                let pos = args.iter().position(|a| a == b.name);
                if let Some(p) = pos {
                    args.drain(p..p + 2);
                }
                // and a negative value the way a user types it, as a separate word: refused by its range, naming
                // the flag, not taken for an unknown option
                if v.starts_with('-') {
                    let mut spaced = args.clone();
                    spaced.extend([b.name.to_string(), v.clone()]);
                    lines.push(Line { args: spaced, names: vec![b.name.to_string()] });
                }
                args.push(format!("{}={v}", b.name));
                lines.push(Line { args, names: vec![b.name.to_string()] });
            }
        }
    }
    // cross-flag limits
    for (args, names) in [
        (vec!["simulate", "--rpm", "1000", "--duration-s", "1", "--dt-us", "100000"], vec!["--dt-us"]),
        (vec!["simulate", "--rpm", "1000", "--duration-s", "0.1", "--dt-us", "1e-9"], vec!["--dt-us"]),
        (vec!["simulate", "--rpm", "1000", "--duration-s", "3600", "--dt-us", "0.1"], vec!["--duration-s"]),
        (vec!["simulate", "--rpm", "1", "--duration-s", "0.01"], vec!["--duration-s"]),
        (vec!["simulate", "--rpm", "0.001", "--duration-s", "1"], vec!["--rpm"]),
        (vec!["compare", "--period-us", "1e-9"], vec!["--period-us"]),
        (vec!["compare", "--rpm", "20000", "--period-us", "1000"], vec!["--period-us"]),
        (vec!["compare", "--duration-s", "0.05", "--window-rev", "100"], vec!["--window-rev"]),
        (vec!["compare", "--duration-s", "3600", "--settle-s", "100", "--period-us", "10"], vec!["--period-us"]),
        (vec!["compare", "--laws", "nope", "--duration-s", "0.05", "--window-rev", "1"], vec!["--laws"]),
        (vec!["runup", "--from-rpm", "1000", "--to-rpm", "1000"], vec!["--from-rpm"]),
        (vec!["runup", "--from-rpm", "600", "--to-rpm", "100000", "--rate-rpm-s", "0.1"], vec!["--rate-rpm-s"]),
        (vec!["robustness", "--param", "length", "--alpha", ""], vec!["--alpha"]),
        (vec!["robustness", "--param", "bogus"], vec!["--param"]),
        (vec!["faults", "--classes", "bogus"], vec!["--classes"]),
        (vec!["step", "--duration-s", "0.5", "--at-s", "0.5", "--window-rev", "2"], vec!["--at-s"]),
        // no step time fits at all: the window before the step is longer than the run
        (vec!["step", "--rpm", "1", "--duration-s", "1"], vec!["--duration-s"]),
        (vec!["step", "--duration-s", "3", "--at-s", "0.01", "--window-rev", "10"], vec!["--at-s"]),
        (vec!["modal", "--rpm", "1000", "--bogus", "1"], vec!["--bogus"]),
    ] {
        lines.push(Line { args: s(&args), names: s(&names) });
    }
    let many: Vec<String> = (0..21).map(|k| format!("{}", 0.5 + 0.01 * k as f64)).collect();
    lines.push(Line {
        args: s(&["robustness", "--param", "unbalance", "--alpha", &many.join(",")]),
        names: s(&["--alpha"]),
    });
    // config files and output paths
    let big = tmp("big.toml");
    std::fs::write(&big, format!("# {}\n", "x".repeat(2 << 20))).unwrap();
    let bin = tmp("binary.toml");
    std::fs::write(&bin, [0xffu8, 0xfe, 0x00, 0x80]).unwrap();
    let bad_field = tmp("field.toml");
    std::fs::write(&bad_field, "[sfd]\nclearance_m = 1e-300\n").unwrap();
    let a_file = tmp("a-file");
    std::fs::write(&a_file, "x").unwrap();
    let fifo = tmp("fifo.toml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo on a fresh path in the temp directory; failure only drops the FIFO lines
    let have_fifo = unsafe { libc::mkfifo(c.as_ptr(), 0o600) } == 0;
    let mut configs = vec![
        ("/dev/zero".to_string(), "not a regular file"),
        (std::env::temp_dir().to_str().unwrap().to_string(), "not a regular file"),
        (big.to_str().unwrap().to_string(), "limit"),
        (bin.to_str().unwrap().to_string(), "UTF-8"),
        (tmp("missing.toml").to_str().unwrap().to_string(), "cannot read"),
        (bad_field.to_str().unwrap().to_string(), "sfd.clearance_m"),
    ];
    if have_fifo {
        configs.push((fifo.to_str().unwrap().to_string(), "not a regular file"));
    }
    for (path, what) in &configs {
        for base in [
            vec!["modal", "--rpm", "1000"],
            vec!["simulate", "--rpm", "1000", "--duration-s", "0.05"],
            vec!["compare", "--duration-s", "0.05"],
            vec!["critical", "--max-rpm", "2000"],
        ] {
            let mut args = s(&base);
            args.extend([String::from("--config"), path.clone()]);
            lines.push(Line { args, names: s(&[what]) });
        }
    }
    // `--design`: a directory without a design, and a design of another rig, for every command that runs one
    let no_design = tmp("no-design");
    let other_rig = tmp("other-rig-design");
    let soft =
        rotor::spec::RotorSpec::from_toml_overrides(include_str!("../../tests/rigs/soft-bearings.toml")).unwrap();
    let settings = reduced_model::design::DesignSettings::default();
    reduced_model::design::design(&soft, &settings).unwrap().design.write(&soft, &other_rig).unwrap();
    let report_out = tmp("report-out");
    for dir in [&no_design, &other_rig] {
        for base in [
            vec!["compare", "--duration-s", "0.1", "--window-rev", "1"],
            vec!["step", "--duration-s", "2"],
            vec!["runup"],
            vec!["robustness", "--param", "length"],
            vec!["faults", "--duration-s", "0.05"],
            vec!["report", "--out", report_out.to_str().unwrap()],
        ] {
            let mut args = s(&base);
            args.extend([String::from("--design"), dir.to_str().unwrap().to_string()]);
            lines.push(Line { args, names: s(&["--design"]) });
        }
    }
    let under_file = a_file.join("sub");
    for out in [a_file.to_str().unwrap().to_string(), under_file.to_str().unwrap().to_string()] {
        for base in [
            vec!["modal", "--rpm", "1000"],
            vec!["simulate", "--rpm", "1000", "--duration-s", "0.05"],
            vec!["compare", "--duration-s", "0.05"],
            vec!["unbalance", "--max-rpm", "2000", "--points", "3"],
            vec!["campbell", "--max-rpm", "2000", "--points", "3"],
            vec!["faults", "--duration-s", "0.05"],
        ] {
            let mut args = s(&base);
            args.extend([String::from("--out"), out.clone()]);
            lines.push(Line { args, names: s(&["--out"]) });
        }
    }
    lines
}

/// A number printed with 25 or more digits in a row is unreadable (1e300 printed in full).
fn has_runaway_number(msg: &str) -> bool {
    let mut run = 0;
    for c in msg.chars() {
        run = if c.is_ascii_digit() { run + 1 } else { 0 };
        if run >= 25 {
            return true;
        }
    }
    false
}

fn all_finite(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Null => false,
        serde_json::Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
        serde_json::Value::Array(a) => a.iter().all(all_finite),
        serde_json::Value::Object(o) => o.values().all(all_finite),
        _ => true,
    }
}

#[test]
fn bad_command_lines_are_refused_by_name_quickly_and_never_panic() {
    let t0 = Instant::now();
    let lines = generate();
    assert!(lines.len() >= 100, "only {} lines", lines.len());
    let mut failures = Vec::new();
    let mut slowest = (Duration::ZERO, String::new());
    for line in &lines {
        let o = run(&line.args);
        let shown = line.args.join(" ");
        if o.elapsed > slowest.0 {
            slowest = (o.elapsed, shown.clone());
        }
        match o.code {
            None => failures.push(format!("{shown}: killed after {:?}", o.elapsed)),
            Some(101) => failures.push(format!("{shown}: PANIC\n{}", o.stderr)),
            Some(0) => failures.push(format!("{shown}: ACCEPTED\n{}", o.stdout)),
            Some(_) => {
                if !line.names.iter().any(|n| o.stderr.contains(n.as_str())) {
                    failures.push(format!("{shown}: error does not name {:?}: {}", line.names, o.stderr.trim()));
                }
                if has_runaway_number(&o.stderr) {
                    failures.push(format!("{shown}: unreadable number: {}", o.stderr.trim()));
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(tmp("campbell-out"));
    for f in ["big.toml", "binary.toml", "field.toml", "a-file", "fifo.toml"] {
        let _ = std::fs::remove_file(tmp(f));
    }
    println!(
        "{} bad lines, slowest {:?} ({}), total {:.1} s",
        lines.len(),
        slowest.0,
        slowest.1,
        t0.elapsed().as_secs_f64()
    );
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn lines_at_the_bounds_run_and_give_finite_physical_output() {
    let lines: Vec<Vec<&str>> = vec![
        vec!["modal", "--rpm", "0", "--json", "--modes", "1"],
        vec!["modal", "--rpm", "100000", "--json"],
        vec!["modal", "--rpm", "1000", "--json", "--damper-viscosity-pa-s", "1000"],
        vec!["modal", "--rpm", "1000", "--json", "--damper-viscosity-pa-s", "0"],
        vec!["critical", "--max-rpm", "1", "--grid-points", "3", "--json"],
        vec!["unbalance", "--max-rpm", "100000", "--points", "2", "--json"],
        vec!["simulate", "--rpm", "1", "--duration-s", "1", "--json"],
        vec!["simulate", "--rpm", "100000", "--duration-s", "0.001", "--json"],
        vec!["simulate", "--rpm", "1000", "--duration-s", "0.001", "--dt-us", "0.1", "--json"],
        vec!["simulate", "--rpm", "1000", "--duration-s", "0.05", "--dt-us", "7500", "--json"],
        vec!["simulate", "--rpm", "1000", "--duration-s", "0.05", "--viscosity-pa-s", "1000", "--json"],
        vec!["simulate", "--rpm", "1000", "--duration-s", "0.05", "--viscosity-pa-s", "0", "--from-rest", "--json"],
    ];
    let mut failures = Vec::new();
    for args in &lines {
        let o = run(&s(args));
        let shown = args.join(" ");
        if o.code != Some(0) {
            failures.push(format!("{shown}: exit {:?} after {:?}: {}", o.code, o.elapsed, o.stderr.trim()));
            continue;
        }
        match serde_json::from_str::<serde_json::Value>(&o.stdout) {
            Ok(v) if all_finite(&v) => {
                if let Some(r) = v["disc_radius_um"]["max"].as_f64() {
                    // the orbit stays inside a metre and the journal inside its clearance
                    let e = v["damper_eccentricity"]["max"].as_f64().unwrap_or(f64::NAN);
                    if !(r < 1e6 && (0.0..1.0).contains(&e)) {
                        failures.push(format!("{shown}: disc radius {r} um, eccentricity {e}"));
                    }
                }
            }
            _ => failures.push(format!("{shown}: output not finite JSON: {}", o.stdout)),
        }
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}
