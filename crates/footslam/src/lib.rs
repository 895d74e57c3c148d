//! FootSLAM: removes the drift of a foot-mounted inertial navigation unit (the NavShoe) with a
//! Rao-Blackwellized particle filter that learns walkable areas as transition counts on the faces
//! of a grid of hexagonal prisms.
//!
//! Layout, one file per concept:
//! - [`hexgrid`]: the hexagonal-prism grid: point to prism, neighbours, exact segment traversal.
//! - [`message`]: the once-per-second NavShoe message the filter consumes.
//! - [`prior_map`]: prior counters per prism (from a floor plan, a scan or an earlier walk).
//! - [`config`]: the one configuration struct of the filter.
//! - [`filter`]: the particle filter itself and its outputs (real-time estimate, non-real-time path).
//!
//! The crate is pure: no I/O, no async, no clocks. The same seed and the same messages give the
//! same estimates, bit for bit.

pub mod config;
pub mod filter;
pub mod hexgrid;
pub mod message;
pub mod prior_map;

pub use config::{FilterConfig, MapSharing, StartPose};
pub use filter::{Estimate, FootSlam, InputError, PathPoint};
pub use hexgrid::{Crossing, Face, HexGrid, PrismId};
pub use message::{NavShoeMessage, Stairs};
pub use prior_map::PriorMap;
