//! The walks against the plan: sequence, gait, timing, and never through a wall.

use super::*;
use crate::building::office;
use crate::route::inside;
use floorplan::{FeatureKind, Point2};

fn walks() -> (FloorPlan, Vec<TrueWalk>) {
    let plan = office();
    let w = vec![short_walk(&plan).unwrap(), long_walk(&plan).unwrap()];
    (plan, w)
}

#[test]
fn gtp_sequences_are_the_papers() {
    let (plan, w) = walks();
    for (walk, seq) in w.iter().zip([SHORT, LONG]) {
        let names: Vec<&str> = walk.gtp_visits.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, seq);
        for v in &walk.gtp_visits {
            // The walker stands on the GTP, at its level's floor height.
            let (level, p) = plan.gtp(&v.name).unwrap();
            assert!((v.x - p[0]).abs() < 1e-9 && (v.y - p[1]).abs() < 1e-9, "{}", v.name);
            assert_eq!(v.z, plan.level_z(level).unwrap());
            let s = walk.samples.iter().find(|s| s.t >= v.t).unwrap();
            assert!(
                (s.x - v.x).hypot(s.y - v.y) < 1e-6 && s.level == level,
                "{} at {}",
                v.name,
                v.t
            );
        }
    }
}

#[test]
fn durations_and_distances_near_the_papers() {
    let (_, w) = walks();
    let (short, long) = (&w[0], &w[1]);
    for walk in [short, long] {
        eprintln!(
            "{}: {:.1} min, {:.0} m",
            walk.name,
            walk.duration() / 60.0,
            walk.distance()
        );
    }
    assert!(
        (24.0..28.0).contains(&(short.duration() / 60.0)),
        "{}",
        short.duration() / 60.0
    );
    assert!(
        (51.0..57.0).contains(&(long.duration() / 60.0)),
        "{}",
        long.duration() / 60.0
    );
    assert!((600.0..800.0).contains(&short.distance()), "{}", short.distance());
    assert!((1000.0..1300.0).contains(&long.distance()), "{}", long.distance());
    assert_eq!(
        short.start,
        StartPose {
            x: 20.0,
            y: -18.0,
            z: 0.0,
            heading: short.samples[0].heading,
            level: 0
        }
    );
}

#[test]
fn gait_10_hz_with_walking_speeds() {
    let (_, w) = walks();
    for walk in &w {
        let mut fast = 0usize;
        let mut corridor_time = 0.0;
        for p in walk.samples.windows(2) {
            assert!((p[1].t - p[0].t - 0.1).abs() < 1e-9);
            let v = (p[1].x - p[0].x).hypot(p[1].y - p[0].y) / 0.1;
            assert!(v < 1.75, "{:.2} m/s at t = {}", v, p[0].t);
            fast += usize::from(v > 1.1);
            corridor_time += if (1.1..1.75).contains(&v) { 0.1 } else { 0.0 };
            if v > 0.3 {
                // Heading follows the motion.
                let h = (p[1].y - p[0].y).atan2(p[1].x - p[0].x);
                assert!(
                    wrap(h - p[1].heading).abs() < 0.2,
                    "heading off by {} at {}",
                    wrap(h - p[1].heading),
                    p[0].t
                );
            }
        }
        assert!(
            fast > 0 && corridor_time > 300.0,
            "{} s at corridor speed",
            corridor_time
        );
    }
}

