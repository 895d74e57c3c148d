//! Waypoint routing through a floor plan: corridors, doors, rooms, stairwells and the outdoors.
//!
//! A route is a list of legs (moves between 3D waypoints at a gait speed, and stops). It is built
//! from the plan's own features: GTPs by name, doors and stairs by id (see `building`). Indoors
//! every leg starts and ends on the corridor centre line, the one place from which every door,
//! stairwell and GTP of a level is reachable in a straight line.

use crate::building::{FLIGHT_FOOT, FLIGHT_HEAD};
use floorplan::{FeatureKind, FloorPlan, Point2};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

pub type P3 = [f64; 3];

/// How a stretch is walked; sets the speed range and whether the walker wanders sideways.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gait {
    /// Along a corridor or outdoors: 1.1-1.6 m/s with a small lateral wander.
    Corridor,
    /// Through a door, onto a landing: 0.8-1.0 m/s, straight.
    Door,
    /// On a flight of stairs: 0.5-0.6 m/s horizontally.
    Stairs,
    /// Inside a room being scanned: 0.6-0.8 m/s.
    Room,
}

#[derive(Clone, Debug)]
pub enum Leg {
    Move {
        to: P3,
        speed: f64,
        wander: bool,
    },
    /// Standing still; `gtp` names the ground-truth point being marked.
    Stop {
        secs: f64,
        gtp: Option<String>,
    },
    /// Turning on the spot by this angle (counter-clockwise positive), radians.
    Turn {
        radians: f64,
    },
}

/// Errors in routing: the plan lacks a feature the walk needs.
#[derive(Debug, thiserror::Error)]
pub enum RouteError {
    #[error("the plan has no GTP named {0:?}")]
    NoGtp(String),
    #[error("the plan has no door with id {0:?}")]
    NoDoor(String),
    #[error("the plan has no stairs with id {0:?}")]
    NoStairs(String),
    #[error("the plan has no room with id {0:?}")]
    NoRoom(String),
    #[error("the plan has no level {0}")]
    NoLevel(i32),
}

/// A route under construction: where the walker is, and the legs so far.
pub struct Route<'a> {
    plan: &'a FloorPlan,
    rng: StdRng,
    pub start: P3,
    pos: P3,
    level: i32,
    pub legs: Vec<Leg>,
    /// Seconds the walker stands at each GTP (uniform range).
    pub gtp_stop: (f64, f64),
}

impl<'a> Route<'a> {
    /// A route starting at the named GTP.
    pub fn from_gtp(plan: &'a FloorPlan, start: &str, seed: u64) -> Result<Self, RouteError> {
        let (level, p) = plan.gtp(start).ok_or_else(|| RouteError::NoGtp(start.into()))?;
        let z = plan.level_z(level).ok_or(RouteError::NoLevel(level))?;
        let pos = [p[0], p[1], z];
        let rng = StdRng::seed_from_u64(seed);
        Ok(Route {
            plan,
            rng,
            start: pos,
            pos,
            level,
            legs: Vec::new(),
            gtp_stop: (8.0, 15.0),
        })
    }

    fn z(&self, level: i32) -> Result<f64, RouteError> {
        self.plan.level_z(level).ok_or(RouteError::NoLevel(level))
    }

    /// Walk straight to `p` (on the current level) in `gait`.
    pub fn go(&mut self, p: Point2, gait: Gait) {
        self.go3([p[0], p[1], self.pos[2]], gait);
    }

    fn go3(&mut self, to: P3, gait: Gait) {
        if (to[0] - self.pos[0]).hypot(to[1] - self.pos[1]) < 1e-6 && (to[2] - self.pos[2]).abs() < 1e-6 {
            return;
        }
        let (lo, hi) = match gait {
            Gait::Corridor => (1.1, 1.6),
            Gait::Door => (0.8, 1.0),
            Gait::Stairs => (0.5, 0.6),
            Gait::Room => (0.6, 0.8),
        };
        let speed = self.rng.random_range(lo..hi);
        self.legs.push(Leg::Move {
            to,
            speed,
            wander: gait == Gait::Corridor,
        });
        self.pos = to;
    }

    /// Stand still for a random time in `range` seconds.
    pub fn pause(&mut self, range: (f64, f64), gtp: Option<String>) {
        let secs = self.rng.random_range(range.0..range.1);
        self.legs.push(Leg::Stop { secs, gtp });
    }

