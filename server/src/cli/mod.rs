//! Subcommands of `lantern`, one file each.

use clap::{Parser, Subcommand};

mod eval;
mod navshoe;
mod prior;
mod reconstruct;
mod serve;
mod track;

#[derive(Parser)]
#[command(name = "lantern", version, about = "Lantern: first-responder localization with FootSLAM")]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the operations-centre server.
    Serve(serve::Args),
    /// FootSLAM over a recorded walk file.
    Track(track::Args),
    /// The paper's accuracy tables on the simulated building.
    Eval(eval::Args),
    /// Build and render prior maps.
    #[command(subcommand)]
    Prior(prior::Command),
    /// Point cloud -> floor plan.
    Reconstruct(reconstruct::Args),
    /// Raw IMU samples -> NavShoe messages.
    Navshoe(navshoe::Args),
}

impl Cli {
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Serve(args) => serve::run(args),
            Command::Track(args) => track::run(args),
            Command::Eval(args) => eval::run(args),
            Command::Prior(cmd) => prior::run(cmd),
            Command::Reconstruct(args) => reconstruct::run(args),
            Command::Navshoe(args) => navshoe::run(args),
        }
    }
}
