//! IMDF venue archives -> FloorPlan: a building already mapped for indoor navigation needs no
//! plan drawn by hand.
//!
//! Apple's Indoor Mapping Data Format: a folder or .zip of GeoJSON FeatureCollections in WGS84.
//! Read here: `venue.geojson` (name, `display_point`: the origin of the local frame),
//! `level.geojson` (one level per `ordinal`, its polygon the level's outline), `unit.geojson`
//! (rooms by `category`; every unit boundary is a wall) and `opening.geojson` (doors). Stairs are
//! the `stairs` units: one on ordinal o over one on ordinal o + 1 is a flight from o to o + 1,
//! stepped on at its opening on o and off at the upper unit's opening on o + 1. Elevator units
//! are open rooms (the lift itself is not modelled); `nonpublic` and `structure` units are closed;
//! `opentobelow` units are not allowed. IMDF has no elevations: level o is at o * floor height.
//!
//! Longitude and latitude become metres east and north of the origin (equirectangular, exact to
//! millimetres over a building).

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use serde_json::Value;

mod stairs;

use stairs::{StairsUnit, link_stairs};

use crate::{Feature, FeatureKind, FloorPlan, GeoReference, Level, Point2};

/// Mean Earth radius, metres.
const EARTH_RADIUS: f64 = 6_371_008.8;

/// Why an IMDF archive could not be read; every variant names the file, and the feature where
/// there is one.
#[derive(Debug, thiserror::Error)]
pub enum ImdfError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: not a readable zip archive: {message}")]
    Zip { path: String, message: String },
    #[error("{file}: not valid GeoJSON: {message}")]
    Json { file: String, message: String },
    #[error("the archive has no {file}")]
    Missing { file: String },
    #[error("{file}: feature {id}: {problem}")]
    Feature { file: String, id: String, problem: String },
}

/// Read an IMDF folder or .zip archive. `floor_height`: metres between consecutive ordinals.
pub fn read_path(path: &Path, floor_height: f64) -> Result<FloorPlan, ImdfError> {
    let io = |source| ImdfError::Io {
        path: path.display().to_string(),
        source,
    };
    if path.is_dir() {
        let mut files = BTreeMap::new();
        for entry in std::fs::read_dir(path).map_err(io)? {
            let p = entry.map_err(io)?.path();
            if p.extension().is_some_and(|e| e == "geojson") {
                let text = std::fs::read_to_string(&p).map_err(|source| ImdfError::Io {
                    path: p.display().to_string(),
                    source,
                })?;
                files.insert(p.file_name().unwrap_or_default().to_string_lossy().into_owned(), text);
            }
        }
        from_files(&files, floor_height)
    } else {
        from_zip(&std::fs::read(path).map_err(io)?, floor_height)
    }
}

/// Read an IMDF .zip archive from its bytes (the GeoJSON files may sit in one sub-folder).
pub fn from_zip(bytes: &[u8], floor_height: f64) -> Result<FloorPlan, ImdfError> {
    let zip_err = |e: zip::result::ZipError| ImdfError::Zip {
        path: "archive".into(),
        message: e.to_string(),
    };
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(zip_err)?;
    let mut files = BTreeMap::new();
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).map_err(zip_err)?;
        let name = entry.name().rsplit('/').next().unwrap_or_default().to_string();
        if !name.ends_with(".geojson") {
            continue;
        }
        let mut text = String::new();
        entry.read_to_string(&mut text).map_err(|source| ImdfError::Io {
            path: name.clone(),
            source,
        })?;
        files.insert(name, text);
    }
    from_files(&files, floor_height)
}

/// Read IMDF from its GeoJSON files, by file name (`venue.geojson`, ...).
pub fn from_files(files: &BTreeMap<String, String>, floor_height: f64) -> Result<FloorPlan, ImdfError> {
    let venue = collection(files, "venue.geojson", true)?;
    let levels = collection(files, "level.geojson", true)?;
    let units = collection(files, "unit.geojson", false)?;
    let openings = collection(files, "opening.geojson", false)?;
    let (name, origin) = venue_origin(&venue)?;
    let frame = Frame {
        lat0: origin[1],
        lon0: origin[0],
    };
    let mut plan = FloorPlan {
        name,
        georef: Some(GeoReference {
            lat: origin[1],
            lon: origin[0],
            height: 0.0,
            rotation_deg: 0.0,
        }),
        levels: Vec::new(),
        features: Vec::new(),
    };
    let ordinals = read_levels(&levels, &frame, floor_height, &mut plan)?;
    let stairs = read_units(&units, &frame, &ordinals, &mut plan)?;
    let doors = read_openings(&openings, &frame, &ordinals, &mut plan)?;
    link_stairs(&stairs, &doors, &mut plan)?;
    Ok(plan)
}

