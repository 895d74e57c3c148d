//! The `lantern` command: the operations-centre server (`lantern serve`, the `lantern-server`
//! library) and the offline tools around it. A package of its own so that the service carries
//! none of the tools' dependencies (the simulator, NavShoe, the field unit, an HTTP client).
//!
//! Layout, one subcommand per file under `cli/` (the subcommands and flags: README):
//! - `cli/mod.rs`: the command line and its dispatch.
//! - `cli/serve.rs`: `lantern serve`, the service from `lantern_server::run`.
//! - `cli/demo.rs`: `lantern demo`, the server with the simulated office and simulated units.
//! - `cli/sim.rs`: `lantern sim`, the simulator's buildings, walks, drift, pictures and scans.
//! - `cli/track.rs`: `lantern track`, FootSLAM over a walk file; `cli/recording.rs` and
//!   `cli/truth.rs`: its Rerun recording (cargo feature `rerun`) and the simulated truth in it.
//! - `cli/eval.rs`: `lantern eval`, the paper's tables; `cli/eval/scan_prior.rs`: the scan-prior
//!   column; `cli/eval/suite.rs`: `--suite`, the generated buildings.
//! - `cli/prior.rs`: `lantern prior build|render`.
//! - `cli/reconstruct.rs`: `lantern reconstruct`, point cloud -> floor plan.
//! - `cli/stereo.rs`: `lantern stereo`, stereo pairs -> point cloud.
//! - `cli/navshoe.rs`: `lantern navshoe`, raw IMU -> NavShoe messages, to a file or a server.
//! - `cli/export.rs`: `lantern export`, a stored incident as GeoJSON, CSV, CoT or Rerun.
//! - `cli/rerun.rs`: `lantern rerun summary|picture` (cargo feature `rerun`).
//! - `cli/bench.rs`: `lantern bench load`; `cli/sharing.rs`: `lantern bench sharing`.
//!
//! Integration tests in `tests/` run the built binary: the server's API (`server.rs`), its
//! defences and bad input (`hardening.rs`), one field rule at the door and in the engine
//! (`message_rules.rs`), `lantern eval` (`eval.rs`), Rerun recordings (`rerun.rs`) and two
//! servers sharing a PostgreSQL database (`cluster.rs`).

mod cli;

use clap::Parser;

fn main() -> anyhow::Result<()> {
    cli::Cli::parse().run()
}
