//! Lantern GeoJSON: reading and writing the floor-plan format (`docs/formats.md`, "Floor plan").
//!
//! A FeatureCollection in metres in the local building frame, with top-level members `name`,
//! `georef` (optional) and `levels`, and one GeoJSON Feature per plan feature; `properties.kind`
//! says what it is and `properties.level` where. Geometry goes through the `geojson` crate; the
//! Lantern members are checked here, and every error names the feature (index and id) and the
//! member at fault.

use crate::{Feature, FeatureKind, FloorPlan, GeoReference, Level, Point2};
use geojson::{Geometry, GeometryValue, Position};
use serde_json::{Map, Value, json};

/// A floor plan that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("not valid JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// A problem with the collection's own members (`type`, `levels`, `georef`, `features`).
    #[error("{member}: {problem}")]
    Collection { member: String, problem: String },
    /// A problem with one feature; `index` counts from 0 in the `features` array.
    #[error("feature {index}{}: {member}: {problem}", id.as_ref().map(|i| format!(" (id {i:?})")).unwrap_or_default())]
    Feature {
        index: usize,
        id: Option<String>,
        member: String,
        problem: String,
    },
}

fn collection_error(member: &str, problem: impl Into<String>) -> PlanError {
    PlanError::Collection {
        member: member.into(),
        problem: problem.into(),
    }
}

impl FloorPlan {
    /// Read a plan from Lantern GeoJSON.
    pub fn from_geojson_str(text: &str) -> Result<FloorPlan, PlanError> {
        let root: Value = serde_json::from_str(text)?;
        let Value::Object(root) = root else {
            return Err(collection_error("(top level)", "expected a JSON object"));
        };
        if root.get("type").and_then(Value::as_str) != Some("FeatureCollection") {
            return Err(collection_error("type", "expected \"FeatureCollection\""));
        }
        let name = match root.get("name") {
            None | Some(Value::Null) => String::new(),
            Some(Value::String(s)) => s.clone(),
            Some(_) => return Err(collection_error("name", "expected a string")),
        };
        let georef = match root.get("georef") {
            None | Some(Value::Null) => None,
            Some(v) => Some(
                serde_json::from_value::<GeoReference>(v.clone())
                    .map_err(|e| collection_error("georef", e.to_string()))?,
            ),
        };
        let levels = parse_levels(root.get("levels"))?;
        let Some(Value::Array(raw)) = root.get("features") else {
            return Err(collection_error("features", "expected an array of features"));
        };
        let mut features = Vec::with_capacity(raw.len());
        for (index, value) in raw.iter().enumerate() {
            features.push(parse_feature(index, value, &levels)?);
        }
        Ok(FloorPlan {
            name,
            georef,
            levels,
            features,
        })
    }

    /// Write the plan as Lantern GeoJSON, one feature per line.
    pub fn to_geojson_string(&self) -> String {
        let levels = serde_json::to_string(&self.levels).expect("levels serialise");
        let mut out = format!(
            "{{\"type\":\"FeatureCollection\",\"name\":{},",
            Value::String(self.name.clone())
        );
        if let Some(g) = &self.georef {
            out.push_str(&format!(
                "\"georef\":{},",
                serde_json::to_string(g).expect("georef serialises")
            ));
        }
        out.push_str(&format!("\n\"levels\":{levels},\n\"features\":[\n"));
        for (i, f) in self.features.iter().enumerate() {
            let feature = write_feature(f);
            out.push_str(&serde_json::to_string(&feature).expect("feature serialises"));
            out.push_str(if i + 1 < self.features.len() { ",\n" } else { "\n" });
        }
        out.push_str("]}\n");
        out
    }
}

fn parse_levels(v: Option<&Value>) -> Result<Vec<Level>, PlanError> {
    let Some(Value::Array(items)) = v else {
        return Err(collection_error("levels", "expected an array of levels"));
    };
    let mut levels: Vec<Level> = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let member = format!("levels[{i}]");
        let level: Level =
            serde_json::from_value(item.clone()).map_err(|e| collection_error(&member, e.to_string()))?;
        if !(level.elevation.is_finite() && level.height.is_finite() && level.height > 0.0) {
            return Err(collection_error(
                &member,
                "elevation must be finite and height positive",
            ));
        }
        if levels.iter().any(|l| l.level == level.level) {
            return Err(collection_error(
                &member,
                format!("level {} appears twice", level.level),
            ));
        }
        levels.push(level);
    }
    Ok(levels)
}

