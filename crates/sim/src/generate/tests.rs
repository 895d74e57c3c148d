use super::walk::{WalkSettings, walk};
use super::*;
use floorplan::validate::{Severity, segment_intersection, validate};
use floorplan::{FeatureKind, Point2};

fn buildings() -> Vec<Building> {
    let mut out = Vec::new();
    for shape in [Shape::Bar, Shape::L, Shape::U, Shape::Courtyard] {
        for seed in 1..=3 {
            out.push(generate(&Settings {
                shape: Some(shape),
                ..Settings::tuning(seed)
            }));
        }
    }
    for seed in 1001..=1004 {
        out.push(generate(&Settings::test(seed)));
    }
    out
}

#[test]
fn every_generated_plan_validates_without_errors() {
    for b in buildings() {
        let errors: Vec<String> = validate(&b.plan)
            .into_iter()
            .filter(|i| i.severity == Severity::Error)
            .map(|i| i.to_string())
            .collect();
        assert!(errors.is_empty(), "{}: {errors:?}", b.summary());
        let warnings: Vec<String> = validate(&b.plan).into_iter().map(|i| i.to_string()).collect();
        assert!(warnings.is_empty(), "{}: {warnings:?}", b.summary());
    }
}

#[test]
fn floors_have_their_own_heights_and_the_family_has_every_feature() {
    let all = buildings();
    let mut kinds = std::collections::BTreeSet::new();
    for b in &all {
        let ground = b.plan.level(0).unwrap();
        assert!(
            (4.2..4.8).contains(&ground.height) || b.settings.ground_height.0 < 4.2,
            "{}",
            b.summary()
        );
        for pair in b.plan.levels.windows(2) {
            assert!((pair[1].elevation - pair[0].elevation - pair[0].height).abs() < 1e-9);
        }
        kinds.extend(b.stairs.iter().map(|k| format!("{k:?}")));
        let named = |name: &str| {
            b.plan
                .features
                .iter()
                .any(|f| matches!(&f.kind, FeatureKind::Room { name: Some(n), .. } if n == name))
        };
        assert!(
            named("Entrance hall") && named("Corridor") && named("Stairwell"),
            "{}",
            b.summary()
        );
        assert!(b.plan.gtp("S1").is_some() && b.plan.gtp("A1").is_some());
    }
    assert_eq!(kinds.len(), 3, "dog-leg, straight and spiral stairs: {kinds:?}");
    let any = |f: &dyn Fn(&Building) -> bool| all.iter().any(f);
    assert!(any(&|b| b.plan.level(-1).is_some()), "a basement");
    assert!(any(&|b| b
        .plan
        .features
        .iter()
        .any(|f| f.id.as_deref().is_some_and(|i| i.ends_with("atrium-void")))));
    assert!(any(&|b| b.plan.features.iter().any(
        |f| matches!(&f.kind, FeatureKind::Room { name: Some(n), .. } if n == "Open-plan office")
    )));
    // Floors differ: in every building, every upper floor's rooms differ from the floor below.
    for b in &all {
        let walls = |level: i32| walls(b, level).0;
        let same = b
            .plan
            .levels
            .windows(2)
            .filter(|p| walls(p[0].level) == walls(p[1].level))
            .count();
        assert_eq!(same, 0, "{}: {same} floors like the one below", b.summary());
    }
}

#[test]
fn generation_is_deterministic() {
    let a = generate(&Settings::tuning(7));
    let b = generate(&Settings::tuning(7));
    assert!(a.plan == b.plan);
    let (wa, wb) = (walk(&a, &WalkSettings::suite(3)), walk(&b, &WalkSettings::suite(3)));
    assert!(wa == wb);
    assert!(generate(&Settings::tuning(8)).plan != a.plan);
}

/// Walls and doors of a level as segments.
fn walls(b: &Building, level: i32) -> (Vec<[Point2; 2]>, Vec<[Point2; 2]>) {
    let (mut walls, mut doors) = (Vec::new(), Vec::new());
    for f in b.plan.features_on(level) {
        match &f.kind {
            FeatureKind::Wall { line, .. } => walls.extend(line.windows(2).map(|s| [s[0], s[1]])),
            FeatureKind::Door { line } => doors.extend(line.windows(2).map(|s| [s[0], s[1]])),
            _ => {}
        }
    }
    (walls, doors)
}

#[test]
fn walks_cross_no_wall_change_height_only_on_stairs_and_visit_every_level() {
    for b in buildings().iter().step_by(2) {
        let w = walk(b, &WalkSettings::suite(b.settings.seed + 5));
        let minutes = w.duration() / 60.0;
        assert!((9.0..16.0).contains(&minutes), "{}: {minutes:.1} min", b.summary());
        let levels: std::collections::BTreeSet<i32> = w.samples.iter().map(|s| s.level).collect();
        assert_eq!(levels.len(), b.plan.levels.len(), "{}: levels {levels:?}", b.summary());
        let stairs: Vec<(i32, i32, Vec<Point2>)> = b
            .plan
            .features
            .iter()
            .filter_map(|f| match &f.kind {
                FeatureKind::Stairs {
                    polygon,
                    from_level,
                    to_level,
                    ..
                } => Some((*from_level, *to_level, polygon.clone())),
                _ => None,
            })
            .collect();
        let per_level: std::collections::BTreeMap<i32, _> =
            b.plan.levels.iter().map(|l| (l.level, walls(b, l.level))).collect();
        let floors: Vec<f64> = b.plan.levels.iter().map(|l| l.elevation).collect();
        for pair in w.samples.windows(2) {
            let (p, q) = (&pair[0], &pair[1]);
            let on_floor = |z: f64| floors.iter().any(|f| (z - f).abs() < 1e-6);
            if on_floor(p.z) && on_floor(q.z) && p.level == q.level {
                let (walls, doors) = &per_level[&p.level];
                let (a, c) = ([p.x, p.y], [q.x, q.y]);
                for w in walls {
                    if let Some(x) = segment_intersection(a, c, w[0], w[1]) {
                        let in_door = doors
                            .iter()
                            .any(|d| floorplan::validate::distance_to_segment(x, d[0], d[1]) < 1e-6);
                        assert!(
                            in_door,
                            "{}: step {a:?} -> {c:?} at t {} crosses a wall",
                            b.summary(),
                            p.t
                        );
                    }
                }
            } else {
                // Off the floor: inside the footprint of stairs from this level.
                let inside = stairs.iter().any(|(lo, hi, poly)| {
                    (*lo == p.level || *hi == p.level || *lo == q.level)
                        && (crate::route::inside(poly, [q.x, q.y]) || crate::route::inside(poly, [p.x, p.y]))
                });
                assert!(
                    inside,
                    "{}: height changes off the stairs at t {} ({:.2} -> {:.2})",
                    b.summary(),
                    p.t,
                    p.z,
                    q.z
                );
            }
        }
        assert!(w.gtp_visits.len() >= 5, "{} GTP visits", w.gtp_visits.len());
    }
}
