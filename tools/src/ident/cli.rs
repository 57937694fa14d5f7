//! `cargo run --release -p tools -- ident [--json] [--out DIR] [--no-write]`.

use crate::codegen;
use crate::identify::{identify, IdentConfig};
use crate::plots::write_plots;
use crate::report::{human, Report};
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct IdentArgs {
    /// Print only the JSON report.
    #[arg(long)]
    pub json: bool,
    /// Write the fit, error, histogram, regression and membership PNGs into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Do not rewrite controller-core/src/generated/ts_default.{rs,postcard}.
    #[arg(long)]
    pub no_write: bool,
}

pub fn run(args: &IdentArgs) -> Result<()> {
    let id = identify(&IdentConfig::default())?;
    if !args.no_write {
        for p in codegen::write_all(&id, &codegen::generated_dir())? {
            eprintln!("ident: wrote {}", p.display());
        }
    }
    if let Some(dir) = &args.out {
        for p in write_plots(&id, dir)? {
            eprintln!("ident: wrote {}", p.display());
        }
    }
    if args.json {
        println!("{}", Report::new(&id).to_json());
    } else {
        print!("{}", human(&id));
    }
    Ok(())
}