/// Local tangent frame at the venue's origin.
struct Frame {
    lat0: f64,
    lon0: f64,
}

impl Frame {
    fn metres(&self, lon: f64, lat: f64) -> Point2 {
        let k = std::f64::consts::PI / 180.0 * EARTH_RADIUS;
        [
            (lon - self.lon0) * k * self.lat0.to_radians().cos(),
            (lat - self.lat0) * k,
        ]
    }
}

/// One IMDF feature, as read.
struct Raw<'a> {
    file: &'static str,
    id: String,
    props: &'a Value,
    geometry: &'a Value,
}

impl Raw<'_> {
    fn error(&self, problem: impl Into<String>) -> ImdfError {
        ImdfError::Feature {
            file: self.file.into(),
            id: self.id.clone(),
            problem: problem.into(),
        }
    }

    /// The exterior rings of a Polygon or MultiPolygon, in metres.
    fn rings(&self, frame: &Frame) -> Result<Vec<Vec<Point2>>, ImdfError> {
        let coords = &self.geometry["coordinates"];
        let polygons: Vec<&Value> = match self.geometry["type"].as_str() {
            Some("Polygon") => vec![coords],
            Some("MultiPolygon") => coords.as_array().map(|a| a.iter().collect()).unwrap_or_default(),
            other => return Err(self.error(format!("geometry must be a Polygon or MultiPolygon, is {other:?}"))),
        };
        polygons.iter().map(|p| self.positions(&p[0], frame)).collect()
    }

    /// A LineString, in metres.
    fn line(&self, frame: &Frame) -> Result<Vec<Point2>, ImdfError> {
        match self.geometry["type"].as_str() {
            Some("LineString") => self.positions(&self.geometry["coordinates"], frame),
            other => Err(self.error(format!("geometry must be a LineString, is {other:?}"))),
        }
    }

    fn positions(&self, v: &Value, frame: &Frame) -> Result<Vec<Point2>, ImdfError> {
        let bad = || self.error("coordinates must be [longitude, latitude] number pairs");
        let list = v.as_array().ok_or_else(bad)?;
        list.iter()
            .map(|p| match (p[0].as_f64(), p[1].as_f64()) {
                (Some(lon), Some(lat)) if (-180.0..=180.0).contains(&lon) && (-90.0..=90.0).contains(&lat) => {
                    Ok(frame.metres(lon, lat))
                }
                (Some(lon), Some(lat)) => {
                    Err(self.error(format!("({lon}, {lat}) is not a longitude and latitude in degrees")))
                }
                _ => Err(bad()),
            })
            .collect()
    }

    fn level_id(&self) -> Result<&str, ImdfError> {
        self.props["level_id"].as_str().ok_or_else(|| self.error("no level_id"))
    }
}

/// Parse one FeatureCollection file into its features (empty when optional and absent).
fn collection(
    files: &BTreeMap<String, String>,
    file: &'static str,
    required: bool,
) -> Result<Vec<(String, Value)>, ImdfError> {
    let Some(text) = files.get(file) else {
        return if required {
            Err(ImdfError::Missing { file: file.into() })
        } else {
            Ok(Vec::new())
        };
    };
    let json: Value = serde_json::from_str(text).map_err(|e| ImdfError::Json {
        file: file.into(),
        message: e.to_string(),
    })?;
    let features = json["features"].as_array().ok_or_else(|| ImdfError::Json {
        file: file.into(),
        message: "no \"features\" array".into(),
    })?;
    Ok(features
        .iter()
        .enumerate()
        .map(|(i, f)| {
            (
                f["id"].as_str().map_or_else(|| format!("#{i}"), str::to_string),
                f.clone(),
            )
        })
        .collect())
}

fn raw<'a>(file: &'static str, (id, f): &'a (String, Value)) -> Raw<'a> {
    Raw {
        file,
        id: id.clone(),
        props: &f["properties"],
        geometry: &f["geometry"],
    }
}

/// IMDF labels are `{"en": "..."}` maps: take English, else any language.
fn label(v: &Value) -> Option<String> {
    v.get("en")
        .or_else(|| v.as_object().and_then(|o| o.values().next()))
        .and_then(Value::as_str)
        .map(str::to_string)
}

