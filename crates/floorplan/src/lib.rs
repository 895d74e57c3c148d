//! The semantic floor plan of a building, shared by the simulator (which writes the synthetic
//! building), the prior pipeline (which reads plans) and the reconstruction (which writes plans
//! from point clouds). Its file format is Lantern GeoJSON (`docs/formats.md`, "Floor plan").
//!
//! The simulator, the prior pipeline, the reconstruction and the server all read and write these
//! types, so new fields and functions are additions that leave existing ones as they are.
//! Coordinates are metres in a local building frame (x east, y north, z up).

use serde::{Deserialize, Serialize};

/// Optional geo-reference of the building frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeoReference {
    /// WGS84 latitude and longitude of the frame origin, degrees; ellipsoidal height, metres.
    pub lat: f64,
    pub lon: f64,
    pub height: f64,
    /// Rotation of the building x axis from east, counter-clockwise, degrees.
    pub rotation_deg: f64,
}

/// One level (floor) of the building.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Level {
    /// Level number: -1 basement, 0 ground floor, 1 first floor, ...
    pub level: i32,
    pub name: String,
    /// Floor elevation, metres.
    pub elevation: f64,
    /// Floor-to-ceiling (or floor-to-next-floor) height, metres.
    pub height: f64,
}

pub type Point2 = [f64; 2];

/// What a feature is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum FeatureKind {
    /// A wall along a polyline; `material` e.g. "glass".
    Wall {
        line: Vec<Point2>,
        material: Option<String>,
    },
    /// A door: a line across the opening, from one jamb to the other.
    Door { line: Vec<Point2> },
    /// Stairs between two levels; `bottom_edge` is where one steps on at `from_level`,
    /// `top_edge` where one steps off at `to_level`.
    Stairs {
        polygon: Vec<Point2>,
        from_level: i32,
        to_level: i32,
        bottom_edge: [Point2; 2],
        top_edge: [Point2; 2],
    },
    /// A room; `closed` rooms are not entered (no prior inside).
    Room {
        polygon: Vec<Point2>,
        name: Option<String>,
        closed: bool,
    },
    /// The outline of the building on this level.
    Outline { polygon: Vec<Point2> },
    /// An area where responders cannot be (the prior repels there).
    NotAllowed { polygon: Vec<Point2> },
    /// A named ground-truth point.
    Gtp { name: String, point: Point2 },
}

/// One feature, on one level. Polygons are closed rings (first point repeated last).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Feature {
    pub id: Option<String>,
    pub level: i32,
    pub kind: FeatureKind,
}

/// A building's floor plan.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FloorPlan {
    pub name: String,
    pub georef: Option<GeoReference>,
    pub levels: Vec<Level>,
    pub features: Vec<Feature>,
}

pub mod geojson;
pub mod imdf;
pub mod validate;

pub use geojson::PlanError;

impl FloorPlan {
    /// The level numbered `n`, if the plan has it.
    pub fn level(&self, n: i32) -> Option<&Level> {
        self.levels.iter().find(|l| l.level == n)
    }

    /// The floor elevation (z, metres) of level `n`, if the plan has it.
    pub fn level_z(&self, n: i32) -> Option<f64> {
        self.level(n).map(|l| l.elevation)
    }

    /// The floor elevation of level `n` (the same as `level_z`, named after `Level::elevation`).
    pub fn elevation(&self, n: i32) -> Option<f64> {
        self.level_z(n)
    }

    /// The features on level `n`, in plan order.
    pub fn features_on(&self, n: i32) -> impl Iterator<Item = &Feature> {
        self.features.iter().filter(move |f| f.level == n)
    }

    /// The feature with this id, if any.
    pub fn feature(&self, id: &str) -> Option<&Feature> {
        self.features.iter().find(|f| f.id.as_deref() == Some(id))
    }

    /// The ground-truth point named `name`: its level and plan position.
    pub fn gtp(&self, name: &str) -> Option<(i32, Point2)> {
        self.features.iter().find_map(|f| match &f.kind {
            FeatureKind::Gtp { name: n, point } if n == name => Some((f.level, *point)),
            _ => None,
        })
    }

    /// The level whose floor is at or below `z` (a half landing belongs to the floor below it),
    /// or the lowest level when `z` is below all floors.
    pub fn level_at_z(&self, z: f64) -> Option<i32> {
        let mut levels: Vec<&Level> = self.levels.iter().collect();
        levels.sort_by(|a, b| a.elevation.total_cmp(&b.elevation));
        let below = levels.iter().rev().find(|l| l.elevation <= z + 1e-6);
        below.or(levels.first()).map(|l| l.level)
    }
}
