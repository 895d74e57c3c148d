//! Bad plans give a clear error naming the feature and the level, never a panic.

mod common;

use common::*;
use floorplan::FeatureKind;
use prior::{PriorConfig, PriorError, build_from_plan};

fn error_of(plan: &floorplan::FloorPlan) -> String {
    match build_from_plan(plan, &PriorConfig::default(), &mut |_| {}) {
        Ok(_) => panic!("the plan should be refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_plan_with_no_walkable_area() {
    let mut plan = corridor_with_room(false);
    plan.features
        .retain(|f| matches!(f.kind, FeatureKind::Wall { .. } | FeatureKind::Door { .. }));
    let e = error_of(&plan);
    assert!(e.contains("no walkable area"), "{e}");
    // An outline too small to hold a single lattice cell is caught after rasterising.
    let tiny = floorplan::FloorPlan {
        name: "tiny".into(),
        georef: None,
        levels: vec![level(0, 0.0)],
        features: vec![feature(
            "speck",
            0,
            FeatureKind::Outline {
                polygon: rect(500.0, 500.0, 500.6, 500.02),
            },
        )],
    };
    assert!(matches!(
        build_from_plan(&tiny, &PriorConfig::default(), &mut |_| {}),
        Err(PriorError::NoWalkableArea)
    ));
}

#[test]
fn a_level_without_elevation() {
    let mut plan = two_levels_with_stairs();
    plan.levels[1].elevation = f64::NAN;
    let e = error_of(&plan);
    assert!(e.contains("level 'L1' on level 1: the level has no elevation"), "{e}");
}

#[test]
fn a_door_on_no_wall() {
    let mut plan = corridor_with_room(false);
    plan.features.push(feature(
        "lonely",
        0,
        FeatureKind::Door {
            line: vec![[1.0, 1.0], [1.0, 1.5]],
        },
    ));
    let e = error_of(&plan);
    assert!(e.contains("door 'lonely' on level 0: the door is on no wall"), "{e}");
}

#[test]
fn stairs_that_lead_nowhere() {
    // To a level the plan does not have.
    let mut plan = two_levels_with_stairs();
    if let FeatureKind::Stairs { to_level, .. } = &mut plan.features[4].kind {
        *to_level = 7;
    }
    let e = error_of(&plan);
    assert!(
        e.contains("stairs 'stairs' on level 0: stairs to_level 7 is not a level of the plan"),
        "{e}"
    );
    // To a level whose walkable area does not reach the top edge.
    let mut plan = two_levels_with_stairs();
    plan.features[2].kind = FeatureKind::Outline {
        polygon: rect(0.0, 3.0, 12.0, 6.0),
    };
    let e = error_of(&plan);
    assert!(
        e.contains("stairs 'stairs' on level 0 leads nowhere: its top edge touches no walkable area of level 1"),
        "{e}"
    );
}

#[test]
fn coordinates_in_degrees_where_metres_are_declared() {
    let mut plan = corridor_with_room(false);
    let to_degrees = |p: &mut [f64; 2]| *p = [11.2790 + p[0] * 1e-5, 48.0840 + p[1] * 1e-5];
    for f in &mut plan.features {
        match &mut f.kind {
            FeatureKind::Wall { line, .. } | FeatureKind::Door { line } => line.iter_mut().for_each(to_degrees),
            FeatureKind::Outline { polygon } | FeatureKind::Room { polygon, .. } => {
                polygon.iter_mut().for_each(to_degrees)
            }
            _ => {}
        }
    }
    let e = error_of(&plan);
    assert!(
        e.contains("outline 'outline' on level 0: coordinates look like degrees"),
        "{e}"
    );
}

#[test]
fn bad_configuration_names_the_field() {
    let cfg = PriorConfig {
        cell: 0.0,
        ..PriorConfig::default()
    };
    let e = build_from_plan(&corridor_with_room(false), &cfg, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("cell must be a positive number"), "{e}");
    let cfg = PriorConfig {
        directions: 50,
        ..PriorConfig::default()
    };
    let e = build_from_plan(&corridor_with_room(false), &cfg, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("directions must be a positive multiple of 6"), "{e}");
}
