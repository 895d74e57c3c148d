//! Levels stacked by elevation: overlapping levels are errors naming both, slabs between levels
//! are allowed, and level numbers must rise with elevation.

use floorplan::validate::{Severity, check, validate};
use floorplan::{Feature, FeatureKind, FloorPlan, Level};

fn level(n: i32, elevation: f64, height: f64) -> Level {
    Level {
        level: n,
        name: format!("L{n}"),
        elevation,
        height,
    }
}

/// One 10 m square outline per level.
fn plan(levels: Vec<Level>) -> FloorPlan {
    let features = levels
        .iter()
        .map(|l| Feature {
            id: Some(format!("out{}", l.level)),
            level: l.level,
            kind: FeatureKind::Outline {
                polygon: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 0.0]],
            },
        })
        .collect();
    FloorPlan {
        name: "stack".into(),
        georef: None,
        levels,
        features,
    }
}

fn level_errors(p: &FloorPlan) -> Vec<String> {
    validate(p)
        .into_iter()
        .filter(|i| i.severity == Severity::Error && i.message.contains("level"))
        .map(|i| i.to_string())
        .collect()
}

#[test]
fn uneven_floors_that_touch_are_a_valid_building() {
    // 4.5, 3.2, 3.2 and 3.8 m, each reaching the next floor.
    let p = plan(vec![
        level(0, 0.0, 4.5),
        level(1, 4.5, 3.2),
        level(2, 7.7, 3.2),
        level(3, 10.9, 3.8),
    ]);
    assert_eq!(level_errors(&p), Vec::<String>::new());
}

#[test]
fn a_slab_between_levels_is_a_gap_not_an_error() {
    // 2.7 m rooms under 0.3 m slabs.
    let p = plan(vec![level(0, 0.0, 2.7), level(1, 3.0, 2.7), level(2, 6.0, 2.7)]);
    assert_eq!(level_errors(&p), Vec::<String>::new());
}

#[test]
fn overlapping_levels_are_an_error_naming_both() {
    let p = plan(vec![level(0, 0.0, 4.5), level(1, 4.0, 3.0)]);
    let errors = level_errors(&p);
    assert_eq!(
        errors,
        vec!["error: level 'L0' on level 0: level 0 (0.00 m to 4.50 m) overlaps level 1 'L1' (floor at 4.00 m)"]
    );
    let e = check(&p).unwrap_err().to_string();
    assert!(e.contains("overlaps level 1"), "{e}");
    // Within a centimetre of rounding, touching levels do not overlap.
    assert!(level_errors(&plan(vec![level(0, 0.0, 3.005), level(1, 3.0, 3.0)])).is_empty());
    // Two levels on the same floor elevation overlap.
    let errors = level_errors(&plan(vec![level(0, 0.0, 3.0), level(1, 0.0, 3.0)]));
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(errors[0].contains("overlaps level 1"), "{errors:?}");
}

#[test]
fn level_numbers_must_rise_with_elevation() {
    let p = plan(vec![level(0, 3.0, 3.0), level(1, 0.0, 3.0)]);
    let errors = level_errors(&p);
    assert_eq!(
        errors,
        vec![
            "error: level 'L0' on level 0: level 0 (floor at 3.00 m) is above level 1 (floor at 0.00 m): level numbers must rise with elevation"
        ]
    );
}
