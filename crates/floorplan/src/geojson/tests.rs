//! Lantern GeoJSON: round trips of every kind, and errors that name the feature and member.

use super::*;

fn plan() -> FloorPlan {
    let ring = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 6.0], [0.0, 6.0], [0.0, 0.0]];
    let f = |id: Option<&str>, level, kind| Feature {
        id: id.map(String::from),
        level,
        kind,
    };
    FloorPlan {
        name: "two-storey test".into(),
        georef: Some(GeoReference {
            lat: 48.0845,
            lon: 11.281,
            height: 600.25,
            rotation_deg: -12.5,
        }),
        levels: vec![
            Level {
                level: 0,
                name: "Ground".into(),
                elevation: 0.0,
                height: 3.0,
            },
            Level {
                level: 1,
                name: "First".into(),
                elevation: 3.0,
                height: 2.75,
            },
        ],
        features: vec![
            f(None, 0, FeatureKind::Outline { polygon: ring.clone() }),
            f(
                None,
                0,
                FeatureKind::Wall {
                    line: vec![[0.0, 3.0], [4.0, 3.0], [4.0, 6.0]],
                    material: None,
                },
            ),
            f(
                None,
                0,
                FeatureKind::Wall {
                    line: vec![[5.0, 3.0], [10.0, 3.0]],
                    material: Some("glass".into()),
                },
            ),
            f(
                Some("d1"),
                0,
                FeatureKind::Door {
                    line: vec![[4.0, 3.0], [5.0, 3.0]],
                },
            ),
            f(
                Some("st"),
                0,
                FeatureKind::Stairs {
                    polygon: vec![[8.0, 3.0], [10.0, 3.0], [10.0, 6.0], [8.0, 6.0], [8.0, 3.0]],
                    from_level: 0,
                    to_level: 1,
                    bottom_edge: [[8.0, 3.0], [10.0, 3.0]],
                    top_edge: [[8.0, 6.0], [10.0, 6.0]],
                },
            ),
            f(
                Some("r1"),
                1,
                FeatureKind::Room {
                    polygon: ring.clone(),
                    name: Some("Lab".into()),
                    closed: true,
                },
            ),
            f(
                Some("r2"),
                1,
                FeatureKind::Room {
                    polygon: ring.clone(),
                    name: None,
                    closed: false,
                },
            ),
            f(None, 1, FeatureKind::NotAllowed { polygon: ring }),
            f(
                Some("1M1"),
                1,
                FeatureKind::Gtp {
                    name: "1M1".into(),
                    point: [0.1 + 0.2, 1.0 / 3.0],
                },
            ),
        ],
    }
}

#[test]
fn every_kind_round_trips_exactly() {
    let p = plan();
    let text = p.to_geojson_string();
    let back = FloorPlan::from_geojson_str(&text).unwrap();
    assert_eq!(back, p);
    assert_eq!(back.to_geojson_string(), text);
    // One feature per line after the header.
    assert_eq!(text.lines().count(), 3 + p.features.len() + 1);
}

#[test]
fn written_members_are_the_documented_ones() {
    let text = plan().to_geojson_string();
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["type"], "FeatureCollection");
    assert_eq!(v["georef"]["rotation_deg"], -12.5);
    assert_eq!(
        v["levels"][1],
        json!({"level": 1, "name": "First", "elevation": 3.0, "height": 2.75})
    );
    let stairs = &v["features"][4];
    assert_eq!(stairs["id"], "st");
    assert_eq!(stairs["geometry"]["type"], "Polygon");
    assert_eq!(stairs["properties"]["kind"], "stairs");
    assert_eq!(stairs["properties"]["from_level"], 0);
    assert_eq!(stairs["properties"]["top_edge"], json!([[8.0, 6.0], [10.0, 6.0]]));
    assert_eq!(v["features"][2]["properties"]["material"], "glass");
    assert_eq!(
        v["features"][8]["geometry"],
        json!({"type": "Point", "coordinates": [0.1 + 0.2, 1.0 / 3.0]})
    );
}

