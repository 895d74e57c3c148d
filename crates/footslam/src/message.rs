//! The once-per-second message of a NavShoe field unit: its own drifting position and heading.

use serde::{Deserialize, Serialize};

/// The NavShoe's stairs indicator, from the height change since the last message.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stairs {
    #[default]
    None,
    Up,
    Down,
}

/// One message as sent by the field unit (see `docs/formats.md`, "Walk file").
///
/// `x, y, z` (metres) and `heading` (radians, counter-clockwise from the unit's own x axis, in
/// [-pi, pi]) are in the unit's own drifting frame; `t` is seconds since the unit started.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavShoeMessage {
    pub seq: u64,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub heading: f64,
    #[serde(default)]
    pub stairs: Stairs,
}
