//! A building whose floors are 4.5, 3.2, 3.2 and 3.8 m high: the prior's counters lie on the layer
//! where a walker on each level is, and the filter keeps every fix on the right floor and on that
//! layer while the NavShoe's heights drift (stairs measured 5 % long or short, centimetres of
//! offset per flight, noise on the floors), over many trips up and down.

use floorplan::{Feature, FeatureKind, FloorPlan, Level, Point2};
use footslam::{FilterConfig, FootSlam, NavShoeMessage, Stairs, StartPose};
use prior::{PriorConfig, PriorFile, build_from_plan, plan_levels, read_prior, write_prior};

const HEIGHTS: [f64; 4] = [4.5, 3.2, 3.2, 3.8];

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Point2> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
}

fn elevation(level: usize) -> f64 {
    HEIGHTS[..level].iter().sum()
}

/// Four 32 m x 6 m levels. Flights 6 m long: on levels 0 and 2 along the south side (y 0..1.5)
/// climbing east from x = 22 to x = 28, on level 1 along the north side (y 4.5..6) climbing west.
fn building() -> FloorPlan {
    let mut features = Vec::new();
    let mut levels = Vec::new();
    for (l, h) in HEIGHTS.iter().enumerate() {
        let n = l as i32;
        levels.push(Level {
            level: n,
            name: format!("L{n}"),
            elevation: elevation(l),
            height: *h,
        });
        features.push(Feature {
            id: Some(format!("outline{n}")),
            level: n,
            kind: FeatureKind::Outline {
                polygon: rect(0.0, 0.0, 32.0, 6.0),
            },
        });
        features.push(Feature {
            id: Some(format!("walls{n}")),
            level: n,
            kind: FeatureKind::Wall {
                line: rect(0.0, 0.0, 32.0, 6.0),
                material: None,
            },
        });
        if l < 3 {
            let east = l % 2 == 0;
            let (y0, y1) = if east { (0.0, 1.5) } else { (4.5, 6.0) };
            let (bottom, top) = if east { (22.0, 28.0) } else { (28.0, 22.0) };
            features.push(Feature {
                id: Some(format!("stairs{n}")),
                level: n,
                kind: FeatureKind::Stairs {
                    polygon: rect(22.0, y0, 28.0, y1),
                    from_level: n,
                    to_level: n + 1,
                    bottom_edge: [[bottom, y0], [bottom, y1]],
                    top_edge: [[top, y0], [top, y1]],
                },
            });
        }
    }
    FloorPlan {
        name: "uneven floors".into(),
        georef: None,
        levels,
        features,
    }
}

/// One true sample a second: position, heading, level (None on stairs).
#[derive(Clone, Copy)]
struct Truth {
    x: f64,
    y: f64,
    z: f64,
    heading: f64,
    level: Option<usize>,
}

/// Walks straight from the last sample to (x, y) at about 1.2 m/s; on stairs z goes linearly from
/// `z0` to `z1`.
fn walk_to(out: &mut Vec<Truth>, x: f64, y: f64, climb: Option<(f64, f64)>, level: Option<usize>) {
    let last = *out.last().unwrap();
    let (dx, dy) = (x - last.x, y - last.y);
    let steps = ((dx.hypot(dy) / 1.2).ceil() as usize).max(1);
    let heading = dy.atan2(dx);
    for k in 1..=steps {
        let f = k as f64 / steps as f64;
        let z = match climb {
            Some((z0, z1)) => z0 + f * (z1 - z0),
            None => last.z,
        };
        out.push(Truth {
            x: last.x + f * dx,
            y: last.y + f * dy,
            z,
            heading,
            level: if k == steps && climb.is_some() {
                level
            } else {
                level.filter(|_| climb.is_none())
            },
        });
    }
}