/// The venue's name and origin (its `display_point`, else its first vertex), [lon, lat].
fn venue_origin(venue: &[(String, Value)]) -> Result<(String, [f64; 2]), ImdfError> {
    let first = venue.first().ok_or(ImdfError::Missing {
        file: "venue feature in venue.geojson".into(),
    })?;
    let v = raw("venue.geojson", first);
    let name = label(&v.props["name"]).unwrap_or_else(|| "IMDF venue".into());
    let point = &v.props["display_point"]["coordinates"];
    let vertex = &v.geometry["coordinates"][0][0];
    for p in [point, vertex] {
        if let (Some(lon), Some(lat)) = (p[0].as_f64(), p[1].as_f64()) {
            return Ok((name, [lon, lat]));
        }
    }
    Err(v.error("neither a display_point nor a polygon to place the venue"))
}

/// Levels by ordinal, each level polygon an outline; returns level id -> ordinal.
fn read_levels(
    levels: &[(String, Value)],
    frame: &Frame,
    floor_height: f64,
    plan: &mut FloorPlan,
) -> Result<BTreeMap<String, i32>, ImdfError> {
    let mut ordinals = BTreeMap::new();
    for f in levels {
        let l = raw("level.geojson", f);
        let ordinal = l.props["ordinal"]
            .as_i64()
            .ok_or_else(|| l.error("the level has no integer ordinal, so no elevation"))? as i32;
        ordinals.insert(l.id.clone(), ordinal);
        if plan.level(ordinal).is_none() {
            let name = label(&l.props["name"]).unwrap_or_else(|| format!("Level {ordinal}"));
            plan.levels.push(Level {
                level: ordinal,
                name,
                elevation: f64::from(ordinal) * floor_height,
                height: floor_height,
            });
        }
        for polygon in l.rings(frame)? {
            plan.features.push(Feature {
                id: Some(l.id.clone()),
                level: ordinal,
                kind: FeatureKind::Outline { polygon },
            });
        }
    }
    plan.levels.sort_by_key(|l| l.level);
    Ok(ordinals)
}

fn ordinal_of(raw: &Raw, ordinals: &BTreeMap<String, i32>) -> Result<i32, ImdfError> {
    let id = raw.level_id()?;
    ordinals
        .get(id)
        .copied()
        .ok_or_else(|| raw.error(format!("unknown level_id {id}")))
}

/// Units become rooms (and walls along their boundaries); stairs units are kept for linking.
fn read_units(
    units: &[(String, Value)],
    frame: &Frame,
    ordinals: &BTreeMap<String, i32>,
    plan: &mut FloorPlan,
) -> Result<Vec<StairsUnit>, ImdfError> {
    let mut stairs = Vec::new();
    for f in units {
        let u = raw("unit.geojson", f);
        let level = ordinal_of(&u, ordinals)?;
        let category = u.props["category"].as_str().unwrap_or("unspecified");
        for ring in u.rings(frame)? {
            let id = Some(u.id.clone());
            plan.features.push(Feature {
                id: Some(format!("{}-wall", u.id)),
                level,
                kind: FeatureKind::Wall {
                    line: ring.clone(),
                    material: None,
                },
            });
            let name = label(&u.props["name"]).or_else(|| Some(category.to_string()));
            let kind = match category {
                "stairs" => {
                    stairs.push(StairsUnit {
                        id: u.id.clone(),
                        level,
                        ring,
                    });
                    continue;
                }
                "opentobelow" => FeatureKind::NotAllowed { polygon: ring },
                "nonpublic" | "structure" => FeatureKind::Room {
                    polygon: ring,
                    name,
                    closed: true,
                },
                _ => FeatureKind::Room {
                    polygon: ring,
                    name,
                    closed: false,
                },
            };
            plan.features.push(Feature { id, level, kind });
        }
    }
    Ok(stairs)
}

/// Openings become doors; returns (level, door line) for linking stairs.
fn read_openings(
    openings: &[(String, Value)],
    frame: &Frame,
    ordinals: &BTreeMap<String, i32>,
    plan: &mut FloorPlan,
) -> Result<Vec<(i32, Vec<Point2>)>, ImdfError> {
    let mut doors = Vec::new();
    for f in openings {
        let o = raw("opening.geojson", f);
        let level = ordinal_of(&o, ordinals)?;
        let line = o.line(frame)?;
        if line.len() < 2 {
            return Err(o.error("an opening needs at least 2 positions"));
        }
        doors.push((level, line.clone()));
        plan.features.push(Feature {
            id: Some(o.id.clone()),
            level,
            kind: FeatureKind::Door { line },
        });
    }
    Ok(doors)
}
