//! The paper's two ground-truth walks (section 3.3) through the office building, sampled at 10 Hz.
//!
//! A walk is a GTP sequence; `route` turns it into legs through the plan's doors and stairs, and
//! `sample` turns the legs into poses: constant speed per leg, a small lateral wander on corridor
//! legs, turns on the spot (about 120 deg/s) wherever the direction changes by more than 60 deg,
//! reversals mostly to the left, and stops at every GTP.

use crate::route::{Leg, P3, Route, RouteError};
use floorplan::FloorPlan;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Sampling rate of the true poses, Hz.
pub const RATE_HZ: f64 = 10.0;

/// One true pose of the foot. `heading` is radians counter-clockwise from the building x axis,
/// in [-pi, pi]; `level` is the level whose floor is at or below the foot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruePose {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub heading: f64,
    pub level: i32,
}

/// The walker marking a ground-truth point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GtpVisit {
    pub t: f64,
    pub name: String,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// The known start pose (what `lantern track --start` takes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartPose {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub heading: f64,
    pub level: i32,
}

impl StartPose {
    /// The filter's start pose: this pose, known exactly (no spread in position or heading).
    pub fn exact(&self) -> footslam::StartPose {
        footslam::StartPose {
            x: self.x,
            y: self.y,
            z: self.z,
            heading: self.heading,
            level: self.level,
            sigma_xy: 0.0,
            sigma_heading: 0.0,
        }
    }

    /// A point of the unit's own frame (aligned at this start pose) in the building frame.
    pub fn to_building(&self, x: f64, y: f64) -> [f64; 2] {
        let (c, s) = (self.heading.cos(), self.heading.sin());
        [self.x + c * x - s * y, self.y + s * x + c * y]
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueWalk {
    pub name: String,
    pub samples: Vec<TruePose>,
    pub gtp_visits: Vec<GtpVisit>,
    pub start: StartPose,
    /// Floor elevations of the building's levels (the height update holds z on a floor); empty
    /// for walks made without a plan.
    #[serde(default)]
    pub floors: Vec<f64>,
}

impl TrueWalk {
    /// The true pose at time `t` (seconds from the start): the nearest sample, the last one after
    /// the walk's end; None for a walk without samples.
    pub fn sample_at(&self, t: f64) -> Option<&TruePose> {
        let k = ((t * RATE_HZ).round().max(0.0) as usize).min(self.samples.len().saturating_sub(1));
        self.samples.get(k)
    }

    /// Horizontal distance walked, metres.
    pub fn distance(&self) -> f64 {
        self.samples
            .windows(2)
            .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
            .sum()
    }

    /// Duration, seconds.
    pub fn duration(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t)
    }
}

/// The short walk: all six floors, ending on level 3 (25.8 min, 0.78 km in the paper).
pub const SHORT: &[&str] = &[
    "S1", "A1", "0M1", "0C1", "0M1", "0M2", "0C2", "-1M1", "1C1", "1M1", "1C2", "2C2", "2M2", "2C1", "3C1", "3M1",
    "3C2", "4C2", "4M1", "4C1", "3M1",
];

/// The long walk: as the short one, then back down and out to S1 (54.2 min, 1.3 km).
pub const LONG: &[&str] = &[
    "S1", "A2", "A1", "0M1", "0C1", "0M1", "0M2", "0C2", "-1M1", "1C1", "1M1", "1C2", "2C2", "2M2", "2C1", "3C1",
    "3M1", "3C2", "4C2", "4M1", "4C1", "3M1", "2M1", "1M1", "A1", "A2", "S1",
];

/// Rooms scanned on the long walk, entered on the way to the GTP they precede.
const LONG_ROOMS: &[(&str, &[&str])] = &[
    ("1M1", &["L1-S02"]),
    ("1C2", &["L1-N05", "L1-N07"]),
    ("2M2", &["L2-N08", "L2-S09"]),
    ("2C1", &["L2-S04", "L2-N01"]),
];

/// Standing still at the start while the NavShoe initialises, seconds.
const START_STAND: (f64, f64) = (20.0, 30.0);

/// The short walk through the office building.
pub fn short_walk(plan: &FloorPlan) -> Result<TrueWalk, RouteError> {
    let mut route = Route::from_gtp(plan, SHORT[0], 1)?;
    route.gtp_stop = (30.0, 60.0);
    route.pause(START_STAND, Some(SHORT[0].into()));
    for name in &SHORT[1..] {
        route.visit(name)?;
    }
    Ok(sample("short", plan, route.start, &route.legs, 11))
}

/// The long walk through the office building, scanning seven rooms on levels 1 and 2.
pub fn long_walk(plan: &FloorPlan) -> Result<TrueWalk, RouteError> {
    let route = long_route(plan)?;
    Ok(sample("long", plan, route.start, &route.legs, 12))
}

/// More than an hour in the building (about 80 min): the long walk, then from S1 the short walk's
/// round over all six floors again. What "after 60 minutes of walking" means for the engine's
/// benchmarks in a real building (the long walk alone ends at 54 min).
pub fn hour_walk(plan: &FloorPlan) -> Result<TrueWalk, RouteError> {
    let mut route = long_route(plan)?;
    for name in &SHORT[1..] {
        route.visit(name)?;
    }
    Ok(sample("hour", plan, route.start, &route.legs, 13))
}

/// The route of [`long_walk`].
fn long_route(plan: &FloorPlan) -> Result<Route<'_>, RouteError> {
    let mut route = Route::from_gtp(plan, LONG[0], 2)?;
    route.gtp_stop = (30.0, 60.0);
    route.pause(START_STAND, Some(LONG[0].into()));
    let mut scanned = [false; 4];
    for (i, name) in LONG[1..].iter().enumerate() {
        // Rooms on levels 1 and 2 are scanned on the first pass only (i < 20).
        if let Some(k) = LONG_ROOMS
            .iter()
            .position(|r| r.0 == *name)
            .filter(|&k| i < 20 && !scanned[k])
        {
            scanned[k] = true;
            for room in LONG_ROOMS[k].1 {
                route.scan_room(room, (80.0, 160.0))?;
            }
        }
        route.visit(name)?;
    }
    Ok(route)
}

