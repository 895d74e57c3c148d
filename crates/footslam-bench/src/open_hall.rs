//! A building with an open entrance hall, for the filter's tests and benchmarks: the conditions
//! under which a cloud used to lock onto a hypothesis a room away.
//!
//! Level 0 (4.5 m high): a 22 m x 24 m entrance hall (four pillars, a reception desk) opening
//! onto a 2 m corridor with four rooms on each side. Level 1 (3.5 m): an open-plan office
//! (rows of desk blocks) over the whole outline, with two meeting rooms: unlike level 0.
//! The walk stays on level 0: it crosses the hall back and forth, goes down the corridor into two
//! rooms and back, at 1.1-1.4 m/s with turns on the spot, one message a second from a
//! `sim::sensor` unit.

use std::f64::consts::PI;

use floorplan::{Feature, FeatureKind, FloorPlan, Level, Point2};
use footslam::NavShoeMessage;
use sim::walks::{GtpVisit, StartPose, TruePose, TrueWalk};

pub const LENGTH: f64 = 40.0;
pub const DEPTH: f64 = 24.0;
/// The hall spans x in [0, HALL_EAST].
pub const HALL_EAST: f64 = 22.0;
/// The corridor east of the hall runs between these walls.
pub const CORRIDOR: (f64, f64) = (10.0, 12.0);
const ROOM_WIDTH: f64 = 4.5;
/// The entrance in the south wall.
const ENTRANCE: (f64, f64) = (9.0, 11.0);

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Point2> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
}

struct Level0 {
    level: i32,
    out: Vec<Feature>,
}

impl Level0 {
    fn push(&mut self, id: Option<String>, kind: FeatureKind) {
        self.out.push(Feature {
            id,
            level: self.level,
            kind,
        });
    }
    fn wall(&mut self, a: Point2, b: Point2) {
        self.push(
            None,
            FeatureKind::Wall {
                line: vec![a, b],
                material: Some("concrete".into()),
            },
        );
    }
    fn door(&mut self, id: String, a: Point2, b: Point2) {
        self.push(Some(id), FeatureKind::Door { line: vec![a, b] });
    }
    /// A closed box of walls (a pillar, a desk).
    fn block(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        let r = rect(x0, y0, x1, y1);
        for w in r.windows(2) {
            self.wall(w[0], w[1]);
        }
    }
    /// A wall along y from x0 to x1 with door openings (x ranges) in it.
    fn wall_with_doors(&mut self, y: f64, x0: f64, x1: f64, doors: &[(f64, f64)], name: &str) {
        let mut at = x0;
        for (k, &(a, b)) in doors.iter().enumerate() {
            self.wall([at, y], [a, y]);
            self.door(format!("L{}-{name}-{k}", self.level), [a, y], [b, y]);
            at = b;
        }
        self.wall([at, y], [x1, y]);
    }
    fn room(&mut self, id: String, polygon: Vec<Point2>, name: &str) {
        self.push(
            Some(id),
            FeatureKind::Room {
                polygon,
                name: Some(name.into()),
                closed: false,
            },
        );
    }
}

/// The doors of the rooms on one side of the corridor: one per room, 1 m wide.
fn room_doors() -> Vec<(f64, f64)> {
    (0..4)
        .map(|i| {
            let x = HALL_EAST + ROOM_WIDTH * i as f64 + 2.0;
            (x, x + 1.0)
        })
        .collect()
}

/// The hall building (two levels that differ).
pub fn plan() -> FloorPlan {
    let mut features = ground_floor();
    features.extend(open_plan_floor());
    FloorPlan {
        name: "Open-hall test building".into(),
        georef: None,
        levels: vec![
            Level {
                level: 0,
                name: "Entrance hall".into(),
                elevation: 0.0,
                height: 4.5,
            },
            Level {
                level: 1,
                name: "Open-plan office".into(),
                elevation: 4.5,
                height: 3.5,
            },
        ],
        features,
    }
}