    /// The corridor centre line of the current level (the y of its C1 GTP).
    fn corridor_y(&self) -> Result<f64, RouteError> {
        let name = format!("{}C1", self.level);
        self.plan.gtp(&name).map(|g| g.1[1]).ok_or(RouteError::NoGtp(name))
    }

    fn door_mid(&self, id: &str) -> Result<Point2, RouteError> {
        match self.plan.feature(id).map(|f| &f.kind) {
            Some(FeatureKind::Door { line }) if line.len() >= 2 => {
                let (a, b) = (line[0], line[line.len() - 1]);
                Ok([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])])
            }
            _ => Err(RouteError::NoDoor(id.into())),
        }
    }

    /// Along the corridor to `x`.
    fn corridor_to(&mut self, x: f64) -> Result<(), RouteError> {
        let y = self.corridor_y()?;
        self.go([x, y], Gait::Corridor);
        Ok(())
    }

    /// From the corridor through door `id` to 0.6 m beyond it; returns the door's midpoint.
    fn through_door(&mut self, id: &str) -> Result<Point2, RouteError> {
        let d = self.door_mid(id)?;
        self.corridor_to(d[0])?;
        let side = (d[1] - self.pos[1]).signum();
        self.go([d[0], d[1] + 0.6 * side], Gait::Door);
        Ok(d)
    }

    /// Back from a room or stairwell through door `id` onto the corridor centre line.
    fn back_to_corridor(&mut self, id: &str) -> Result<(), RouteError> {
        let d = self.door_mid(id)?;
        let y = self.corridor_y()?;
        let side = (d[1] - y).signum();
        self.go([d[0], d[1] + 0.6 * side], Gait::Door);
        self.go([d[0], y], Gait::Door);
        Ok(())
    }

    /// Walk to the named GTP (changing level and going in or out as needed) and mark it.
    pub fn visit(&mut self, name: &str) -> Result<(), RouteError> {
        let (level, p) = self.plan.gtp(name).ok_or_else(|| RouteError::NoGtp(name.into()))?;
        let (here_out, there_out) = (self.outdoors(self.pos_2d()), self.outdoors(p));
        match (here_out, there_out) {
            (true, true) => self.go(p, Gait::Corridor),
            (true, false) => {
                self.enter_building()?;
                self.change_level(level)?;
                self.corridor_to(p[0])?;
            }
            (false, true) => {
                self.change_level(0)?;
                self.leave_building()?;
                self.go(p, Gait::Corridor);
            }
            (false, false) => {
                self.change_level(level)?;
                self.corridor_to(p[0])?;
            }
        }
        let range = self.gtp_stop;
        self.pause(range, Some(name.into()));
        Ok(())
    }

    fn pos_2d(&self) -> Point2 {
        [self.pos[0], self.pos[1]]
    }

    /// Outside every outline of the ground floor?
    fn outdoors(&self, p: Point2) -> bool {
        !self
            .plan
            .features_on(0)
            .any(|f| matches!(&f.kind, FeatureKind::Outline { polygon } if inside(polygon, p)))
    }

    /// From outside through the entrance and the lobby onto the ground-floor corridor.
    fn enter_building(&mut self) -> Result<(), RouteError> {
        let (e, l) = (self.door_mid("L0-entrance")?, self.door_mid("L0-lobby-door")?);
        self.go([e[0], e[1] - 1.0], Gait::Corridor);
        self.pause((2.0, 4.0), None); // opening the door
        self.go([e[0], e[1] + 0.6], Gait::Door);
        self.go([l[0], l[1] - 0.6], Gait::Corridor);
        self.level = 0;
        self.back_to_corridor("L0-lobby-door")
    }

    /// From the ground-floor corridor through the lobby and out of the entrance.
    fn leave_building(&mut self) -> Result<(), RouteError> {
        let e = self.door_mid("L0-entrance")?;
        self.through_door("L0-lobby-door")?;
        self.go([e[0], e[1] + 0.6], Gait::Corridor);
        self.pause((2.0, 4.0), None);
        self.go([e[0], e[1] - 1.0], Gait::Door);
        Ok(())
    }

    /// Take the stairwell nearest along the corridor to `target`, one flight pair per level.
    pub fn change_level(&mut self, target: i32) -> Result<(), RouteError> {
        if target == self.level {
            return Ok(());
        }
        let well = self.nearest_well()?;
        let door = format!("L{}-{well}-door", self.level);
        self.through_door(&door)?;
        self.pause((1.0, 3.0), None); // the stairwell door
        while self.level != target {
            let up = target > self.level;
            let from = if up { self.level } else { self.level - 1 };
            let (bottom, top) = self.stair_edges(&format!("stairs-{well}-{from}"))?;
            let (z0, z1) = (self.z(from)?, self.z(from + 1)?);
            let landing = FLIGHT_FOOT - 0.5;
            // On the floor landing, walk to the foot of the flight we take.
            let foot = if up { bottom } else { top };
            self.go([foot[0], landing], Gait::Door);
            self.flights(bottom, top, z0, z1, up);
            self.level = if up { from + 1 } else { from };
            let arrive = if up { top } else { bottom };
            self.go([arrive[0], landing], Gait::Door);
        }
        let door = format!("L{}-{well}-door", self.level);
        let d = self.door_mid(&door)?;
        self.go([d[0], d[1] + 0.6], Gait::Door);
        self.back_to_corridor(&door)
    }

    /// Both flights of a dog-leg stair with the turn on the half landing, up or down.
    fn flights(&mut self, bottom: Point2, top: Point2, z0: f64, z1: f64, up: bool) {
        let half = 0.5 * (z0 + z1);
        let landing_y = FLIGHT_HEAD + 0.9;
        let mut path = vec![
            [bottom[0], bottom[1], z0],
            [bottom[0], FLIGHT_HEAD, half],
            [bottom[0], landing_y, half],
            [top[0], landing_y, half],
            [top[0], FLIGHT_HEAD, half],
            [top[0], top[1], z1],
        ];
        if !up {
            path.reverse();
        }
        for p in path {
            self.go3(p, Gait::Stairs);
        }
    }

    /// Midpoints of the bottom and top edges of the stairs `id`.
    fn stair_edges(&self, id: &str) -> Result<(Point2, Point2), RouteError> {
        match self.plan.feature(id).map(|f| &f.kind) {
            Some(FeatureKind::Stairs {
                bottom_edge: b,
                top_edge: t,
                ..
            }) => {
                let mid = |e: &[Point2; 2]| [0.5 * (e[0][0] + e[1][0]), 0.5 * (e[0][1] + e[1][1])];
                Ok((mid(b), mid(t)))
            }
            _ => Err(RouteError::NoStairs(id.into())),
        }
    }

    /// W or E, whichever stairwell door is nearer along the corridor.
    fn nearest_well(&self) -> Result<char, RouteError> {
        let w = self.door_mid(&format!("L{}-W-door", self.level))?;
        let e = self.door_mid(&format!("L{}-E-door", self.level))?;
        Ok(if (w[0] - self.pos[0]).abs() <= (e[0] - self.pos[0]).abs() {
            'W'
        } else {
            'E'
        })
    }

    /// Enter room `id` (on the current level), walk once round it slowly, wait for the scanner
    /// and come back to the corridor.
    pub fn scan_room(&mut self, id: &str, wait: (f64, f64)) -> Result<(), RouteError> {
        let ring = match self.plan.feature(id).map(|f| &f.kind) {
            Some(FeatureKind::Room { polygon, .. }) => polygon.clone(),
            _ => return Err(RouteError::NoRoom(id.into())),
        };
        let door = format!("{id}-door");
        self.through_door(&door)?;
        // Once round the room, 0.8 m inside its walls (rooms are rectangles).
        let (x0, x1) = ring
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
        let (y0, y1) = ring
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[1]), a.1.max(p[1])));
        let (x0, x1, y0, y1) = (x0 + 0.8, x1 - 0.8, y0 + 0.8, y1 - 0.8);
        let entry = self.pos_2d();
        let near_y = if (entry[1] - y0).abs() < (entry[1] - y1).abs() {
            y0
        } else {
            y1
        };
        let far_y = if near_y == y0 { y1 } else { y0 };
        let start = [entry[0].clamp(x0, x1), near_y];
        self.go(start, Gait::Room);
        for p in [[x1, near_y], [x1, far_y], [x0, far_y], [x0, near_y], start] {
            self.go(p, Gait::Room);
        }
        self.pause(wait, None);
        self.go(entry, Gait::Room);
        self.back_to_corridor(&door)
    }
}

/// Is `p` inside the closed ring (even-odd rule)?
pub fn inside(ring: &[Point2], p: Point2) -> bool {
    let mut odd = false;
    for w in ring.windows(2) {
        let (a, b) = (w[0], w[1]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                odd = !odd;
            }
        }
    }
    odd
}
