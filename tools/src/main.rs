//! The `lantern` command: the operations-centre server and the offline tools around it.
//! One subcommand per file under `cli/`.

mod cli;

use clap::Parser;

fn main() -> anyhow::Result<()> {
    cli::Cli::parse().run()
}