fn ground_floor() -> Vec<Feature> {
    let mut f = Level0 {
        level: 0,
        out: Vec::new(),
    };
    f.push(
        None,
        FeatureKind::Outline {
            polygon: rect(0.0, 0.0, LENGTH, DEPTH),
        },
    );
    f.wall_with_doors(0.0, 0.0, LENGTH, &[ENTRANCE], "entrance");
    f.wall([LENGTH, 0.0], [LENGTH, DEPTH]);
    f.wall([LENGTH, DEPTH], [0.0, DEPTH]);
    f.wall([0.0, DEPTH], [0.0, 0.0]);
    // The hall's east wall, open where the corridor begins.
    f.wall([HALL_EAST, 0.0], [HALL_EAST, CORRIDOR.0]);
    f.wall([HALL_EAST, CORRIDOR.1], [HALL_EAST, DEPTH]);
    f.wall_with_doors(CORRIDOR.0, HALL_EAST, LENGTH, &room_doors(), "S");
    f.wall_with_doors(CORRIDOR.1, HALL_EAST, LENGTH, &room_doors(), "N");
    for i in 1..4 {
        let x = HALL_EAST + ROOM_WIDTH * i as f64;
        f.wall([x, 0.0], [x, CORRIDOR.0]);
        f.wall([x, CORRIDOR.1], [x, DEPTH]);
    }
    for (x, y) in [(6.0, 6.0), (16.0, 6.0), (6.0, 18.0), (16.0, 18.0)] {
        f.block(x - 0.3, y - 0.3, x + 0.3, y + 0.3);
    }
    f.block(9.0, 14.0, 13.0, 15.0);
    f.room("L0-hall".into(), rect(0.0, 0.0, HALL_EAST, DEPTH), "Entrance hall");
    f.room(
        "L0-corridor".into(),
        rect(HALL_EAST, CORRIDOR.0, LENGTH, CORRIDOR.1),
        "Corridor",
    );
    for i in 0..4 {
        let x = HALL_EAST + ROOM_WIDTH * i as f64;
        f.room(format!("L0-S{i}"), rect(x, 0.0, x + ROOM_WIDTH, CORRIDOR.0), "Office");
        f.room(format!("L0-N{i}"), rect(x, CORRIDOR.1, x + ROOM_WIDTH, DEPTH), "Office");
    }
    f.out
}

fn open_plan_floor() -> Vec<Feature> {
    let mut f = Level0 {
        level: 1,
        out: Vec::new(),
    };
    f.push(
        None,
        FeatureKind::Outline {
            polygon: rect(0.0, 0.0, LENGTH, DEPTH),
        },
    );
    let ring = rect(0.0, 0.0, LENGTH, DEPTH);
    for w in ring.windows(2) {
        f.wall(w[0], w[1]);
    }
    // Rows of desk blocks 6 m x 1.6 m with 2.4 m aisles.
    for row in 0..4 {
        let y = 3.0 + 5.0 * row as f64;
        for col in 0..3 {
            let x = 3.0 + 8.0 * col as f64;
            f.block(x, y, x + 6.0, y + 1.6);
        }
    }
    // Two meeting rooms in the east, doors onto the open floor.
    f.wall([28.0, 0.0], [28.0, 10.0]);
    f.wall_with_doors(10.0, 28.0, LENGTH, &[(33.0, 34.0)], "meeting-S");
    f.wall([28.0, 24.0], [28.0, 14.0]);
    f.wall_with_doors(14.0, 28.0, LENGTH, &[(33.0, 34.0)], "meeting-N");
    f.room("L1-open".into(), rect(0.0, 0.0, 28.0, DEPTH), "Open-plan office");
    f.room("L1-meeting-S".into(), rect(28.0, 0.0, LENGTH, 10.0), "Meeting room");
    f.room("L1-meeting-N".into(), rect(28.0, 14.0, LENGTH, DEPTH), "Meeting room");
    f.out
}

