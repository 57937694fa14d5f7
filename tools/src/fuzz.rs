//! `cargo xtask fuzz --seconds N`: every cargo-fuzz target of `controller-core/fuzz` for N seconds each, then a
//! table of execution counts.
//!
//! Installs what is missing first (the nightly toolchain, `cargo-fuzz`) and says so. Targets are built once, without
//! a sanitizer: the core is `#![deny(unsafe_code)]`, so AddressSanitizer has nothing to find that the bounds checks
//! do not already catch, and it costs an order of magnitude in executions; overflow checks and debug assertions stay
//! on (cargo-fuzz's default). Each run reads the committed seed corpus (`controller-core/fuzz/corpus/<target>`) and
//! writes what it discovers into a scratch corpus under the fuzz project's ignored `target/` directory, so the
//! committed corpus stays small. A crash fails the command and leaves the input in `controller-core/fuzz/artifacts`.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::shell::{have_command, repo_root, run};

#[derive(clap::Args)]
pub struct FuzzArgs {
    /// Seconds of fuzzing per target.
    #[arg(long, default_value_t = 10, allow_hyphen_values = true)]
    pub seconds: u64,
    /// Only these targets (comma separated); default: all of `cargo fuzz list`.
    #[arg(long, value_delimiter = ',')]
    pub targets: Vec<String>,
}

/// One target's outcome.
struct Outcome {
    target: String,
    executions: u64,
    seconds: f64,
    corpus_units: usize,
}

fn fuzz_dir() -> PathBuf {
    repo_root().join("controller-core").join("fuzz")
}

fn nightly_cargo(dir: &Path) -> Command {
    let mut c = Command::new("cargo");
    c.arg("+nightly").current_dir(dir);
    // the root workspace's CARGO_TARGET_DIR (if any) would mix instrumented and plain builds
    c.env_remove("CARGO_TARGET_DIR");
    c
}

fn ensure_prerequisites() -> Result<()> {
    let out = Command::new("rustup").args(["toolchain", "list"]).output().context("rustup not found")?;
    if !String::from_utf8_lossy(&out.stdout).lines().any(|l| l.starts_with("nightly")) {
        eprintln!("xtask: the nightly toolchain is missing (cargo-fuzz needs it); installing it");
        run(Command::new("rustup").args(["toolchain", "install", "nightly", "--profile", "minimal"]))?;
    }
    if !have_command("cargo-fuzz") {
        eprintln!("xtask: cargo-fuzz not found; installing it with `cargo install cargo-fuzz`");
        run(Command::new("cargo").args(["install", "cargo-fuzz"]))?;
    }
    Ok(())
}

/// Executions reported by libFuzzer's final statistics (`-print_final_stats=1`), else its `Done N runs` line.
fn executions(log: &str) -> Option<u64> {
    let stat = log.lines().find_map(|l| l.trim().strip_prefix("stat::number_of_executed_units:"));
    let done = || log.lines().find_map(|l| l.strip_prefix("Done ")?.split_whitespace().next());
    stat.or_else(done)?.trim().parse().ok()
}

fn count_files(dir: &Path) -> usize {
    std::fs::read_dir(dir).map(|d| d.filter_map(|e| e.ok()).filter(|e| e.path().is_file()).count()).unwrap_or(0)
}

fn fuzz_one(dir: &Path, target: &str, seconds: u64) -> Result<Outcome> {
    let scratch = dir.join("target").join("corpus").join(target);
    let seeds = dir.join("corpus").join(target);
    std::fs::create_dir_all(&scratch).with_context(|| format!("create {}", scratch.display()))?;
    std::fs::create_dir_all(&seeds).with_context(|| format!("create {}", seeds.display()))?;
    let mut cmd = nightly_cargo(dir);
    cmd.args(["fuzz", "run", "-O", "-s", "none", target]).arg(&scratch).arg(&seeds).args([
        "--",
        &format!("-max_total_time={seconds}"),
        "-print_final_stats=1",
        "-timeout=10",
    ]);
    eprintln!("xtask: $ (cd {} && cargo +nightly fuzz run -O -s none {target} {} {} -- -max_total_time={seconds} -print_final_stats=1 -timeout=10)", dir.display(), scratch.display(), seeds.display());
    let start = std::time::Instant::now();
    let out = cmd.output().with_context(|| format!("could not start cargo fuzz for {target}"))?;
    let seconds_run = start.elapsed().as_secs_f64();
    let log = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if !out.status.success() {
        let tail: Vec<&str> = log.lines().rev().take(40).collect();
        for l in tail.iter().rev() {
            eprintln!("{l}");
        }
        bail!(
            "fuzz target `{target}` failed ({}); the input is in {}",
            out.status,
            dir.join("artifacts").join(target).display()
        );
    }
    let executions = executions(&log).with_context(|| format!("no execution count in the output of `{target}`"))?;
    Ok(Outcome {
        target: target.to_string(),
        executions,
        seconds: seconds_run,
        corpus_units: count_files(&scratch) + count_files(&seeds),
    })
}

pub fn fuzz(args: &FuzzArgs) -> Result<()> {
    ensure_prerequisites()?;
    let dir = fuzz_dir();
    let listed = nightly_cargo(&dir).args(["fuzz", "list"]).output().context("cargo fuzz list")?;
    if !listed.status.success() {
        bail!("`cargo +nightly fuzz list` failed: {}", String::from_utf8_lossy(&listed.stderr));
    }
    let all: Vec<String> = String::from_utf8_lossy(&listed.stdout).split_whitespace().map(str::to_string).collect();
    let targets: Vec<String> = if args.targets.is_empty() { all.clone() } else { args.targets.clone() };
    if let Some(unknown) = targets.iter().find(|t| !all.contains(t)) {
        bail!("unknown fuzz target `{unknown}`; the targets are: {}", all.join(", "));
    }
    let build_start = std::time::Instant::now();
    run(nightly_cargo(&dir).args(["fuzz", "build", "-O", "-s", "none"]))?;
    let build_s = build_start.elapsed().as_secs_f64();
    let mut outcomes = Vec::new();
    for t in &targets {
        outcomes.push(fuzz_one(&dir, t, args.seconds)?);
    }
    println!("{:<16} {:>14} {:>9} {:>10} {:>8}", "target", "executions", "seconds", "exec/s", "corpus");
    for o in &outcomes {
        println!(
            "{:<16} {:>14} {:>9.1} {:>10.0} {:>8}",
            o.target,
            o.executions,
            o.seconds,
            o.executions as f64 / o.seconds.max(1e-9),
            o.corpus_units
        );
    }
    let total: u64 = outcomes.iter().map(|o| o.executions).sum();
    let wall: f64 = outcomes.iter().map(|o| o.seconds).sum();
    println!("{:<16} {:>14} {:>9.1}   (build {build_s:.1} s), no crash, no assertion failure", "total", total, wall);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::executions;

    #[test]
    fn reads_the_final_stats_or_the_done_line() {
        let stats = "#1024\tDONE   cov: 3\nDone 1024 runs in 2 second(s)\nstat::number_of_executed_units: 1031\n";
        assert_eq!(executions(stats), Some(1031));
        assert_eq!(executions("INFO: x\nDone 77 runs in 1 second(s)\n"), Some(77));
        assert_eq!(executions("crashed\n"), None);
    }
}