#[test]
fn helpers_find_levels_features_and_gtps() {
    let p = plan();
    assert_eq!(p.level(1).unwrap().name, "First");
    assert_eq!(p.level_z(1), Some(3.0));
    assert_eq!(p.level_z(2), None);
    assert_eq!(p.features_on(0).count(), 5);
    assert_eq!(p.gtp("1M1"), Some((1, [0.1 + 0.2, 1.0 / 3.0])));
    assert!(p.feature("d1").is_some() && p.gtp("0M1").is_none());
    assert_eq!(p.level_at_z(4.4), Some(1));
    assert_eq!(p.level_at_z(-1.0), Some(0));
}

/// Edit one feature of the written plan and read it back.
fn read_with(index: usize, edit: impl FnOnce(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(&plan().to_geojson_string()).unwrap();
    edit(&mut v["features"][index]);
    FloorPlan::from_geojson_str(&v.to_string()).unwrap_err().to_string()
}

#[test]
fn errors_name_the_feature_and_member() {
    let e = read_with(3, |f| f["properties"]["kind"] = json!("window"));
    assert!(
        e.starts_with("feature 3 (id \"d1\"): properties.kind: unknown kind \"window\""),
        "{e}"
    );
    let e = read_with(4, |f| f["properties"]["to_level"] = json!(7));
    assert_eq!(
        e,
        "feature 4 (id \"st\"): properties.to_level: level 7 is not in the collection's levels"
    );
    let e = read_with(4, |f| f["properties"]["bottom_edge"] = json!([[8.0, 3.0]]));
    assert!(e.contains("properties.bottom_edge: expected two points"), "{e}");
    let e = read_with(1, |f| {
        f["properties"]
            .as_object_mut()
            .unwrap()
            .remove("level")
            .map(drop)
            .unwrap()
    });
    assert_eq!(e, "feature 1: properties.level: missing");
    let e = read_with(1, |f| {
        f["geometry"] = json!({"type": "Point", "coordinates": [1.0, 2.0]})
    });
    assert_eq!(e, "feature 1: geometry: expected a LineString, got Point");
    let e = read_with(5, |f| {
        f["geometry"]["coordinates"][0]
            .as_array_mut()
            .unwrap()
            .pop()
            .map(drop)
            .unwrap()
    });
    assert!(
        e.starts_with("feature 5 (id \"r1\"): geometry: a Polygon ring needs"),
        "{e}"
    );
    let e = read_with(5, |f| f["properties"]["closed"] = json!("yes"));
    assert!(e.contains("properties.closed: expected true or false"), "{e}");
    let e = read_with(8, |f| {
        f["properties"]
            .as_object_mut()
            .unwrap()
            .remove("name")
            .map(drop)
            .unwrap()
    });
    assert_eq!(e, "feature 8 (id \"1M1\"): properties.name: missing");
    let e = read_with(2, |f| f["geometry"]["coordinates"] = json!([[1.0], [2.0, 3.0]]));
    assert_eq!(e, "feature 2: geometry: a position needs x and y, got [1.0]");
    let e = read_with(2, |f| f["geometry"] = json!({"type": "LineString"}));
    assert!(e.starts_with("feature 2: (feature):"), "{e}");
}

#[test]
fn errors_in_the_collection_members() {
    let e = FloorPlan::from_geojson_str("{\"type\":\"Feature\"}")
        .unwrap_err()
        .to_string();
    assert_eq!(e, "type: expected \"FeatureCollection\"");
    let e = FloorPlan::from_geojson_str("{\"type\":\"FeatureCollection\",\"features\":[]}")
        .unwrap_err()
        .to_string();
    assert_eq!(e, "levels: expected an array of levels");
    let bad_level = r#"{"type":"FeatureCollection","levels":[{"level":0,"name":"G","elevation":0}],"features":[]}"#;
    let e = FloorPlan::from_geojson_str(bad_level).unwrap_err().to_string();
    assert!(e.starts_with("levels[0]: missing field `height`"), "{e}");
    let e = FloorPlan::from_geojson_str("{\"type\": ").unwrap_err().to_string();
    assert!(e.starts_with("not valid JSON: EOF while parsing"), "{e}");
    let no_features = r#"{"type":"FeatureCollection","levels":[]}"#;
    assert_eq!(
        FloorPlan::from_geojson_str(no_features).unwrap_err().to_string(),
        "features: expected an array of features"
    );
}