/// `trips` round trips from level 0 to level 3 and back down.
fn route(trips: usize) -> Vec<Truth> {
    let mut out = vec![Truth {
        x: 2.0,
        y: 0.75,
        z: 0.0,
        heading: 0.0,
        level: Some(0),
    }];
    for _ in 0..trips {
        walk_to(&mut out, 22.0, 0.75, None, Some(0));
        walk_to(&mut out, 28.0, 0.75, Some((elevation(0), elevation(1))), Some(1));
        walk_to(&mut out, 30.5, 0.75, None, Some(1));
        walk_to(&mut out, 30.5, 5.25, None, Some(1));
        walk_to(&mut out, 28.0, 5.25, None, Some(1));
        walk_to(&mut out, 22.0, 5.25, Some((elevation(1), elevation(2))), Some(2));
        walk_to(&mut out, 19.5, 5.25, None, Some(2));
        walk_to(&mut out, 19.5, 0.75, None, Some(2));
        walk_to(&mut out, 22.0, 0.75, None, Some(2));
        walk_to(&mut out, 28.0, 0.75, Some((elevation(2), elevation(3))), Some(3));
        walk_to(&mut out, 31.0, 0.75, None, Some(3));
        // And back down the same way.
        walk_to(&mut out, 28.0, 0.75, None, Some(3));
        walk_to(&mut out, 22.0, 0.75, Some((elevation(3), elevation(2))), Some(2));
        walk_to(&mut out, 19.5, 0.75, None, Some(2));
        walk_to(&mut out, 19.5, 5.25, None, Some(2));
        walk_to(&mut out, 22.0, 5.25, None, Some(2));
        walk_to(&mut out, 28.0, 5.25, Some((elevation(2), elevation(1))), Some(1));
        walk_to(&mut out, 30.5, 5.25, None, Some(1));
        walk_to(&mut out, 30.5, 0.75, None, Some(1));
        walk_to(&mut out, 28.0, 0.75, None, Some(1));
        walk_to(&mut out, 22.0, 0.75, Some((elevation(1), elevation(0))), Some(0));
        walk_to(&mut out, 2.0, 0.75, None, Some(0));
    }
    out
}

/// The NavShoe's messages for the route: exact in the plane (the test is about heights), heights
/// that drift: every flight measured `scale` times too long, `offset` metres added per flight
/// (always upwards: the drift accumulates), noise on the floors.
fn navshoe(route: &[Truth], scale: f64, offset: f64, seed: u64) -> Vec<NavShoeMessage> {
    let mut noise = Noise(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut z = 0.0;
    let mut out: Vec<NavShoeMessage> = Vec::new();
    for (i, t) in route.iter().enumerate() {
        if i > 0 {
            let dz = t.z - route[i - 1].z;
            if dz != 0.0 {
                z += dz * scale;
                if t.level.is_some() {
                    z += offset; // the flight's offset, at its top
                }
            }
        }
        let reported = z + if t.level.is_some() { 0.015 * noise.normal() } else { 0.0 };
        let stairs = match out.last().map(|m| reported - m.z) {
            Some(d) if d > 0.1 => Stairs::Up,
            Some(d) if d < -0.1 => Stairs::Down,
            _ => Stairs::None,
        };
        out.push(NavShoeMessage {
            seq: i as u64,
            t: i as f64,
            x: t.x - route[0].x,
            y: t.y - route[0].y,
            z: reported,
            heading: t.heading,
            stairs,
        });
    }
    out
}

/// Seeded standard normal noise (xorshift and Box-Muller).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (std::f64::consts::TAU * self.uniform()).cos()
    }
}

fn start() -> StartPose {
    StartPose::exact(2.0, 0.75, 0.0, 0.0, 0)
}

fn config() -> FilterConfig {
    FilterConfig {
        particles: 300,
        seed: 5,
        sigma_heading: 0.3,
        // Floors that differ in height cannot be folded onto one another.
        floors_alike: false,
        ..FilterConfig::default()
    }
}

/// Of the fixes on a floor: how many, how many on the wrong floor, and how many of those a step
/// after arriving (the step that arrives is still a climb) not on the floor's walking layer.
fn wrong_fixes(slam: &mut FootSlam, route: &[Truth], messages: &[NavShoeMessage]) -> (usize, usize, usize) {
    let levels = slam.levels().clone();
    let grid = slam.grid();
    let (mut flat, mut wrong_floor, mut off_layer) = (0, 0, 0);
    for (i, (t, m)) in route.iter().zip(messages).enumerate() {
        let e = slam.update(m).unwrap();
        let Some(level) = t.level else { continue };
        flat += 1;
        let arrived = i > 0 && route[i - 1].z != t.z;
        if e.level != level as i32 {
            wrong_floor += 1;
        } else if !arrived && grid.layer_of(e.z) != levels.walking_layer(&grid, e.level) {
            off_layer += 1;
        }
    }
    (flat, wrong_floor, off_layer)
}

