//! The prior pipeline on small plans: what the counters say about corridors, doors, walls,
//! closed rooms, not_allowed areas and stairs.

mod common;

use common::*;
use floorplan::FeatureKind;
use footslam::{PriorMap, PrismId};
use prior::{PriorConfig, build_from_plan};

fn build(plan: &floorplan::FloorPlan) -> PriorMap {
    build_from_plan(plan, &PriorConfig::default(), &mut |_| {}).expect("prior builds")
}

/// Counters of the floor prism (layer of elevation `z`) holding point (x, y).
fn at(map: &PriorMap, x: f64, y: f64, z: f64) -> Option<[f32; 8]> {
    let g = map.grid.unwrap();
    map.counters.get(&g.prism_of([x, y, z])).copied()
}

#[test]
fn a_corridor_favours_the_sides_along_it() {
    let map = build(&corridor_with_room(false));
    let c = at(&map, 1.8, 1.0, 0.0).expect("prior in the corridor");
    // Sides 0 and 3 face +x and -x: along the corridor. Sides 1, 2, 4, 5 face the walls.
    let along = c[0] + c[3];
    let across = c[1] + c[2] + c[4] + c[5];
    assert!(along > 1.2 * across, "along {along} across {across}: {c:?}");
    assert!((c.iter().sum::<f32>() - 100.0).abs() < 1e-3);
    assert_eq!((c[6], c[7]), (0.0, 0.0));
}

#[test]
fn a_door_stretches_the_pdf_through_it_and_a_wall_stops_it() {
    let plan = corridor_with_room(false);
    let cfg = PriorConfig::default();
    // Two waypoints of one corridor row, 1.25 m south of the north wall: below the door (whose
    // jambs are seen at 59 and 102 degrees) and 2.8 m west of it, below plain wall.
    let g = cfg.grid();
    let hex = g.centre_xy(PrismId { q: 5, r: 1, layer: 0 });
    assert!((hex[0] - 4.763).abs() < 1e-3 && hex[1] == 0.75);
    let door = prior::inspect::waypoint(&plan, &cfg, 0, hex).unwrap();
    let walled = prior::inspect::waypoint(&plan, &cfg, 0, [2.0, 0.75]).unwrap();
    let sector = |v: &prior::inspect::WaypointView| {
        let n = v.distances.len() as f64;
        let d: Vec<f64> = v
            .distances
            .iter()
            .enumerate()
            .filter(|(k, _)| (65.0..95.0).contains(&((*k as f64 + 0.5) * 360.0 / n)))
            .map(|(_, d)| *d)
            .collect();
        d.iter().sum::<f64>() / d.len() as f64
    };
    // The wall stops the contour at 1.25 m straight north; through the door it reaches the room.
    assert!((sector(&walled) - 1.27).abs() < 0.1, "walled {:?}", walled.distances);
    assert!(sector(&door) > 1.6 * sector(&walled), "door {:?}", door.distances);
    // Along the corridor (east, 0 degrees) the contour reaches about 2 sigma in both.
    assert!((2.5..3.5).contains(&door.distances[0]), "{:?}", door.distances);
    // And the counters follow: side 1 (60 degrees) gains at the door.
    let map = build(&plan);
    let (c_door, c_wall) = (at(&map, 4.76, 0.75, 0.0).unwrap(), at(&map, 2.0, 0.75, 0.0).unwrap());
    assert!(c_door[1] > 1.3 * c_wall[1], "door {c_door:?} walled {c_wall:?}");
    assert!((c_door[1] as f64 - 100.0 * door.sides[1]).abs() < 1e-3);
}

#[test]
fn no_prior_outside_on_walls_or_in_closed_rooms() {
    let open = build(&corridor_with_room(false));
    let closed = build(&corridor_with_room(true));
    assert!(at(&open, 5.0, 4.0, 0.0).is_some(), "the open room has a prior");
    assert!(at(&closed, 5.0, 4.0, 0.0).is_none(), "the closed room has none");
    assert!(at(&open, 1.0, 4.0, 0.0).is_none(), "outside the outline");
    assert!(at(&open, 5.0, -1.0, 0.0).is_none(), "outside, beyond the south wall");
    // No prism within 0.2 m of a wall (hexagon centres on walls).
    let g = open.grid.unwrap();
    let plan = corridor_with_room(false);
    let walls: Vec<&Vec<[f64; 2]>> = plan
        .features
        .iter()
        .filter_map(|f| match &f.kind {
            FeatureKind::Wall { line, .. } => Some(line),
            _ => None,
        })
        .collect();
    for id in open.counters.keys() {
        let c = g.centre_xy(*id);
        let d = walls
            .iter()
            .map(|w| floorplan::validate::distance_to_polyline(c, w))
            .fold(f64::MAX, f64::min);
        assert!(d >= 0.2, "prism {id:?} at {c:?} is {d} m from a wall");
    }
    // Every hexagon of the corridor's middle band has a prior: about 10 m x 1.6 m / 0.65 m^2.
    let band = open
        .counters
        .keys()
        .filter(|id| (0.25..1.75).contains(&g.centre_xy(**id)[1]))
        .count();
    assert!((18..=30).contains(&band), "{band} prisms in the corridor band");
}