/// The walk's corners on level 0, from the entrance.
const CORNERS: &[Point2] = &[
    [10.0, 0.8],
    [10.0, 4.0],
    [19.0, 4.0],
    [19.0, 11.0],
    [34.5, 11.0],
    [34.5, 5.0],
    [34.5, 11.0],
    [24.0, 11.0],
    [14.0, 12.0],
    [3.0, 20.0],
    [3.0, 3.0],
    [11.0, 9.0],
    [20.0, 21.0],
    [20.0, 12.0],
    [30.0, 11.0],
    [30.0, 19.0],
    [30.0, 11.0],
    [21.0, 11.0],
    [3.0, 11.0],
    [3.0, 22.0],
    [19.0, 22.0],
    [19.0, 2.0],
    [11.0, 2.0],
    [10.0, 0.8],
];

/// Turn rate on the spot, rad/s.
const TURN_RATE: f64 = 2.0;
/// Seconds standing at the entrance before walking off (the NavShoe initialises).
const START_STAND: f64 = 20.0;

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// The walk through the hall as 10 Hz true poses, `laps` times over the corners (a lap ends at
/// the entrance). Speeds are drawn per leg from `seed` (1.1-1.4 m/s).
pub fn walk(laps: usize, seed: u64) -> TrueWalk {
    let mut corners: Vec<Point2> = vec![CORNERS[0]];
    for _ in 0..laps {
        corners.extend_from_slice(&CORNERS[1..]);
    }
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let dt = 0.1;
    let mut samples = Vec::new();
    let mut t = 0.0;
    let mut heading = PI / 2.0;
    let pose = |t: f64, p: Point2, h: f64, samples: &mut Vec<TruePose>| {
        samples.push(TruePose {
            t,
            x: p[0],
            y: p[1],
            z: 0.0,
            heading: wrap(h),
            level: 0,
        })
    };
    let start = corners[0];
    while t < START_STAND {
        pose(t, start, heading, &mut samples);
        t += dt;
    }
    for leg in corners.windows(2) {
        let (a, b) = (leg[0], leg[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length = dx.hypot(dy);
        let target = dy.atan2(dx);
        // Turn on the spot to the leg's direction.
        let turn = wrap(target - heading);
        let turn_time = turn.abs() / TURN_RATE;
        let mut s = 0.0;
        while s < turn_time {
            pose(t, a, heading + turn * s / turn_time, &mut samples);
            t += dt;
            s += dt;
        }
        heading = target;
        let speed = 1.1 + 0.3 * uniform();
        let duration = length / speed;
        let mut s = 0.0;
        while s < duration {
            let f = s / duration;
            pose(t, [a[0] + f * dx, a[1] + f * dy], heading, &mut samples);
            t += dt;
            s += dt;
        }
    }
    let end = *corners.last().expect("corners");
    for _ in 0..30 {
        pose(t, end, heading, &mut samples);
        t += dt;
    }
    TrueWalk {
        name: "open-hall".into(),
        samples,
        gtp_visits: Vec::<GtpVisit>::new(),
        floors: vec![0.0, 4.5],
        start: StartPose {
            x: start[0],
            y: start[1],
            z: 0.0,
            heading: PI / 2.0,
            level: 0,
        },
    }
}

/// The true position at time `t` (the walk's 10 Hz sample at or just before it).
pub fn truth_at(walk: &TrueWalk, t: f64) -> [f64; 2] {
    let i = ((t * 10.0).round() as usize).min(walk.samples.len() - 1);
    let s = &walk.samples[i];
    [s.x, s.y]
}

/// Mean and max horizontal error of fixes `(t, x, y)` against the walk, metres.
pub fn errors(walk: &TrueWalk, fixes: impl Iterator<Item = (f64, f64, f64)>) -> (f64, f64) {
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for (t, x, y) in fixes {
        let p = truth_at(walk, t);
        let e = (x - p[0]).hypot(y - p[1]);
        sum += e;
        max = max.max(e);
        n += 1;
    }
    (sum / n.max(1) as f64, max)
}

/// The messages of an `mtw` unit of `seed` on the walk.
pub fn mtw_messages(walk: &TrueWalk, seed: u64) -> Vec<NavShoeMessage> {
    sim::sensor::SensorModel::mtw(seed).messages(walk)
}
