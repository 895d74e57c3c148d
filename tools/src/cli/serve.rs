//! `lantern serve`: the operations-centre server.

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// TOML configuration (`config/server.toml`); `LANTERN_*` variables override it.
    #[arg(long, short)]
    config: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let config = lantern_server::Config::load(args.config.as_deref())?;
    lantern_server::run(config)
}