#[test]
fn not_allowed_areas_repel() {
    let mut plan = corridor_with_room(false);
    plan.features.push(feature(
        "shaft",
        0,
        FeatureKind::NotAllowed {
            polygon: rect(8.0, 0.0, 10.0, 2.0),
        },
    ));
    let map = build(&plan);
    let inside = at(&map, 9.0, 1.0, 0.0).expect("counters inside the not_allowed area");
    assert!(inside[..6].iter().all(|&c| c < 0.0), "{inside:?}");
    // Walkable prisms repel on exactly the sides that lead into the area.
    let g = map.grid.unwrap();
    let repels = |c: &[f32; 8]| c[..6].iter().all(|&x| x < 0.0);
    let mut borders = 0;
    for (id, c) in map.counters.iter().filter(|(_, c)| !repels(c)) {
        for k in 0..6u8 {
            let into = map
                .counters
                .get(&g.neighbour(*id, footslam::Face(k)))
                .is_some_and(repels);
            assert_eq!(c[k as usize] < 0.0, into, "prism {id:?} side {k}: {c:?}");
            borders += usize::from(into);
        }
    }
    assert!(borders >= 2, "{borders} sides border the area");
}

#[test]
fn stairs_prisms_climb_and_favour_vertical_faces() {
    let map = build(&two_levels_with_stairs());
    let g = map.grid.unwrap();
    // Floors: level 0 in layer 0, level 1 in layer 6 (3 m / 0.5 m).
    assert!(at(&map, 3.0, 3.0, 0.0).is_some());
    assert!(at(&map, 3.0, 3.0, 3.0).is_some());
    assert_eq!(g.prism_of([3.0, 3.0, 3.0]).layer, 6);
    // The stairs: layers of one hexagon near the bottom and one near the top.
    let layers = |x: f64| {
        let (q, r) = g.hexagon_of(x, 0.75);
        let mut l: Vec<i32> = map
            .counters
            .keys()
            .filter(|id| id.q == q && id.r == r)
            .map(|id| id.layer)
            .collect();
        l.sort();
        l
    };
    let (low, high) = (layers(6.6), layers(9.4));
    assert!(!low.is_empty() && !high.is_empty(), "low {low:?} high {high:?}");
    assert!(*low.last().unwrap() <= 2, "near the bottom edge: {low:?}");
    assert!(*high.first().unwrap() >= 4, "near the top edge: {high:?}");
    let mid = layers(8.0);
    assert!(mid.contains(&3), "half way up: {mid:?}");
    // Stairs prisms share their counters between sides and top/bottom.
    let (q, r) = g.hexagon_of(8.0, 0.75);
    let c = map.counters[&PrismId { q, r, layer: 3 }];
    assert!((c[6] - 25.0).abs() < 1e-4 && (c[7] - 25.0).abs() < 1e-4, "{c:?}");
    assert!((c.iter().sum::<f32>() - 100.0).abs() < 1e-3);
    // Level 1 has no floor prior over the stairs' void.
    assert!(at(&map, 8.0, 0.75, 3.0).is_none());
}

#[test]
fn progress_runs_from_zero_to_one_and_the_result_does_not_depend_on_threads() {
    let plan = two_levels_with_stairs();
    let mut seen = Vec::new();
    let one = build_from_plan(
        &plan,
        &PriorConfig {
            threads: 1,
            ..PriorConfig::default()
        },
        &mut |f| seen.push(f),
    )
    .unwrap();
    let two = build_from_plan(
        &plan,
        &PriorConfig {
            threads: 2,
            ..PriorConfig::default()
        },
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(one, two);
    assert_eq!(seen.first(), Some(&0.0));
    assert_eq!(seen.last(), Some(&1.0));
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
}