/// Turn rate on the spot, rad/s.
const TURN_RATE: f64 = 120.0 * PI / 180.0;
/// Direction changes above this are turned on the spot.
const TURN_ON_SPOT: f64 = 60.0 * PI / 180.0;
/// Probability that a reversal is turned to the left (counter-clockwise).
const LEFT_REVERSAL: f64 = 0.8;

/// A piece of the timeline: moving along a leg, or standing (possibly turning).
enum Piece {
    Move {
        from: P3,
        to: P3,
        dur: f64,
        wander: Wander,
    },
    Stand {
        at: P3,
        h0: f64,
        h1: f64,
        dur: f64,
        gtp: Option<String>,
    },
}

/// Lateral offset along a corridor leg: two sines under a half-sine envelope, zero at both ends.
struct Wander {
    amp: f64,
    phase: [f64; 2],
    wavelength: [f64; 2],
}

impl Wander {
    fn offset(&self, s: f64, len: f64) -> f64 {
        if self.amp == 0.0 || len < 4.0 {
            return 0.0;
        }
        let envelope = (PI * s / len).sin();
        let wave = 0.6 * (2.0 * PI * s / self.wavelength[0] + self.phase[0]).sin()
            + 0.4 * (2.0 * PI * s / self.wavelength[1] + self.phase[1]).sin();
        self.amp * envelope * wave
    }
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// Lay the legs out in time (inserting turns), then sample the poses at `RATE_HZ`.
pub(crate) fn sample(name: &str, plan: &FloorPlan, start: P3, legs: &[Leg], seed: u64) -> TrueWalk {
    let mut rng = StdRng::seed_from_u64(seed);
    let pieces = timeline(start, legs, &mut rng);
    let level_of = |z: f64| plan.level_at_z(z).unwrap_or(0);
    let mut samples = Vec::new();
    let mut gtp_visits = Vec::new();
    let dt = 1.0 / RATE_HZ;
    let mut t0 = 0.0;
    let mut k = 0u64;
    for piece in &pieces {
        let dur = match piece {
            Piece::Move { dur, .. } | Piece::Stand { dur, .. } => *dur,
        };
        if let Piece::Stand { at, gtp: Some(g), .. } = piece {
            gtp_visits.push(GtpVisit {
                t: t0,
                name: g.clone(),
                x: at[0],
                y: at[1],
                z: at[2],
            });
        }
        // Every sample time that falls inside this piece.
        while (k as f64) * dt < t0 + dur {
            let t = k as f64 * dt;
            let (p, h) = pose_in(piece, t - t0);
            samples.push(TruePose {
                t,
                x: p[0],
                y: p[1],
                z: p[2],
                heading: wrap(h),
                level: level_of(p[2]),
            });
            k += 1;
        }
        t0 += dur;
    }
    let (p, h) = pieces
        .last()
        .map_or((start, 0.0), |piece| pose_in(piece, f64::INFINITY));
    samples.push(TruePose {
        t: k as f64 * dt,
        x: p[0],
        y: p[1],
        z: p[2],
        heading: wrap(h),
        level: level_of(p[2]),
    });
    let s0 = &samples[0];
    let start = StartPose {
        x: s0.x,
        y: s0.y,
        z: s0.z,
        heading: s0.heading,
        level: s0.level,
    };
    TrueWalk {
        name: name.into(),
        samples,
        gtp_visits,
        start,
        floors: plan.levels.iter().map(|l| l.elevation).collect(),
    }
}

/// Pose at time `tau` into a piece (clamped to its end).
fn pose_in(piece: &Piece, tau: f64) -> (P3, f64) {
    match piece {
        Piece::Stand { at, h0, h1, dur, .. } => {
            let f = if *dur > 0.0 { (tau / dur).clamp(0.0, 1.0) } else { 1.0 };
            (*at, h0 + f * (h1 - h0))
        }
        Piece::Move { from, to, dur, wander } => {
            let f = (tau / dur).clamp(0.0, 1.0);
            let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
            let len = dx.hypot(dy);
            let (ux, uy) = if len > 1e-9 { (dx / len, dy / len) } else { (0.0, 0.0) };
            let at = |f: f64| {
                let off = wander.offset(f * len, len);
                [from[0] + f * dx - uy * off, from[1] + f * dy + ux * off]
            };
            let p = at(f);
            // Heading along the wandering path, from a short central difference.
            let e = (0.05 / len).min(0.5);
            let (a, b) = (at((f - e).max(0.0)), at((f + e).min(1.0)));
            let h = (b[1] - a[1]).atan2(b[0] - a[0]);
            ([p[0], p[1], from[2] + f * (to[2] - from[2])], h)
        }
    }
}

/// Durations for the legs, with turns on the spot between moves whose directions differ.
fn timeline(start: P3, legs: &[Leg], rng: &mut StdRng) -> Vec<Piece> {
    let mut out = Vec::new();
    let mut pos = start;
    // The walker starts facing the way of the first move.
    let mut heading: Option<f64> = legs.iter().find_map(|leg| match leg {
        Leg::Move { to, .. } => Some((to[1] - pos[1]).atan2(to[0] - pos[0])),
        Leg::Stop { .. } | Leg::Turn { .. } => None,
    });
    for leg in legs {
        match leg {
            Leg::Turn { radians } => {
                let h = heading.unwrap_or(0.0);
                out.push(Piece::Stand {
                    at: pos,
                    h0: h,
                    h1: h + radians,
                    dur: radians.abs() / TURN_RATE,
                    gtp: None,
                });
                heading = Some(h + radians);
            }
            Leg::Stop { secs, gtp } => {
                let h = heading.unwrap_or(0.0);
                out.push(Piece::Stand {
                    at: pos,
                    h0: h,
                    h1: h,
                    dur: *secs,
                    gtp: gtp.clone(),
                });
            }
            Leg::Move { to, speed, wander } => {
                let len = (to[0] - pos[0]).hypot(to[1] - pos[1]);
                let h1 = (to[1] - pos[1]).atan2(to[0] - pos[0]);
                if let Some(h0) = heading {
                    let mut turn = wrap(h1 - h0);
                    // A reversal: most people turn round to the same side.
                    if turn.abs() > 170f64.to_radians() {
                        turn = if rng.random_bool(LEFT_REVERSAL) {
                            turn.abs()
                        } else {
                            -turn.abs()
                        };
                    }
                    if turn.abs() > TURN_ON_SPOT {
                        out.push(Piece::Stand {
                            at: pos,
                            h0,
                            h1: h0 + turn,
                            dur: turn.abs() / TURN_RATE,
                            gtp: None,
                        });
                    }
                }
                let amp = if *wander { rng.random_range(0.1..0.3) } else { 0.0 };
                let wander = Wander {
                    amp,
                    phase: [rng.random_range(0.0..2.0 * PI), rng.random_range(0.0..2.0 * PI)],
                    wavelength: [rng.random_range(6.0..12.0), rng.random_range(15.0..30.0)],
                };
                out.push(Piece::Move {
                    from: pos,
                    to: *to,
                    dur: len / speed,
                    wander,
                });
                pos = *to;
                heading = Some(h1);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests;
