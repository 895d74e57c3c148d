//! The engine's measurements on the simulator's buildings: the walks the benchmarks run (the
//! engine's synthetic corridor, the simulator's office with and without its plan prior, the open
//! hall), a clock for one core's work, and two ways of timing two filters on the same messages.
//!
//! A package of its own because the simulator and the prior builder depend on the engine: as
//! dev-dependencies of `footslam` they made the engine's manifest name what is built on it. The
//! engine's own benchmark (`filter_update`) and tests stay in `crates/footslam`.
//!
//! Layout:
//! - [`walks`]: the walks by name, with their configuration, start and prior.
//! - [`timing`]: thread CPU time, shared maps against deep copies, two filters in turns.
//! - [`open_hall`]: a building with an open entrance hall, its walk and its errors.

pub mod open_hall;
pub mod timing;
pub mod walks;
