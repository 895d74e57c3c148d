//! The operator's file for `lantern reconstruct --doors`: doors measured by hand as points
//! (the paper measured its doors by hand) and stairs as polygons (docs/formats.md, "Operator
//! doors and stairs").

use floorplan::Point2;
use serde::Deserialize;
use std::path::Path;

#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperatorInput {
    #[serde(default)]
    pub doors: Vec<OperatorDoor>,
    #[serde(default)]
    pub stairs: Vec<OperatorStairs>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperatorDoor {
    pub level: i32,
    pub point: Point2,
    /// Door width, metres (default 0.9).
    #[serde(default = "default_width")]
    pub width: f64,
}

fn default_width() -> f64 {
    0.9
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperatorStairs {
    pub from_level: i32,
    pub to_level: i32,
    pub polygon: Vec<Point2>,
    pub bottom_edge: [Point2; 2],
    pub top_edge: [Point2; 2],
}

impl OperatorInput {
    /// Reads and checks the file; errors name the file and the line.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let input: OperatorInput = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        for (k, d) in input.doors.iter().enumerate() {
            if !(d.point.iter().all(|v| v.is_finite()) && d.width > 0.3 && d.width < 3.0) {
                return Err(format!(
                    "{}: doors[{k}]: point must be finite and width between 0.3 and 3 m",
                    path.display()
                ));
            }
        }
        for (k, s) in input.stairs.iter().enumerate() {
            if s.polygon.len() < 3 || s.polygon.iter().flatten().any(|v| !v.is_finite()) {
                return Err(format!(
                    "{}: stairs[{k}]: polygon needs at least 3 finite points",
                    path.display()
                ));
            }
        }
        Ok(input)
    }
}