/// The properties a feature's kind reads, with their errors tied to the feature.
struct Props<'a> {
    index: usize,
    id: Option<String>,
    map: &'a Map<String, Value>,
}

impl Props<'_> {
    fn error(&self, member: &str, problem: impl Into<String>) -> PlanError {
        PlanError::Feature {
            index: self.index,
            id: self.id.clone(),
            member: member.into(),
            problem: problem.into(),
        }
    }

    fn int(&self, key: &str) -> Result<i32, PlanError> {
        let member = format!("properties.{key}");
        let v = self.map.get(key).ok_or_else(|| self.error(&member, "missing"))?;
        v.as_i64()
            .and_then(|n| i32::try_from(n).ok())
            .ok_or_else(|| self.error(&member, format!("expected an integer, got {v}")))
    }

    fn opt_str(&self, key: &str) -> Result<Option<String>, PlanError> {
        match self.map.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.error(&format!("properties.{key}"), format!("expected a string, got {v}"))),
        }
    }

    fn edge(&self, key: &str) -> Result<[Point2; 2], PlanError> {
        let member = format!("properties.{key}");
        let v = self.map.get(key).ok_or_else(|| self.error(&member, "missing"))?;
        let edge: Vec<Vec<f64>> = serde_json::from_value(v.clone())
            .map_err(|_| self.error(&member, "expected two points [[x, y], [x, y]]"))?;
        match edge.as_slice() {
            [a, b] if a.len() >= 2 && b.len() >= 2 => Ok([[a[0], a[1]], [b[0], b[1]]]),
            _ => Err(self.error(&member, "expected two points [[x, y], [x, y]]")),
        }
    }

    fn level(&self, key: &str, levels: &[Level]) -> Result<i32, PlanError> {
        let n = self.int(key)?;
        if levels.iter().any(|l| l.level == n) {
            Ok(n)
        } else {
            Err(self.error(
                &format!("properties.{key}"),
                format!("level {n} is not in the collection's levels"),
            ))
        }
    }
}

fn parse_feature(index: usize, value: &Value, levels: &[Level]) -> Result<Feature, PlanError> {
    let raw_id = value.get("id").and_then(|id| match id {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        _ => None,
    });
    let err = |member: &str, problem: String| PlanError::Feature {
        index,
        id: raw_id.clone(),
        member: member.into(),
        problem,
    };
    let feature: geojson::Feature =
        serde_json::from_value(value.clone()).map_err(|e| err("(feature)", e.to_string()))?;
    let empty = Map::new();
    let props = Props {
        index,
        id: raw_id.clone(),
        map: feature.properties.as_ref().unwrap_or(&empty),
    };
    let kind_name = props
        .opt_str("kind")?
        .ok_or_else(|| props.error("properties.kind", "missing"))?;
    let level = props.level("level", levels)?;
    let geometry = feature.geometry.as_ref().map(|g| &g.value);
    let kind = match kind_name.as_str() {
        "wall" => FeatureKind::Wall {
            line: line(&props, geometry)?,
            material: props.opt_str("material")?,
        },
        "door" => FeatureKind::Door {
            line: line(&props, geometry)?,
        },
        "stairs" => FeatureKind::Stairs {
            polygon: ring(&props, geometry)?,
            from_level: props.level("from_level", levels)?,
            to_level: props.level("to_level", levels)?,
            bottom_edge: props.edge("bottom_edge")?,
            top_edge: props.edge("top_edge")?,
        },
        "room" => {
            let closed = match props.map.get("closed") {
                None | Some(Value::Null) => false,
                Some(Value::Bool(b)) => *b,
                Some(v) => return Err(props.error("properties.closed", format!("expected true or false, got {v}"))),
            };
            FeatureKind::Room {
                polygon: ring(&props, geometry)?,
                name: props.opt_str("name")?,
                closed,
            }
        }
        "outline" => FeatureKind::Outline {
            polygon: ring(&props, geometry)?,
        },
        "not_allowed" => FeatureKind::NotAllowed {
            polygon: ring(&props, geometry)?,
        },
        "gtp" => {
            let name = props
                .opt_str("name")?
                .ok_or_else(|| props.error("properties.name", "missing"))?;
            FeatureKind::Gtp {
                name,
                point: point(&props, geometry)?,
            }
        }
        other => {
            let known = "wall, door, stairs, room, outline, not_allowed, gtp";
            return Err(props.error(
                "properties.kind",
                format!("unknown kind {other:?} (expected one of {known})"),
            ));
        }
    };
    Ok(Feature {
        id: raw_id,
        level,
        kind,
    })
}

