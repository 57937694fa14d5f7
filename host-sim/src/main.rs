//! `host-sim`: command-line front end of the full FE rotor plant (linear analyses and simulations).
//!
//! Every sub-command lives in its own file under `cli/`; see `cli/mod.rs` for how to add one. Errors are printed
//! to stderr with a non-zero exit code; nothing panics on bad input.

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::dispatch(args.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
