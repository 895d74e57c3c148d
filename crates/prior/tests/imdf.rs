//! IMDF: a small two-level venue written here as a .zip and as a folder, read into a plan, and
//! built into a prior.

use std::collections::BTreeMap;
use std::io::Write;

use floorplan::{FeatureKind, imdf};
use prior::{PriorConfig, build_from_plan};
use serde_json::{Value, json};

const LON0: f64 = 11.2790;
const LAT0: f64 = 48.0840;

/// Local metres -> [lon, lat] around the venue origin.
fn ll(p: [f64; 2]) -> Value {
    let k = std::f64::consts::PI / 180.0 * 6_371_008.8;
    json!([LON0 + p[0] / (k * LAT0.to_radians().cos()), LAT0 + p[1] / k])
}

fn polygon(x0: f64, y0: f64, x1: f64, y1: f64) -> Value {
    json!({"type": "Polygon", "coordinates": [[ll([x0, y0]), ll([x1, y0]), ll([x1, y1]), ll([x0, y1]), ll([x0, y0])]]})
}

fn fc(features: Vec<Value>) -> String {
    json!({"type": "FeatureCollection", "features": features}).to_string()
}

/// Two 20 m x 10 m levels: a corridor (y 0..3), a room behind a door, a nonpublic store, and a
/// straight flight north (x 14..17, y 3..8) from the corridor on ordinal 0 to a hall on ordinal 1.
fn venue() -> BTreeMap<String, String> {
    let mut files = BTreeMap::new();
    files.insert("venue.geojson".into(), fc(vec![json!({"id": "v", "type": "Feature", "feature_type": "venue", "geometry": polygon(0.0, 0.0, 20.0, 10.0),
        "properties": {"category": "businesscampus", "name": {"en": "Test venue"}, "display_point": {"type": "Point", "coordinates": [LON0, LAT0]}}})]));
    let mut levels = Vec::new();
    let mut units = Vec::new();
    let mut openings = Vec::new();
    for o in 0..2 {
        levels.push(json!({"id": format!("L{o}"), "type": "Feature", "feature_type": "level", "geometry": polygon(0.0, 0.0, 20.0, 10.0),
            "properties": {"ordinal": o, "name": {"en": format!("Floor {o}")}, "outdoor": false}}));
        let unit = |id: &str, cat: &str, g: Value| json!({"id": format!("{id}{o}"), "type": "Feature", "feature_type": "unit", "geometry": g, "properties": {"category": cat, "level_id": format!("L{o}")}});
        units.push(unit("corridor", "walkway", polygon(0.0, 0.0, 20.0, 3.0)));
        units.push(unit("room", "room", polygon(0.0, 3.0, 8.0, 10.0)));
        units.push(unit("store", "nonpublic", polygon(8.0, 3.0, 12.0, 10.0)));
        units.push(unit("stairs", "stairs", polygon(14.0, 3.0, 17.0, 8.0)));
        units.push(unit("hall", "walkway", polygon(12.0, 8.0, 20.0, 10.0)));
        let line = |id: &str, a: [f64; 2], b: [f64; 2]| json!({"id": format!("{id}{o}"), "type": "Feature", "feature_type": "opening", "geometry": {"type": "LineString", "coordinates": [ll(a), ll(b)]}, "properties": {"category": "pedestrian", "level_id": format!("L{o}")}});
        openings.push(line("door", [3.0, 3.0], [4.0, 3.0]));
        openings.push(if o == 0 {
            line("foot", [14.5, 3.0], [16.5, 3.0])
        } else {
            line("head", [14.5, 8.0], [16.5, 8.0])
        });
    }
    files.insert("level.geojson".into(), fc(levels));
    files.insert("unit.geojson".into(), fc(units));
    files.insert("opening.geojson".into(), fc(openings));
    files
}

fn zipped(files: &BTreeMap<String, String>) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, text) in files {
        w.start_file(format!("venue/{name}"), zip::write::SimpleFileOptions::default())
            .unwrap();
        w.write_all(text.as_bytes()).unwrap();
    }
    w.finish().unwrap().into_inner()
}

fn near(a: [f64; 2], b: [f64; 2]) -> bool {
    (a[0] - b[0]).hypot(a[1] - b[1]) < 0.01
}

