//! `cargo xtask test`: the README's test command and the body of `.ci/run`.
//!
//! It must work on a fresh machine, so it first installs what is missing (rustup target, Debian packages), printing
//! each install, then runs the steps in dependency order and stops at the first failure.

use anyhow::Result;
use std::process::Command;

use crate::shell::{ensure_apt, ensure_cargo_install, ensure_thumb_target, repo_root, run, THUMB};

#[derive(clap::Args)]
pub struct TestArgs {
    /// Skip the slow end-to-end steps (firmware, PIL, fuzz); unit and integration tests still run.
    #[arg(long)]
    pub quick: bool,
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