fn xy(props: &Props, p: &Position) -> Result<Point2, PlanError> {
    match p.as_slice() {
        [x, y, ..] => Ok([*x, *y]),
        short => Err(props.error("geometry", format!("a position needs x and y, got {short:?}"))),
    }
}

fn points(props: &Props, ps: &[Position]) -> Result<Vec<Point2>, PlanError> {
    ps.iter().map(|p| xy(props, p)).collect()
}

fn wrong_geometry(props: &Props, expected: &str, got: Option<&GeometryValue>) -> PlanError {
    let got = got.map_or("no geometry", |g| g.type_name());
    props.error("geometry", format!("expected a {expected}, got {got}"))
}

fn line(props: &Props, g: Option<&GeometryValue>) -> Result<Vec<Point2>, PlanError> {
    match g {
        Some(GeometryValue::LineString { coordinates }) if coordinates.len() >= 2 => points(props, coordinates),
        Some(GeometryValue::LineString { .. }) => {
            Err(props.error("geometry", "a LineString needs at least two points"))
        }
        other => Err(wrong_geometry(props, "LineString", other)),
    }
}

fn ring(props: &Props, g: Option<&GeometryValue>) -> Result<Vec<Point2>, PlanError> {
    match g {
        Some(GeometryValue::Polygon { coordinates }) => {
            let [outer] = coordinates.as_slice() else {
                return Err(props.error(
                    "geometry",
                    format!("expected one ring, got {} (holes are not supported)", coordinates.len()),
                ));
            };
            let ring = points(props, outer)?;
            if ring.len() < 4 || ring.first() != ring.last() {
                return Err(props.error(
                    "geometry",
                    "a Polygon ring needs at least 4 points, the first repeated last",
                ));
            }
            Ok(ring)
        }
        other => Err(wrong_geometry(props, "Polygon", other)),
    }
}

fn point(props: &Props, g: Option<&GeometryValue>) -> Result<Point2, PlanError> {
    match g {
        Some(GeometryValue::Point { coordinates }) => xy(props, coordinates),
        other => Err(wrong_geometry(props, "Point", other)),
    }
}

/// One plan feature as a GeoJSON Feature.
fn write_feature(f: &Feature) -> geojson::Feature {
    let ring = |r: &[Point2]| GeometryValue::new_polygon([r.iter().copied()]);
    let line = |l: &[Point2]| GeometryValue::new_line_string(l.iter().copied());
    let mut props = json!({});
    let (kind, geometry) = match &f.kind {
        FeatureKind::Wall { line: l, material } => {
            if let Some(m) = material {
                props["material"] = json!(m);
            }
            ("wall", line(l))
        }
        FeatureKind::Door { line: l } => ("door", line(l)),
        FeatureKind::Stairs {
            polygon,
            from_level,
            to_level,
            bottom_edge,
            top_edge,
        } => {
            props["from_level"] = json!(from_level);
            props["to_level"] = json!(to_level);
            props["bottom_edge"] = json!(bottom_edge);
            props["top_edge"] = json!(top_edge);
            ("stairs", ring(polygon))
        }
        FeatureKind::Room { polygon, name, closed } => {
            if let Some(n) = name {
                props["name"] = json!(n);
            }
            props["closed"] = json!(closed);
            ("room", ring(polygon))
        }
        FeatureKind::Outline { polygon } => ("outline", ring(polygon)),
        FeatureKind::NotAllowed { polygon } => ("not_allowed", ring(polygon)),
        FeatureKind::Gtp { name, point } => {
            props["name"] = json!(name);
            ("gtp", GeometryValue::new_point(*point))
        }
    };
    props["kind"] = json!(kind);
    props["level"] = json!(f.level);
    let Value::Object(properties) = props else {
        unreachable!("built as an object")
    };
    geojson::Feature {
        bbox: None,
        geometry: Some(Geometry::new(geometry)),
        id: f.id.clone().map(geojson::feature::Id::String),
        properties: Some(properties),
        foreign_members: None,
    }
}

#[cfg(test)]
mod tests;
