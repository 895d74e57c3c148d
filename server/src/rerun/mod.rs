//! Rerun recordings (behind the `rerun` cargo feature): what the filter saw, message by message,
//! for the analyst after an incident and the engineer tuning the filter (docs/formats.md, "Rerun").
//!
//! One file per concept:
//! - [`filter`]: one FootSLAM run, message by message: particle cloud, estimate and its 95 % disc,
//!   NavShoe input, learned hexagons of the best particle, scalar plots.
//! - [`levels`]: which floor a height or a prism belongs to (entities are grouped per level).
//! - [`plan`]: the floor plan's walls, doors, stairs and GTPs, static, per level.
//! - [`hexagons`]: prior counters and learned counts as coloured prism centres per level.
//! - [`incident`]: a whole stored incident from the store: every responder's fused track, raw
//!   inputs and events.
//! - [`live`]: the operator's endpoints that stream one responder's filter to a Rerun viewer;
//!   [`stream`]: the connection (gRPC) and the tracker thread's recorder.
//! - [`read`]: reads a recording back with rerun's own decoder (tests, `lantern rerun`).
//! - [`picture`]: a PNG of what a recording holds (no viewer needed).
//! - [`palette`]: the colours.
//!
//! Entity paths and timelines are an interface (docs/formats.md): keep them as named in [`paths`].

pub mod filter;
pub mod hexagons;
pub mod incident;
pub mod levels;
pub mod live;
pub mod palette;
pub mod paths;
pub mod picture;
pub mod plan;
pub mod read;
pub mod stream;

pub use filter::{FilterRecorder, RecorderOptions};
pub use levels::Levels;
pub use read::{EntitySummary, Recording};

/// The application id every Lantern recording carries.
pub const APP_ID: &str = "lantern";

/// A recording stream that writes to `path` (an `.rrd` file), named `name` in the viewer.
pub fn save(path: &std::path::Path, name: &str) -> anyhow::Result<::rerun::RecordingStream> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        anyhow::ensure!(
            dir.is_dir(),
            "folder {} for the recording does not exist",
            dir.display()
        );
    }
    ::rerun::RecordingStreamBuilder::new(APP_ID)
        .recording_name(name)
        .save(path)
        .map_err(|e| anyhow::anyhow!("creating Rerun recording {}: {e}", path.display()))
}