/// Do segments ab and cd cross (touching counts)?
fn crosses(a: Point2, b: Point2, c: Point2, d: Point2) -> bool {
    let orient = |p: Point2, q: Point2, r: Point2| (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0 && (d1 != 0.0 || d2 != 0.0)
}

#[test]
fn no_walk_crosses_a_wall_or_enters_a_closed_room() {
    let (plan, w) = walks();
    for walk in &w {
        for p in walk.samples.windows(2) {
            let (a, b) = ([p[0].x, p[0].y], [p[1].x, p[1].y]);
            for f in plan.features_on(p[0].level) {
                match &f.kind {
                    FeatureKind::Wall { line, .. } => {
                        for wall in line.windows(2) {
                            assert!(
                                !crosses(a, b, wall[0], wall[1]),
                                "{} crosses wall {:?} at t = {}",
                                walk.name,
                                wall,
                                p[0].t
                            );
                        }
                    }
                    FeatureKind::Room {
                        polygon, closed: true, ..
                    }
                    | FeatureKind::NotAllowed { polygon } => {
                        assert!(!inside(polygon, b), "{} in {:?} at t = {}", walk.name, f.id, p[1].t);
                    }
                    _ => {}
                }
            }
        }
    }
}

#[test]
fn height_changes_only_on_stairs_and_every_level_is_visited() {
    let (plan, w) = walks();
    let stairs: Vec<(i32, Vec<Point2>)> = plan
        .features
        .iter()
        .filter_map(|f| match &f.kind {
            FeatureKind::Stairs { polygon, .. } => Some((f.level, polygon.clone())),
            _ => None,
        })
        .collect();
    for walk in &w {
        for p in walk.samples.windows(2) {
            if (p[1].z - p[0].z).abs() > 1e-9 {
                // One end of the 0.1 s step is on the flight (the other may be just off it).
                let low = p[0].level.min(p[1].level);
                let on_flight = |s: &TruePose| stairs.iter().any(|(l, poly)| *l == low && inside(poly, [s.x, s.y]));
                let on = on_flight(&p[0]) || on_flight(&p[1]);
                assert!(
                    on,
                    "z changes off the stairs at t = {} ({}, {})",
                    p[0].t, p[1].x, p[1].y
                );
            }
        }
        let mut levels: Vec<i32> = walk.samples.iter().map(|s| s.level).collect();
        levels.dedup();
        levels.sort();
        levels.dedup();
        assert_eq!(levels, vec![-1, 0, 1, 2, 3, 4]);
    }
}

#[test]
fn long_walk_scans_rooms_on_levels_1_and_2() {
    let (plan, w) = walks();
    let rooms: Vec<&str> = ["L1-S02", "L1-N05", "L1-N07", "L2-N08", "L2-S09", "L2-S04", "L2-N01"].into();
    for id in rooms {
        let f = plan.feature(id).unwrap();
        let FeatureKind::Room { polygon, .. } = &f.kind else {
            panic!("{id} is a room")
        };
        let inside_long = w[1]
            .samples
            .iter()
            .filter(|s| s.level == f.level && inside(polygon, [s.x, s.y]))
            .count();
        let inside_short = w[0]
            .samples
            .iter()
            .filter(|s| s.level == f.level && inside(polygon, [s.x, s.y]))
            .count();
        assert!(inside_long > 600, "{id}: {inside_long} samples");
        assert_eq!(inside_short, 0, "{id}");
    }
}

#[test]
fn the_wall_check_sees_a_wall() {
    // Straight from the corridor into the office next to a door: through the corridor wall.
    let plan = office();
    let walls: Vec<Vec<Point2>> = plan
        .features_on(1)
        .filter_map(|f| match &f.kind {
            FeatureKind::Wall { line, .. } => Some(line.clone()),
            _ => None,
        })
        .collect();
    let hits = |a: Point2, b: Point2| walls.iter().any(|l| l.windows(2).any(|w| crosses(a, b, w[0], w[1])));
    assert!(hits([12.0, 8.0], [12.0, 5.0]));
    assert!(!hits([14.0, 8.0], [14.0, 5.0]), "through the door of L1-S02");
}

#[test]
fn the_exact_start_pose_has_no_spread() {
    let (_, w) = walks();
    let (s, f) = (&w[0].start, w[0].start.exact());
    assert_eq!((f.x, f.y, f.z, f.heading, f.level), (20.0, -18.0, 0.0, s.heading, 0));
    assert_eq!((f.sigma_xy, f.sigma_heading), (0.0, 0.0));
}

#[test]
fn the_hour_walk_is_the_long_walk_then_the_short_round_again() {
    let plan = office();
    let (long, hour) = (long_walk(&plan).unwrap(), hour_walk(&plan).unwrap());
    let names: Vec<&str> = hour.gtp_visits.iter().map(|v| v.name.as_str()).collect();
    let expected: Vec<&str> = LONG.iter().chain(&SHORT[1..]).copied().collect();
    assert_eq!(names, expected);
    assert!(
        hour.duration() > 70.0 * 60.0 && hour.duration() < 95.0 * 60.0,
        "{} min",
        hour.duration() / 60.0
    );
    assert!(hour.distance() > long.distance() + 500.0, "{} m", hour.distance());
    assert_eq!(hour.start, long.start);
}
