//! Synthetic buildings, walks, NavShoe drift models, synthetic scans and accuracy evaluation (pure:
//! no file I/O; everything is produced as values or strings, the `lantern sim` command writes files).
//!
//! Layout:
//! - `building`: the synthetic six-level office (a `floorplan::FloorPlan`);
//! - `generate`: a seeded parametric building generator (shapes, floor heights, halls, atria,
//!   open-plan floors, three kinds of stairs) with its walking graph and walks;
//! - `route`: waypoint routing through a plan's corridors, doors, rooms and stairs;
//! - `walks`: the paper's short and long walks as 10 Hz true poses and GTP visits;
//! - `sensor`: NavShoe output models (`mtw`, `mti600`) giving once-per-second drifting messages;
//! - `drift`: measuring a message stream's drift against the truth (% of distance, deg/min);
//! - `files`: walk files and ground-truth files (JSON Lines) to and from strings;
//! - `scan`: synthetic point clouds of the building (streamed, or in memory as `pointcloud` points),
//!   and their PLY encoding;
//! - `render`: PNG pictures of the levels with the walks, and of drifted paths;
//! - `suite`: the evaluation suite's sets (tuning, test), start errors, right-floor counts and tables;
//! - `evaluate`: accuracy evaluation at GTPs (owned by the engine).

pub mod building;
pub mod drift;
pub mod evaluate;
pub mod files;
pub mod generate;
pub mod render;
pub mod route;
pub mod scan;
pub mod sensor;
pub mod suite;
pub mod walks;
