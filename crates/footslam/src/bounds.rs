//! Bounded cost per message: what a gap, a jump or a climb may cost one update.
//!
//! The work of one update is the particles' traversals (a crossing per face passed) and the map
//! tiles they write. Both grow with how far a particle moves, so a message after a gap of
//! `t + 1e10 s`, a jump or a huge height change must not move particles far through the grid:
//! - the position noise a gap adds grows with the square root of its length (as if walking on),
//!   but never beyond [`MAX_BLUR_METRES`]: past that the cloud is widened once around the last fix,
//!   by about a room, whatever the gap;
//! - the heading noise stops at [`MAX_HEADING_SIGMA`]: beyond half a turn the heading is unknown
//!   either way;
//! - a particle whose move is longer than [`MAX_TRAVERSED_METRES`] is not traced prism by prism: it
//!   is put in the prism of its new position, no crossing counted and its weight unchanged (no map
//!   can say anything of a way no one saw). A message may move the unit at most
//!   [`crate::validate::MAX_SPEED`] times its time step, and the time step counted for that is at
//!   most [`crate::validate::MAX_JUMP_SECONDS`], so positions stay within the grid's range.
//!
//! So one update traces at most about `MAX_TRAVERSED_METRES / (0.75 x hexagon radius)` faces per
//! particle, and the map grows by at most that many tiles per particle.

/// Largest position noise (one sigma, each horizontal axis) one step may add, metres.
pub const MAX_BLUR_METRES: f64 = 3.0;

/// Largest heading-offset noise (one sigma) one step may add, radians.
pub const MAX_HEADING_SIGMA: f64 = std::f64::consts::PI;

/// A particle moved further than this in one update is relocated, not traced, metres: 10 m/s for
/// a second, and the noise of a long gap at more than five sigma.
pub const MAX_TRAVERSED_METRES: f64 = 25.0;
