//! FootSLAM: removes the drift of a foot-mounted inertial navigation unit (the NavShoe) with a
//! Rao-Blackwellized particle filter that learns walkable areas as transition counts on the faces
//! of a grid of hexagonal prisms.
//!
//! Layout, one file per concept:
//! - [`hexgrid`]: the hexagonal-prism grid: point to prism, neighbours, exact segment traversal.
//! - [`message`]: the once-per-second NavShoe message the filter consumes.
//! - [`levels`]: the building's levels (elevations, heights): which floor a height is on.
//! - [`prior_map`]: prior counters per prism (from a floor plan, a scan or an earlier walk).
//! - [`config`]: the one configuration struct of the filter.
//! - [`adaptive`]: how many particles the cloud needs (KLD-sampling on prisms and headings).
//! - [`profile`]: per sensor grade and prior kind, the parameters of the paper's Table 4.
//! - [`filter`]: the particle filter itself and its outputs (real-time estimate, non-real-time path).
//! - [`particle`]: one particle: motion model (odometry errors) and map weighting of its crossings.
//! - [`path`]: the non-real-time path rebuilt between the poses each particle keeps.
//! - [`transition`]: the Dirichlet weight of one crossing, with prior pseudo-counts.
//! - [`counts`]: a particle's transition counts, a persistent copy-on-write trie of tiles.
//! - [`merged_ground`]: the ground the cloud left long ago, merged into one map all particles share
//!   (what bounds a filter's memory).
//! - [`ancestry`]: each particle's kept poses as an ancestry tree (shared past stored once).
//! - [`modes`]: the separate places a cloud's weight gathers in (the estimate reports the heaviest).
//! - [`estimate`]: weighted mean, circular heading and the 95 % radius of the cloud.
//! - [`floors`]: which floors share learned counts (per hexagon, from the prior's walls).
//! - [`vertical`]: the vertical model: each particle's level, heights snapped to floors.
//! - [`bounds`]: what a gap, a jump or a climb may cost one update.
//! - [`validate`]: checks on incoming messages (bad input never panics).
//! - [`synthetic`]: a small drifting walk for this crate's own tests and benchmarks.
//!
//! The crate is pure: no I/O, no async, no clocks. The same seed and the same messages give the
//! same estimates, bit for bit.

mod adaptive;
mod ancestry;
mod bounds;
mod config;
mod counts;
mod estimate;
mod filter;
mod floors;
mod hexgrid;
mod levels;
mod merged_ground;
mod message;
mod modes;
mod particle;
mod path;
mod prior_map;
mod profile;
#[cfg(any(test, feature = "bench"))]
pub mod synthetic;
mod transition;
pub mod validate;
mod vertical;

pub use bounds::MAX_BLUR_METRES;
pub use config::{FilterConfig, ParticleCount, StartPose};
pub use counts::NodeCounts;
#[cfg(feature = "bench")]
pub use filter::MapCopy;
pub use filter::{Estimate, FilterMemory, FilterStats, FootSlam, InputError, ParticleView, PathPoint};
pub use hexgrid::{Crossing, Face, HexGrid, PrismId};
pub use levels::{Level, Levels, LevelsError, walking_layer};
pub use merged_ground::MergeStats;
pub use message::{NavShoeMessage, Stairs};
pub use prior_map::{PriorMap, PrismMap};
pub use profile::{FilterFile, Profile};
