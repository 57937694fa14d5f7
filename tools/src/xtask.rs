//! `cargo xtask test`: the README's test command and the body of `.ci/run`.
//!
//! It must work on a fresh machine, so it first installs what is missing (rustup target, Debian packages), printing
//! each install, then runs the steps in dependency order and stops at the first failure.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(clap::Args)]
pub struct TestArgs {
    /// Skip the slow end-to-end steps (firmware, PIL, fuzz); unit and integration tests still run.
    #[arg(long)]
    pub quick: bool,
}

/// Repository root (the workspace that holds `tools/`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tools/ has a parent").to_path_buf()
}

/// Run a command, echoing it first; fail with the command line on non-zero exit.
pub fn run(cmd: &mut Command) -> Result<()> {
    eprintln!("xtask: $ {}", show(cmd));
    let status = cmd.status().with_context(|| format!("could not start `{}`", show(cmd)))?;
    if !status.success() {
        bail!("`{}` failed with {status}", show(cmd));
    }
    Ok(())
}

fn show(cmd: &Command) -> String {
    let mut s = cmd.get_program().to_string_lossy().into_owned();
    for a in cmd.get_args() {
        s.push(' ');
        s.push_str(&a.to_string_lossy());
    }
    if let Some(d) = cmd.get_current_dir() {
        s = format!("(cd {} && {s})", d.display());
    }
    s
}

pub const THUMB: &str = "thumbv7em-none-eabihf";

/// Install the Cortex-M4F target if rustup does not have it yet.
pub fn ensure_thumb_target() -> Result<()> {
    let out = Command::new("rustup").args(["target", "list", "--installed"]).output();
    let have = matches!(&out, Ok(o) if String::from_utf8_lossy(&o.stdout).lines().any(|l| l.trim() == THUMB));
    if !have {
        eprintln!("xtask: installing missing rustup target {THUMB}");
        run(Command::new("rustup").args(["target", "add", THUMB]))?;
    }
    Ok(())
}

/// Install a Debian package providing `binary` if it is not on PATH (through sudo when not root).
pub fn ensure_apt(binary: &str, package: &str) -> Result<()> {
    if have_command(binary) {
        return Ok(());
    }
    eprintln!("xtask: `{binary}` not found; installing Debian package {package}");
    let root = Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false);
    let apt = |args: &[&str]| {
        let mut c = if root {
            Command::new("apt-get")
        } else {
            let mut c = Command::new("sudo");
            c.arg("apt-get");
            c
        };
        c.args(args).env("DEBIAN_FRONTEND", "noninteractive");
        c
    };
    run(&mut apt(&["update", "-q"]))?;
    run(&mut apt(&["install", "-y", "-q", "--no-install-recommends", package]))
}

/// Install a cargo tool from crates.io if `binary` is not on PATH.
pub fn ensure_cargo_install(binary: &str, krate: &str) -> Result<()> {
    if have_command(binary) {
        return Ok(());
    }
    eprintln!("xtask: `{binary}` not found; installing it from crates.io (cargo install --locked {krate})");
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    run(c.args(["install", "--locked", krate]))
}

pub fn have_command(binary: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {binary} >/dev/null")])
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(repo_root());
    c
}

#[derive(clap::Args)]
pub struct RegenArgs {
    /// Only check that the committed files equal a fresh design; fail naming the stale ones.
    #[arg(long)]
    pub check: bool,
}

/// `cargo xtask regen`: the one command that rewrites controller-core/src/generated (through reduced-model, which
/// designs the built-in rig: reduced model, TS damper model, fingerprint and summary).
pub fn regen(a: &RegenArgs) -> Result<()> {
    let mut c = cargo();
    c.args(["run", "--release", "-q", "-p", "reduced-model", "--", "regen"]);
    if a.check {
        c.arg("--check");
    }
    run(&mut c)
}

/// Every step of the suite, in dependency order; the first failure stops the run.
pub fn test(args: &TestArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    ensure_thumb_target()?;
    if !args.quick {
        // Processor-in-the-loop tests boot the firmware in QEMU's mps2-an386 (Cortex-M4F).
        ensure_apt("qemu-system-arm", "qemu-system-arm")?;
    }

    step("controller-core for the MCU (thumbv7em-none-eabihf, with and without defmt)");
    run(cargo().args(["build", "-p", "controller-core", "--release", "--target", THUMB]))?;
    run(cargo().args(["build", "-p", "controller-core", "--release", "--target", THUMB, "--features", "defmt"]))?;
    run(cargo().args([
        "build",
        "-p",
        "controller-core",
        "--release",
        "--target",
        THUMB,
        "--features",
        "signed-config",
    ]))?;

    if !args.quick {
        // `size --panic-sites` disassembles the images to prove no panic is reachable from the control interrupt.
        ensure_apt("llvm-objdump", "llvm")?;
        // the NUCLEO's linker (firmware/boards/nucleo-f446/.cargo/config.toml)
        ensure_cargo_install("flip-link", "flip-link")?;
        step("firmware: the panic-never link check (QEMU board), host tests of the drivers, rustfmt and clippy");
        let fw = || pil::qemu::firmware_cargo(&repo_root());
        let board = |b| pil::qemu::board_cargo(&repo_root(), b);
        run(board("qemu-an386").args(["build", "--release", "-p", "qemu-an386", "--features", "panic-never"]))?;
        run(fw().args(["test", "-p", "mrsfd-drivers", "--target", "x86_64-unknown-linux-gnu"]))?;
        run(fw().args(["fmt", "--all", "--check"]))?;
        run(fw().args(["clippy", "--release", "--all-targets", "--", "-D", "warnings"]))?;
        step("firmware: both boards as shipped, size against the budgets, panic reachability from the control entry");
        crate::size::size(&crate::size::SizeArgs { json: false, no_build: false, panic_sites: true })?;
    }

    step("lints: rustfmt and clippy on every host crate, warnings are errors");
    run(cargo().args(["fmt", "--all", "--check"]))?;
    run(cargo().args(["clippy", "--workspace", "--all-targets", "--release", "--", "-D", "warnings"]))?;

    step("host test suite (release: the simulation tests integrate seconds of rotor motion)");
    run(cargo().args(["test", "--workspace", "--release"]))?;

    if !args.quick {
        step("bounded fuzzing of every decoder and of the whole controller");
        crate::fuzz::fuzz(&crate::fuzz::FuzzArgs { seconds: FUZZ_SECONDS_IN_SUITE, targets: Vec::new() })?;
    }
    eprintln!("xtask: all test steps passed in {:.0} s", t0.elapsed().as_secs_f64());
    Ok(())
}

/// Seconds per fuzz target inside the test suite; long campaigns use `cargo xtask fuzz --seconds N`.
const FUZZ_SECONDS_IN_SUITE: u64 = 5;

fn step(what: &str) {
    eprintln!("\nxtask: ==== {what}");
}
