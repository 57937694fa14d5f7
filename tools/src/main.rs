//! `tools`: the project's task runner (`cargo xtask ...`, alias in `.cargo/config.toml`).
//!
//! Sub-commands are thin: each lives in its own module and shells out to cargo / qemu with the exact command it
//! prints first, so a user can rerun any step by hand.

mod fuzz;
mod shell;
mod size;
mod xtask;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "tools", about = "MRSFD rotor-control project: task runner and identification tools")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the whole test suite (installs missing prerequisites first and says what it installs).
    Test(xtask::TestArgs),
    /// Flash and static RAM of the release firmware of each board, checked against the budgets.
    Size(size::SizeArgs),
    /// Run every cargo-fuzz target of controller-core for N seconds each and print the execution counts.
    Fuzz(fuzz::FuzzArgs),
    /// Fuzzy identification of the damper (FCM + ANFIS); files only under `--out`.
    Ident(ident::cli::IdentArgs),
    /// Regenerate the built-in design (controller-core/src/generated) from the built-in rig; `--check` compares.
    Regen(xtask::RegenArgs),
    /// Processor-in-the-loop: one law of the compare study with the controller in the QEMU firmware.
    Pil(pil::PilArgs),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().cmd {
        Cmd::Test(a) => xtask::test(&a),
        Cmd::Size(a) => size::size(&a),
        Cmd::Fuzz(a) => fuzz::fuzz(&a),
        Cmd::Ident(a) => ident::cli::run(&a),
        Cmd::Pil(a) => pil::pil(&a),
        Cmd::Regen(a) => xtask::regen(&a),
    }
}
