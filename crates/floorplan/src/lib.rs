//! The semantic floor plan of a building, shared by the simulator (which writes the synthetic
//! building), the prior pipeline (which reads plans) and the reconstruction (which writes plans
//! from point clouds). Its file format is Lantern GeoJSON (`docs/formats.md`, "Floor plan").
//!
//! CONTRACT: the types below are shared; their owner may add fields and functions, not change
//! existing ones. Coordinates are metres in a local building frame (x east, y north, z up).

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
    Wall { line: Vec<Point2>, material: Option<String> },
    /// A door: a line across the opening, from one jamb to the other.
    Door { line: Vec<Point2> },
    /// Stairs between two levels; `bottom_edge` is where one steps on at `from_level`,
    /// `top_edge` where one steps off at `to_level`.
    Stairs { polygon: Vec<Point2>, from_level: i32, to_level: i32, bottom_edge: [Point2; 2], top_edge: [Point2; 2] },
    /// A room; `closed` rooms are not entered (no prior inside).
    Room { polygon: Vec<Point2>, name: Option<String>, closed: bool },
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
