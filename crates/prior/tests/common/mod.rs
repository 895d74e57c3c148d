//! Small plans for the tests: a corridor with a door into a room, and two levels joined by stairs.
#![allow(dead_code)]

use floorplan::{Feature, FeatureKind, FloorPlan, Level, Point2};

pub fn level(n: i32, elevation: f64) -> Level {
    Level {
        level: n,
        name: format!("L{n}"),
        elevation,
        height: 3.0,
    }
}

pub fn feature(id: &str, level: i32, kind: FeatureKind) -> Feature {
    Feature {
        id: Some(id.into()),
        level,
        kind,
    }
}

pub fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Point2> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
}

pub fn wall(id: &str, level: i32, line: &[Point2]) -> Feature {
    feature(
        id,
        level,
        FeatureKind::Wall {
            line: line.to_vec(),
            material: None,
        },
    )
}

/// A corridor 10 m x 2 m along x (y in 0..2), a 4 m x 4 m room north of it (x 3..7, y 2..6)
/// behind a 1 m door at x 4.5..5.5. The corridor's north wall runs through the door opening.
pub fn corridor_with_room(room_closed: bool) -> FloorPlan {
    let outline = vec![
        [0.0, 0.0],
        [10.0, 0.0],
        [10.0, 2.0],
        [7.0, 2.0],
        [7.0, 6.0],
        [3.0, 6.0],
        [3.0, 2.0],
        [0.0, 2.0],
        [0.0, 0.0],
    ];
    FloorPlan {
        name: "corridor".into(),
        georef: None,
        levels: vec![level(0, 0.0)],
        features: vec![
            feature("outline", 0, FeatureKind::Outline { polygon: outline }),
            wall("south", 0, &[[0.0, 0.0], [10.0, 0.0]]),
            wall("north", 0, &[[0.0, 2.0], [10.0, 2.0]]),
            wall("ends", 0, &[[0.0, 0.0], [0.0, 2.0]]),
            wall("ende", 0, &[[10.0, 0.0], [10.0, 2.0]]),
            wall("room", 0, &[[3.0, 2.0], [3.0, 6.0], [7.0, 6.0], [7.0, 2.0]]),
            feature(
                "door",
                0,
                FeatureKind::Door {
                    line: vec![[4.5, 2.0], [5.5, 2.0]],
                },
            ),
            feature(
                "office",
                0,
                FeatureKind::Room {
                    polygon: rect(3.0, 2.0, 7.0, 6.0),
                    name: Some("office".into()),
                    closed: room_closed,
                },
            ),
        ],
    }
}

/// Two 12 m x 6 m levels 3 m apart; stairs 4 m long (x 6..10, y 0..1.5) climb east from level 0
/// (bottom edge at x = 6) to level 1 (top edge at x = 10).
pub fn two_levels_with_stairs() -> FloorPlan {
    let mut features = Vec::new();
    for l in 0..2 {
        features.push(feature(
            &format!("outline{l}"),
            l,
            FeatureKind::Outline {
                polygon: rect(0.0, 0.0, 12.0, 6.0),
            },
        ));
        features.push(wall(&format!("box{l}"), l, &rect(0.0, 0.0, 12.0, 6.0)));
    }
    features.push(feature(
        "stairs",
        0,
        FeatureKind::Stairs {
            polygon: rect(6.0, 0.0, 10.0, 1.5),
            from_level: 0,
            to_level: 1,
            bottom_edge: [[6.0, 0.0], [6.0, 1.5]],
            top_edge: [[10.0, 0.0], [10.0, 1.5]],
        },
    ));
    FloorPlan {
        name: "two levels".into(),
        georef: None,
        levels: vec![level(0, 0.0), level(1, 3.0)],
        features,
    }
}
