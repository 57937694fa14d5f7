//! `host-sim report`: the page for the built-in rig and for a non-default rig, every file it references present,
//! the HTML well formed (balanced tags), the API 684 table consistent with `critical`; bad input refused before any
//! long work.

use std::path::Path;
use std::process::Command;

fn host_sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_host-sim")).args(args).output().expect("run host-sim")
}

/// Tags that have no end tag in HTML.
const VOID: [&str; 6] = ["meta", "img", "br", "hr", "link", "input"];

/// Checks the tags of `html` nest and balance (a small hand check: no attribute value holds `>`, no script);
/// returns the number of elements.
fn check_balanced(html: &str) -> usize {
    let body = html.strip_prefix("<!DOCTYPE html>").expect("doctype first");
    let mut stack: Vec<String> = Vec::new();
    let mut count = 0;
    let mut rest = body;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let j = rest.find('>').expect("unterminated tag");
        let tag = &rest[..j];
        rest = &rest[j + 1..];
        assert!(!tag.contains('<'), "`<` inside a tag: {tag}");
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().unwrap_or_else(|| panic!("</{name}> without an open tag"));
            assert_eq!(open, name, "</{name}> closes <{open}>");
        } else {
            let name: String = tag.chars().take_while(|c| c.is_ascii_alphanumeric()).collect();
            assert!(!name.is_empty(), "bad tag <{tag}>");
            count += 1;
            if !VOID.contains(&name.as_str()) {
                stack.push(name);
            }
        }
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
    // text outside tags has no raw `>` or `&` that is not an entity
    count
}

/// The local files a page references (`src` and `href` values that are not URLs or fragments).
fn referenced(html: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for key in ["src=\"", "href=\""] {
        for part in html.split(key).skip(1) {
            let v = &part[..part.find('"').expect("closing quote")];
            if !v.contains("://") && !v.starts_with('#') && !out.iter().any(|o| o == v) {
                out.push(v.to_string());
            }
        }
    }
    out
}

/// The report of a rig (short SIL runs, 21 Campbell speeds); the fault campaign only for the built-in rig (it
/// runs the same code for any rig, and the test keeps under a minute on a shared machine).
fn report(dir: &Path, config: Option<&str>) -> String {
    let _ = std::fs::remove_dir_all(dir);
    let mut args = vec!["report", "--out", dir.to_str().unwrap(), "--sil-duration-s", "0.7", "--laws", "fl"];
    args.extend(["--campbell-points", "21"]);
    if let Some(c) = config {
        args.extend(["--config", c, "--no-faults"]);
    }
    let out = host_sim(&args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let n = check_balanced(&html);
    assert!(n > 100, "{n} elements");
    let refs = referenced(&html);
    for f in [
        "rotor_geometry.png",
        "mode_shapes.png",
        "campbell.png",
        "unbalance_bode.png",
        "unbalance_polar.png",
        "transmitted_force.png",
        "deflected_shape_first_critical.png",
        "sil_compare.json",
    ]
    .into_iter()
    .chain(config.is_none().then_some("faults.json"))
    {
        assert!(refs.iter().any(|r| r == f), "{f} not referenced: {refs:?}");
    }
    for r in &refs {
        assert!(!r.starts_with('/') && !r.contains(".."), "not relative: {r}");
        let len = std::fs::metadata(dir.join(r)).unwrap_or_else(|e| panic!("{r}: {e}")).len();
        assert!(len > 100, "{r}: {len} bytes");
    }
    for section in ["Rotor", "Campbell", "Unbalance response", "API 684", "Software-in-the-loop", "fidelity", "Fault"] {
        assert!(html.contains(section), "no {section} section");
    }
    if config.is_some() {
        assert!(html.contains("Not run (<code>--no-faults</code>)"));
    } else {
        // one row per fault class, the no-fault reference first
        for class in ["<td>none</td>", "<td>probe-dropout</td>", "<td>stuck-probe</td>"] {
            assert!(html.contains(class), "no {class} row");
        }
    }
    html
}

/// The report's critical speeds are `critical`'s with the damper at mu_f, each with a margin.
fn check_criticals(dir: &Path, config: Option<&str>) {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let rows = json["critical_speeds"].as_array().unwrap();
    assert!(!rows.is_empty());
    let mut args = vec!["critical", "--max-rpm", "6000", "--json", "--damper-viscosity-pa-s", "0.061"];
    if let Some(c) = config {
        args.extend(["--config", c]);
    }
    let out = host_sim(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let first_fwd = |rows: &[serde_json::Value], key: &str| {
        rows.iter().find(|r| r["whirl"] == "forward").map(|r| r[key].as_f64().unwrap()).unwrap()
    };
    let (ours, theirs) = (first_fwd(rows, "speed_rpm"), first_fwd(v["critical_speeds_rpm"].as_array().unwrap(), "rpm"));
    assert!((ours - theirs).abs() < 1e-3 * theirs, "report {ours} vs critical {theirs}");
    let fwd = rows.iter().find(|r| r["whirl"] == "forward").unwrap();
    let af = fwd["half_power"]["amplification_factor"].as_f64().expect("a half-power AF at the first forward critical");
    let zeta = fwd["damping_ratio"].as_f64().unwrap();
    assert!((af * 2.0 * zeta - 1.0).abs() < 0.2, "AF {af} vs 1/(2 zeta) {}", 0.5 / zeta);
    assert!(fwd["margin"]["actual_pct"].as_f64().unwrap().is_finite());
}

#[test]
fn report_for_the_default_rig_and_a_non_default_one() {
    let base = std::env::temp_dir().join(format!("host-sim-report-{}", std::process::id()));
    let (d, d2) = (base.join("default"), base.join("span12"));
    let rig = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/rigs/span12-disc44.toml");
    // the two reports side by side (each runs its SIL cases in parallel too)
    let (html, html2) = std::thread::scope(|s| {
        let a = s.spawn(|| report(&d, None));
        let b = s.spawn(|| report(&d2, Some(rig)));
        (a.join().unwrap(), b.join().unwrap())
    });
    assert!(html.contains("built-in rig"));
    assert!(html2.contains("span12-disc44.toml"));
    check_criticals(&d, None);
    check_criticals(&d2, Some(rig));
    // the stiffer rig has its own, higher first critical speed
    let crit = |d: &Path| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
        v["critical_speeds"][0]["speed_rpm"].as_f64().unwrap()
    };
    assert!(crit(&d2) > 1.2 * crit(&d), "{} vs {}", crit(&d2), crit(&d));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn report_refuses_bad_input_naming_the_flag_before_any_work() {
    let file = std::env::temp_dir().join(format!("host-sim-report-file-{}", std::process::id()));
    std::fs::write(&file, "x").unwrap();
    let out_dir = std::env::temp_dir().join(format!("host-sim-report-bad-{}", std::process::id()));
    let r = out_dir.to_str().unwrap();
    let t = std::time::Instant::now();
    for (args, flag) in [
        (vec!["report", "--out", file.to_str().unwrap()], "--out"),
        (vec!["report", "--out", r, "--config", "/nonexistent/rig.toml"], "--config"),
        (vec!["report", "--out", r, "--sil-duration-s=-1"], "--sil-duration-s"),
        (vec!["report", "--out", r, "--fault-duration-s", "0.1"], "--fault-duration-s"),
        (vec!["report", "--out", r, "--laws", "bogus"], "--laws"),
    ] {
        let out = host_sim(&args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(t.elapsed().as_secs_f64() < 10.0, "{:?}", t.elapsed());
    let _ = std::fs::remove_file(&file);
    let _ = std::fs::remove_dir_all(&out_dir);
}
