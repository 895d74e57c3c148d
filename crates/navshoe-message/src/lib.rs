//! The once-per-second message of a NavShoe field unit, and the checks on its fields that need no
//! history. Its own crate so that the unit (`navshoe`), the uplink (`fieldunit`), the filter
//! (`footslam`) and the server's door share one definition and one rule without the unit and the
//! uplink depending on the particle filter.
//!
//! Layout:
//! - [`NavShoeMessage`], [`Stairs`]: the message (docs/formats.md, "Walk file").
//! - [`check_fields`], [`FieldError`]: finite numbers and a heading in [-pi, pi] (with
//!   [`HEADING_SLACK`] for the sender's rounding). The checks against the previous message (order,
//!   time, speed) belong to the filter: `footslam`'s `validate`.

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

/// Headings may exceed pi by this much through rounding in the sender (an `atan2` computed in
/// `f32`, a heading wrapped after adding a correction).
pub const HEADING_SLACK: f64 = 1e-9;

/// A field that no filter state could make sense of.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FieldError {
    #[error("field `{field}` is not a finite number")]
    NonFinite { field: &'static str },
    #[error("field `heading` = {value} is outside [-pi, pi]")]
    HeadingOutOfRange { value: f64 },
}

/// The checks on one message that need no history: every number finite, the heading within
/// [-pi, pi] up to [`HEADING_SLACK`]. The first failing field is named.
pub fn check_fields(m: &NavShoeMessage) -> Result<(), FieldError> {
    for (field, value) in [("t", m.t), ("x", m.x), ("y", m.y), ("z", m.z), ("heading", m.heading)] {
        if !value.is_finite() {
            return Err(FieldError::NonFinite { field });
        }
    }
    if m.heading.abs() > std::f64::consts::PI + HEADING_SLACK {
        return Err(FieldError::HeadingOutOfRange { value: m.heading });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    fn at(heading: f64) -> NavShoeMessage {
        NavShoeMessage {
            seq: 7,
            t: 7.0,
            x: 1.0,
            y: -2.0,
            z: 3.0,
            heading,
            stairs: Stairs::None,
        }
    }

    #[test]
    fn headings_up_to_pi_and_its_rounding_slack_pass_and_beyond_it_fail() {
        for h in [0.0, PI, -PI, PI + 1e-10, -PI - 1e-10, PI + HEADING_SLACK] {
            assert_eq!(check_fields(&at(h)), Ok(()), "heading {h}");
        }
        for h in [PI + 2e-9, -PI - 2e-9, 3.5, -4.0] {
            assert_eq!(
                check_fields(&at(h)),
                Err(FieldError::HeadingOutOfRange { value: h }),
                "heading {h}"
            );
        }
    }

    #[test]
    fn the_first_non_finite_field_is_named() {
        let mut m = at(0.0);
        m.y = f64::NAN;
        m.z = f64::INFINITY;
        assert_eq!(check_fields(&m), Err(FieldError::NonFinite { field: "y" }));
        let mut m = at(f64::NEG_INFINITY);
        assert_eq!(check_fields(&m), Err(FieldError::NonFinite { field: "heading" }));
        m.heading = 0.0;
        m.t = f64::NAN;
        assert_eq!(check_fields(&m), Err(FieldError::NonFinite { field: "t" }));
        assert_eq!(
            FieldError::HeadingOutOfRange { value: 3.5 }.to_string(),
            "field `heading` = 3.5 is outside [-pi, pi]"
        );
    }

    #[test]
    fn stairs_default_to_none_and_are_written_in_lowercase() {
        let m: NavShoeMessage =
            serde_json::from_str(r#"{"seq":42,"t":42.0,"x":12.31,"y":-3.05,"z":3.0,"heading":1.5372}"#).unwrap();
        assert_eq!(m.stairs, Stairs::None);
        let up = NavShoeMessage {
            stairs: Stairs::Up,
            ..m
        };
        assert_eq!(
            serde_json::to_string(&up).unwrap(),
            r#"{"seq":42,"t":42.0,"x":12.31,"y":-3.05,"z":3.0,"heading":1.5372,"stairs":"up"}"#
        );
    }
}