#[test]
fn the_prior_s_counters_lie_on_each_level_s_walking_layer() {
    let plan = building();
    let map = build_from_plan(&plan, &PriorConfig::default(), &mut |_| {}).unwrap();
    let grid = map.grid.unwrap();
    let levels = plan_levels(&plan).unwrap();
    for l in 0..4 {
        let layer = levels.walking_layer(&grid, l as i32);
        assert_eq!(layer, grid.layer_of(elevation(l)));
        // A walker in the middle of the floor, at the floor's elevation, is in a prism with
        // floor counters (sides only).
        let c = map.counters[&grid.prism_of([10.0, 3.0, elevation(l)])];
        assert!(c[..6].iter().sum::<f32>() > 99.0 && c[6] == 0.0, "level {l}: {c:?}");
        // Half a metre up is no floor's layer: nothing there.
        assert!(
            !map.counters
                .contains_key(&grid.prism_of([10.0, 3.0, elevation(l) + 0.5]))
        );
    }
    // Level 2's floor (7.7 m) is 5 cm under a layer boundary (7.75 m): the walker's layer, not the
    // one a uniform 3 m rule would give.
    assert_eq!(grid.layer_of(7.7), 15);
    assert_ne!(grid.layer_of(7.7), 6 * 2);
    // The prior file carries the levels' heights.
    let file = read_prior(&write_prior(&PriorFile::for_plan(&plan, map))).unwrap();
    assert_eq!(prior::levels_of(&file).unwrap(), levels);
    assert_eq!(levels.level_of(10.9), 3);
}

#[test]
fn every_fix_on_flat_ground_is_on_the_right_floor_and_layer_while_heights_drift() {
    let plan = building();
    let map = std::sync::Arc::new(build_from_plan(&plan, &PriorConfig::default(), &mut |_| {}).unwrap());
    let levels = plan_levels(&plan).unwrap();
    let route = route(6);
    // Stairs 5 % long and 5 % short, 6 cm of offset per flight: 36 flights add 2.2 m of offset,
    // more than half of any floor.
    for (scale, seed) in [(1.05, 1), (0.95, 2)] {
        let messages = navshoe(&route, scale, 0.06, seed);
        let drift = messages.last().unwrap().z;
        assert!(drift > 1.6, "the unit ends {drift:.2} m above where it started");
        for with_prior in [true, false] {
            let prior = with_prior.then(|| map.clone());
            let mut slam = FootSlam::new(config(), start(), prior).with_levels(levels.clone());
            let (flat, wrong_floor, off_layer) = wrong_fixes(&mut slam, &route, &messages);
            assert!(flat > 450, "{flat}");
            assert_eq!(
                (wrong_floor, off_layer),
                (0, 0),
                "scale {scale}, prior {with_prior}: of {flat} fixes on floors"
            );
        }
    }
}

#[test]
fn a_stairs_flag_that_contradicts_the_height_is_counted_and_the_height_decides() {
    let plan = building();
    let levels = plan_levels(&plan).unwrap();
    let route = route(1);
    let mut messages = navshoe(&route, 1.0, 0.0, 3);
    // The flag inverted on every climb, and set on ten flat messages.
    let mut inverted = 0;
    for m in messages.iter_mut() {
        m.stairs = match m.stairs {
            Stairs::Up => Stairs::Down,
            Stairs::Down => Stairs::Up,
            Stairs::None => Stairs::None,
        };
        inverted += usize::from(m.stairs != Stairs::None);
    }
    for m in messages.iter_mut().skip(3).take(10) {
        m.stairs = Stairs::Up;
    }
    let mut slam = FootSlam::new(config(), start(), None).with_levels(levels);
    let (flat, wrong_floor, off_layer) = wrong_fixes(&mut slam, &route, &messages);
    assert_eq!((wrong_floor, off_layer), (0, 0), "of {flat}");
    assert_eq!(slam.stats().stairs_contradictions, inverted as u64 + 10);
}
