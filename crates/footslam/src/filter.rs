//! The particle filter. CONTRACT for other crates (the engine owner may add, not change):
//!
//! ```ignore
//! let mut slam = FootSlam::new(config, start, prior /* Option<Arc<PriorMap>> */);
//! let estimate: Result<Estimate, InputError> = slam.update(&message);
//! let path: Vec<PathPoint> = slam.path();      // non-real-time: best particle's full history
//! let learned: PriorMap = slam.learned_map();  // counts of the best particle
//! ```

use serde::{Deserialize, Serialize};

/// The real-time estimate after one message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub seq: u64,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub level: i32,
    pub heading: f64,
    /// Radius of the circle around (x, y) that holds 95 % of the particle weight, metres.
    pub radius95: f64,
    pub converged: bool,
}

/// One point of the non-real-time path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathPoint {
    pub seq: u64,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub level: i32,
    pub heading: f64,
}

/// Why a message was not fused. Every field problem names the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InputError {
    #[error("field `{field}` is not a finite number")]
    NonFinite { field: &'static str },
    #[error("field `heading` = {value} is outside [-pi, pi]")]
    HeadingOutOfRange { value: f64 },
    #[error("jump of {metres:.1} m in {seconds:.1} s exceeds the limit")]
    Jump { metres: f64, seconds: f64 },
    #[error("seq {seq} is a duplicate")]
    Duplicate { seq: u64 },
    #[error("seq {seq} is out of order (last fused: {last})")]
    OutOfOrder { seq: u64, last: u64 },
    #[error("field `t` = {t} goes backwards (last: {last})")]
    TimeBackwards { t: f64, last: f64 },
}

/// The filter (implementation owned by the engine).
pub struct FootSlam {}
