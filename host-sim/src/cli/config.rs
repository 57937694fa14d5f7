//! `host-sim config --print [--config F]`: the merged rig (the built-in rig with F's overrides), as a complete
//! rig file. Loading what it prints gives the identical rig, so the output is a record of exactly what ran.

use std::path::PathBuf;

use super::load_spec;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Partial TOML overriding any subset of the built-in rig (rotor/rotor-default.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Print the merged rig as TOML (the only action; kept explicit so that later actions cannot change what a
    /// bare `config` does).
    #[arg(long, required = true)]
    pub print: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let spec = load_spec(&a.config)?;
    print!("{}", spec.to_toml());
    Ok(())
}
