//! Validation: each problem is named with its feature and level.

use floorplan::validate::{Severity, check, validate};
use floorplan::{Feature, FeatureKind, FloorPlan, Level, Point2};

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Point2> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
}

fn f(id: &str, level: i32, kind: FeatureKind) -> Feature {
    Feature {
        id: Some(id.into()),
        level,
        kind,
    }
}

/// A room with a door in its south wall, and stairs to level 1.
fn plan() -> FloorPlan {
    let levels = (0..2)
        .map(|l| Level {
            level: l,
            name: format!("L{l}"),
            elevation: 3.0 * f64::from(l),
            height: 3.0,
        })
        .collect();
    let mut features = Vec::new();
    for l in 0..2 {
        features.push(f(
            &format!("out{l}"),
            l,
            FeatureKind::Outline {
                polygon: rect(0.0, 0.0, 10.0, 10.0),
            },
        ));
        features.push(f(
            &format!("south{l}"),
            l,
            FeatureKind::Wall {
                line: vec![[0.0, 5.0], [10.0, 5.0]],
                material: None,
            },
        ));
        features.push(f(
            &format!("door{l}"),
            l,
            FeatureKind::Door {
                line: vec![[4.0, 5.0], [5.0, 5.0]],
            },
        ));
    }
    features.push(f(
        "stairs",
        0,
        FeatureKind::Stairs {
            polygon: rect(7.0, 0.0, 9.0, 4.0),
            from_level: 0,
            to_level: 1,
            bottom_edge: [[7.0, 0.0], [9.0, 0.0]],
            top_edge: [[7.0, 4.0], [9.0, 4.0]],
        },
    ));
    FloorPlan {
        name: "t".into(),
        georef: None,
        levels,
        features,
    }
}

fn messages(plan: &FloorPlan) -> Vec<String> {
    validate(plan).iter().map(|i| i.to_string()).collect()
}

#[test]
fn a_clean_plan_has_no_issues() {
    assert_eq!(messages(&plan()), Vec::<String>::new());
    assert_eq!(check(&plan()), Ok(vec![]));
}

#[test]
fn unclosed_polygons() {
    let mut p = plan();
    p.features[0].kind = FeatureKind::Outline {
        polygon: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]],
    };
    assert_eq!(
        messages(&p),
        vec!["error: outline 'out0' on level 0: the polygon is not closed (first point differs from last)"]
    );
}

#[test]
fn self_intersecting_polygons() {
    let mut p = plan();
    p.features[0].kind = FeatureKind::Outline {
        polygon: vec![[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0], [0.0, 0.0]],
    };
    assert_eq!(
        messages(&p),
        vec!["error: outline 'out0' on level 0: the polygon intersects itself (edges 0 and 2)"]
    );
}

#[test]
fn walls_crossing_doors_warn() {
    let mut p = plan();
    p.features.push(f(
        "cross",
        0,
        FeatureKind::Wall {
            line: vec![[4.5, 4.0], [4.5, 6.0]],
            material: None,
        },
    ));
    let issues = validate(&p);
    assert_eq!(issues.len(), 1);
    assert_eq!(issues[0].severity, Severity::Warning);
    assert_eq!(
        issues[0].to_string(),
        "warning: door 'door0' on level 0: wall 'cross' crosses the door: the opening is blocked"
    );
    assert_eq!(check(&p).map(|w| w.len()), Ok(1), "warnings do not stop the plan");
}

#[test]
fn doors_on_no_wall() {
    let mut p = plan();
    p.features.push(f(
        "float",
        1,
        FeatureKind::Door {
            line: vec![[2.0, 8.0], [3.0, 8.0]],
        },
    ));
    assert_eq!(
        messages(&p),
        vec!["error: door 'float' on level 1: the door is on no wall: a jamb is farther than 0.3 m from every wall"]
    );
}

#[test]
fn stairs_without_both_levels_and_unknown_levels() {
    let mut p = plan();
    if let FeatureKind::Stairs { to_level, .. } = &mut p.features[6].kind {
        *to_level = 5;
    }
    p.features.push(f(
        "ghost",
        3,
        FeatureKind::Room {
            polygon: rect(1.0, 1.0, 2.0, 2.0),
            name: None,
            closed: false,
        },
    ));
    assert_eq!(
        messages(&p),
        vec![
            "error: stairs 'stairs' on level 0: stairs to_level 5 is not a level of the plan",
            "error: room 'ghost' on level 3: unknown level 3",
        ]
    );
    let e = check(&p).unwrap_err().to_string();
    assert!(e.starts_with("invalid floor plan: error: stairs 'stairs'"), "{e}");
}

#[test]
fn levels_without_elevation_and_degrees() {
    let mut p = plan();
    p.levels[1].elevation = f64::NAN;
    assert_eq!(
        messages(&p),
        vec!["error: level 'L1' on level 1: the level has no elevation"]
    );
    let mut p = plan();
    for feature in &mut p.features {
        let shift = |q: &mut Point2| *q = [11.28 + q[0] * 1e-5, 48.08 + q[1] * 1e-5];
        match &mut feature.kind {
            FeatureKind::Outline { polygon } | FeatureKind::Stairs { polygon, .. } => {
                polygon.iter_mut().for_each(shift)
            }
            FeatureKind::Wall { line, .. } | FeatureKind::Door { line } => line.iter_mut().for_each(shift),
            _ => {}
        }
        if let FeatureKind::Stairs {
            bottom_edge, top_edge, ..
        } = &mut feature.kind
        {
            bottom_edge.iter_mut().chain(top_edge.iter_mut()).for_each(shift);
        }
    }
    let m = messages(&p);
    assert!(
        m.iter()
            .any(|s| s.starts_with("error: outline 'out0' on level 0: coordinates look like degrees")),
        "{m:?}"
    );
}
