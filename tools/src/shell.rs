//! What every task shells out with: the repository root, running a command (echoed first), and installing what a
//! fresh machine lacks. It imports nothing of the tasks, which all import it.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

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
