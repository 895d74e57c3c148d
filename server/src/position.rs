//! Where a responder is, in the forms the service passes around: the [`Fix`] of one fused
//! estimate, a stored [`TrackPoint`], and the [`ResponderState`] the viewer shows. Shared by the
//! live stream, the reads and exports, Cursor on Target and the store.

use std::collections::VecDeque;

use serde::Serialize;

use crate::store::incidents::ResponderMeta;

/// Where a fused estimate puts a responder: `footslam::Estimate` without its seq, under the same
/// names. One struct for the live state, the stored tracks and the CoT reports; serialized flat
/// into them.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Fix {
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

impl From<&footslam::Estimate> for Fix {
    fn from(e: &footslam::Estimate) -> Fix {
        let footslam::Estimate {
            seq: _,
            t,
            x,
            y,
            z,
            level,
            heading,
            radius95,
            converged,
            ..
        } = *e;
        Fix {
            t,
            x,
            y,
            z,
            level,
            heading,
            radius95,
            converged,
        }
    }
}

/// One stored fused estimate.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct TrackPoint {
    #[serde(skip)]
    pub responder: String,
    pub seq: u64,
    /// Unix ms (server clock) the message was received.
    pub at: i64,
    #[serde(flatten)]
    pub fix: Fix,
}

/// One responder as the viewer shows it (`docs/api.md`, `ResponderState`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ResponderState {
    pub id: String,
    pub callsign: String,
    pub team: String,
    /// Last fused message; `None` before the first.
    pub seq: Option<u64>,
    #[serde(flatten)]
    pub fix: Fix,
    /// Unix ms (server clock) of the last fused message.
    pub last_message_at: Option<i64>,
    /// The last `live.trail` points, oldest first: `[x, y, z, level, t]`.
    pub trail: VecDeque<[f64; 5]>,
}

impl ResponderState {
    /// Before any message: at the start pose, not converged.
    pub fn at_start(meta: &ResponderMeta) -> ResponderState {
        ResponderState {
            id: meta.id.clone(),
            callsign: meta.callsign.clone(),
            team: meta.team.clone(),
            seq: None,
            fix: Fix {
                t: 0.0,
                x: meta.start.x,
                y: meta.start.y,
                z: meta.start.z,
                level: meta.start.level,
                heading: meta.start.heading,
                radius95: 0.0,
                converged: false,
            },
            last_message_at: None,
            trail: VecDeque::new(),
        }
    }
}
