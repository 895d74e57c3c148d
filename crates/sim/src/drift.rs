//! How far a message stream drifts from the truth: the figures `docs/simulator.md` reports.
//!
//! The messages are mapped back into the building frame through the known start pose (the same
//! transform `lantern track --start` applies) and compared with the true pose at the same time.

use crate::sensor::wrap;
use crate::walks::TrueWalk;
use footslam::NavShoeMessage;
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Drift {
    /// True horizontal distance walked, metres, and duration, minutes.
    pub distance_m: f64,
    pub minutes: f64,
    /// Horizontal position error at the last message, metres, and as % of the distance.
    pub final_error_m: f64,
    pub final_error_pct: f64,
    /// Largest horizontal error over the walk, metres.
    pub max_error_m: f64,
    /// Heading error at the last message, degrees, and its mean rate, degrees per minute.
    pub final_heading_deg: f64,
    pub heading_deg_per_min: f64,
    /// Largest z error, metres.
    pub max_z_error_m: f64,
}

/// Compare messages with the walk they were made from.
pub fn measure(walk: &TrueWalk, messages: &[NavShoeMessage]) -> Drift {
    let st = &walk.start;
    let (c, s) = (st.heading.cos(), st.heading.sin());
    let mut sample = walk.samples.iter().peekable();
    let (mut max_error_m, mut max_z_error_m) = (0.0f64, 0.0f64);
    let (mut final_error_m, mut final_heading) = (0.0, 0.0);
    for m in messages {
        // The true pose at the message's time (samples are at 10 Hz, messages on whole seconds).
        while sample.peek().is_some_and(|p| p.t + 1e-6 < m.t) {
            sample.next();
        }
        let Some(truth) = sample.peek() else { break };
        let (x, y) = (st.x + c * m.x - s * m.y, st.y + s * m.x + c * m.y);
        final_error_m = (x - truth.x).hypot(y - truth.y);
        final_heading = wrap(m.heading + st.heading - truth.heading);
        max_error_m = max_error_m.max(final_error_m);
        max_z_error_m = max_z_error_m.max((st.z + m.z - truth.z).abs());
    }
    let (distance_m, minutes) = (walk.distance(), walk.duration() / 60.0);
    Drift {
        distance_m,
        minutes,
        final_error_m,
        final_error_pct: 100.0 * final_error_m / distance_m.max(1e-9),
        max_error_m,
        final_heading_deg: final_heading.to_degrees(),
        heading_deg_per_min: final_heading.to_degrees().abs() / minutes.max(1e-9),
        max_z_error_m,
    }
}
