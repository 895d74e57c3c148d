//! Subcommands of `lantern`, one file each.

use clap::{Parser, Subcommand};

mod bench;
mod demo;
mod eval;
mod export;
mod navshoe;
mod prior;
mod reconstruct;
mod recording;
#[cfg(feature = "rerun")]
mod rerun;
mod serve;
mod sharing;
mod sim;
mod soak;
mod stereo;
mod track;
#[cfg(feature = "rerun")]
mod truth;

#[derive(Parser)]
#[command(
    name = "lantern",
    version,
    about = "Lantern: first-responder localization with FootSLAM"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the operations-centre server.
    Serve(serve::Args),
    /// Start the demo: server, viewer and simulated responders on the embedded SQLite default.
    Demo(demo::Args),
    /// Export a stored incident (GeoJSON, CSV, Rerun).
    Export(export::Args),
    /// Write the simulated building, walks and scans to files.
    #[command(subcommand)]
    Sim(sim::Command),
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
    /// Read Rerun recordings back: a summary of their entities, a picture of a level.
    #[cfg(feature = "rerun")]
    #[command(subcommand)]
    Rerun(rerun::Command),
    /// Rectified stereo pairs -> point cloud (one pair, or a posed sequence fused into one cloud).
    Stereo(stereo::Args),
    /// Benchmarks of the running server (`lantern bench load`).
    #[command(subcommand)]
    Bench(bench::Command),
}

impl Cli {
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Serve(args) => serve::run(args),
            Command::Demo(args) => demo::run(args),
            Command::Export(args) => export::run(args),
            Command::Sim(cmd) => sim::run(cmd),
            Command::Track(args) => track::run(args),
            Command::Eval(args) => eval::run(args),
            Command::Prior(cmd) => prior::run(cmd),
            Command::Reconstruct(args) => reconstruct::run(args),
            Command::Navshoe(args) => navshoe::run(args),
            #[cfg(feature = "rerun")]
            Command::Rerun(cmd) => rerun::run(cmd),
            Command::Stereo(args) => stereo::run(args),
            Command::Bench(cmd) => bench::run(cmd),
        }
    }
}