#[test]
fn a_zipped_venue_becomes_a_plan_in_metres() {
    let plan = imdf::from_zip(&zipped(&venue()), 3.0).unwrap();
    assert_eq!(plan.name, "Test venue");
    assert_eq!(
        plan.levels.iter().map(|l| (l.level, l.elevation)).collect::<Vec<_>>(),
        vec![(0, 0.0), (1, 3.0)]
    );
    let g = plan.georef.as_ref().unwrap();
    assert_eq!((g.lat, g.lon), (LAT0, LON0));
    let stairs: Vec<_> = plan
        .features
        .iter()
        .filter_map(|f| match &f.kind {
            FeatureKind::Stairs {
                from_level,
                to_level,
                bottom_edge,
                top_edge,
                ..
            } => Some((*from_level, *to_level, *bottom_edge, *top_edge)),
            _ => None,
        })
        .collect();
    assert_eq!(stairs.len(), 1, "one flight");
    let (from, to, bottom, top) = stairs[0];
    assert_eq!((from, to), (0, 1));
    assert!(
        near(bottom[0], [14.5, 3.0]) && near(bottom[1], [16.5, 3.0]),
        "{bottom:?}"
    );
    assert!(near(top[0], [14.5, 8.0]) && near(top[1], [16.5, 8.0]), "{top:?}");
    let closed = plan
        .features
        .iter()
        .filter(|f| matches!(f.kind, FeatureKind::Room { closed: true, .. }))
        .count();
    assert_eq!(closed, 2, "the store on both levels");
    let doors = plan
        .features
        .iter()
        .filter(|f| matches!(f.kind, FeatureKind::Door { .. }))
        .count();
    assert_eq!(doors, 4);
    assert!(
        floorplan::validate::check(&plan).is_ok(),
        "{:?}",
        floorplan::validate::validate(&plan)
    );
}

#[test]
fn a_venue_folder_reads_the_same_and_builds_a_prior() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in venue() {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let plan = imdf::read_path(dir.path(), 3.0).unwrap();
    assert_eq!(plan, imdf::from_zip(&zipped(&venue()), 3.0).unwrap());
    let map = build_from_plan(&plan, &PriorConfig::default(), &mut |_| {}).unwrap();
    let g = map.grid.unwrap();
    assert!(
        map.counters.contains_key(&g.prism_of([10.0, 1.5, 0.0])),
        "corridor, ordinal 0"
    );
    assert!(
        map.counters.contains_key(&g.prism_of([16.0, 9.0, 3.0])),
        "hall, ordinal 1"
    );
    assert!(
        !map.counters.contains_key(&g.prism_of([10.0, 6.0, 0.0])),
        "nonpublic store"
    );
    let mid = g.prism_of([15.5, 5.5, 1.5]);
    assert!(map.counters.contains_key(&mid), "half way up the flight");
}

#[test]
fn bad_venues_name_the_file_and_feature() {
    let mut files = venue();
    files.remove("level.geojson");
    assert_eq!(
        imdf::from_zip(&zipped(&files), 3.0).unwrap_err().to_string(),
        "the archive has no level.geojson"
    );
    let mut files = venue();
    let levels = files["level.geojson"].replace("\"ordinal\":1", "\"ordinal\":null");
    files.insert("level.geojson".into(), levels);
    let e = imdf::from_zip(&zipped(&files), 3.0).unwrap_err().to_string();
    assert_eq!(
        e,
        "level.geojson: feature L1: the level has no integer ordinal, so no elevation"
    );
    let mut files = venue();
    let openings = files["opening.geojson"]
        .replace("\"id\":\"foot0\"", "\"id\":\"foot0\",\"x\":1")
        .replace("\"level_id\":\"L0\"}", "\"level_id\":\"L9\"}");
    files.insert("opening.geojson".into(), openings);
    let e = imdf::from_zip(&zipped(&files), 3.0).unwrap_err().to_string();
    assert!(
        e.starts_with("opening.geojson: feature door0: unknown level_id L9"),
        "{e}"
    );
    assert!(
        imdf::from_zip(b"not a zip", 3.0)
            .unwrap_err()
            .to_string()
            .contains("not a readable zip archive")
    );
}
