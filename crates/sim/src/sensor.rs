//! NavShoe output models: what a foot-mounted INS with zero-velocity and height updates reports
//! once per second, in its own drifting frame, for a true walk.
//!
//! Error model, integrated over the 10 Hz true poses:
//! - heading error e: `de = b dt + k_g dpsi + sigma_arw dW`, with the gyro bias b itself a random
//!   walk (`db = sigma_b dW`) around its initial value, and `k_g dpsi` the gyro scale-factor
//!   error, a fraction of every turn;
//! - each true horizontal displacement d is reported as `(1 + k_s) R(e) d` plus noise growing with
//!   the distance (`sigma_p sqrt(|d|)` per axis): step-scale error and step noise;
//! - z: the height update holds z on floors (the building's floor elevations, or a known floor
//!   separation); on stairs and half landings it carries noise `sigma_z`. Units `with_height_errors`
//!   also measure every height change a few percent long or short, add a few centimetres of offset
//!   per floor and more noise while standing on a landing;
//! - the stairs flag is `up`/`down` when z changed by more than 0.1 m since the last message.
//!
//! The frame is aligned to zero position and heading at the start, as the paper did.

use crate::walks::TrueWalk;
use footslam::{NavShoeMessage, Stairs};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Sensor grades of the paper's walks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grade {
    /// Xsens MTw: consumer-grade MEMS, strong heading drift and scale error.
    Mtw,
    /// Xsens MTi-600: better gyros, much less heading drift.
    Mti600,
}

/// One sensor unit's error parameters (drawn from its grade's ranges by its seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorModel {
    pub grade: Grade,
    pub seed: u64,
    /// Initial gyro bias about the vertical, degrees per minute (signed).
    pub bias_deg_per_min: f64,
    /// Bias instability: random walk of the bias, degrees per minute per sqrt(minute).
    pub bias_walk: f64,
    /// Heading random walk, degrees per sqrt(second).
    pub heading_walk: f64,
    /// Gyro scale-factor error: fraction of every turn added to the heading error (signed).
    pub gyro_scale: f64,
    /// Step-length scale error, fraction (signed).
    pub step_scale: f64,
    /// Horizontal position noise, metres per sqrt(metre walked), per axis.
    pub step_noise: f64,
    /// Height noise on stairs and landings, metres.
    pub stairs_z_noise: f64,
    /// Floor separation known to the height update, metres (walks without floor elevations).
    pub floor_height: f64,
    /// Errors of the height itself (zero for the paper's units: `mtw`, `mti600`).
    #[serde(default)]
    pub vertical: VerticalError,
}

/// How a real unit's height is wrong: stairs measured a few percent long or short, a few
/// centimetres of offset per floor climbed, noise while standing on a half landing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VerticalError {
    /// Scale error of every height change, fraction (signed).
    pub scale: f64,
    /// Standard deviation of the offset the height update adds on reaching each floor, metres.
    pub floor_offset: f64,
    /// Height noise while standing still off a floor (on a landing), metres.
    pub landing_noise: f64,
}

/// A signed value of magnitude uniform in [lo, hi).
fn signed(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    let m = rng.random_range(lo..hi);
    if rng.random_bool(0.5) { m } else { -m }
}

impl SensorModel {
    /// An Xsens MTw: bias 0.7-1.5 deg/min, gyro scale 0.5-2 %, step scale 1-3 %.
    pub fn mtw(seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        SensorModel {
            grade: Grade::Mtw,
            seed,
            bias_deg_per_min: signed(&mut rng, 0.7, 1.5),
            bias_walk: 0.05,
            heading_walk: 0.03,
            gyro_scale: signed(&mut rng, 0.005, 0.02),
            step_scale: signed(&mut rng, 0.01, 0.03),
            step_noise: 0.02,
            stairs_z_noise: 0.02,
            floor_height: 3.0,
            vertical: VerticalError::default(),
        }
    }

    /// An Xsens MTi-600: bias 0.05-0.2 deg/min, gyro scale 0.1-0.3 %, step scale 0.3-0.8 %.
    pub fn mti600(seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        SensorModel {
            grade: Grade::Mti600,
            seed,
            bias_deg_per_min: signed(&mut rng, 0.05, 0.2),
            bias_walk: 0.01,
            heading_walk: 0.01,
            gyro_scale: signed(&mut rng, 0.001, 0.003),
            step_scale: signed(&mut rng, 0.003, 0.008),
            step_noise: 0.01,
            stairs_z_noise: 0.01,
            floor_height: 3.0,
            vertical: VerticalError::default(),
        }
    }

    /// The same unit with height errors drawn from its grade's ranges (from their own stream, so
    /// the horizontal parameters stay those of `mtw(seed)` / `mti600(seed)`): scale 1-3 % (`mtw`)
    /// or 0.5-1.5 % (`mti600`), random sign; 3 or 2 cm of offset per floor; 5 or 3 cm on landings.
    pub fn with_height_errors(mut self) -> Self {
        let mut rng = StdRng::seed_from_u64(self.seed ^ 0x4E16_47E5);
        self.vertical = match self.grade {
            Grade::Mtw => VerticalError {
                scale: signed(&mut rng, 0.01, 0.03),
                floor_offset: 0.03,
                landing_noise: 0.05,
            },
            Grade::Mti600 => VerticalError {
                scale: signed(&mut rng, 0.005, 0.015),
                floor_offset: 0.02,
                landing_noise: 0.03,
            },
        };
        self
    }

    /// The model for a grade.
    pub fn of_grade(grade: Grade, seed: u64) -> Self {
        match grade {
            Grade::Mtw => Self::mtw(seed),
            Grade::Mti600 => Self::mti600(seed),
        }
    }

    /// The unit's once-per-second messages for `walk`, seq 0 at t = 0.
    pub fn messages(&self, walk: &TrueWalk) -> Vec<NavShoeMessage> {
        let Some(s0) = walk.samples.first() else {
            return Vec::new();
        };
        // The noise stream is separate from the parameter draw, so both are reproducible.
        let mut rng = StdRng::seed_from_u64(self.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5E45_0A11);
        let mut n = move || -> f64 { rng.sample(StandardNormal) };
        let deg = PI / 180.0;
        let mut bias = self.bias_deg_per_min * deg / 60.0; // rad/s
        let bias_walk = self.bias_walk * deg / 60.0 / 60f64.sqrt(); // rad/s per sqrt(s)
        let mut err = 0.0; // heading error, rad
        let mut est = [s0.x, s0.y]; // the unit's position, still in the building frame
        let (c0, n0) = (s0.heading.cos(), s0.heading.sin());
        let mut out = Vec::new();
        let mut last_z = 0.0;
        let offsets = self.floor_offsets(walk);
        for (i, s) in walk.samples.iter().enumerate() {
            if i > 0 {
                let p = &walk.samples[i - 1];
                let dt = s.t - p.t;
                // Heading error: bias (itself wandering), scale factor on the turn, random walk.
                bias += bias_walk * dt.sqrt() * n();
                err += bias * dt
                    + self.gyro_scale * wrap(s.heading - p.heading)
                    + self.heading_walk * deg * dt.sqrt() * n();
                // The step as the unit sees it: scaled, rotated by the heading error, noisy.
                let (dx, dy) = (s.x - p.x, s.y - p.y);
                let noise = self.step_noise * dx.hypot(dy).sqrt();
                let (c, sn) = (err.cos(), err.sin());
                est[0] += (1.0 + self.step_scale) * (c * dx - sn * dy) + noise * n();
                est[1] += (1.0 + self.step_scale) * (sn * dx + c * dy) + noise * n();
            }
            if s.t + 1e-6 < out.len() as f64 {
                continue;
            }
            // A message: the unit's frame is the building frame moved to the start pose.
            let (rx, ry) = (est[0] - s0.x, est[1] - s0.y);
            let standing = i > 0 && (s.z - walk.samples[i - 1].z).abs() < 1e-9;
            let z = self.height(walk, s.z, standing, &offsets, &mut n);
            let stairs = match z - last_z {
                d if d > 0.1 => Stairs::Up,
                d if d < -0.1 => Stairs::Down,
                _ => Stairs::None,
            };
            last_z = z;
            out.push(NavShoeMessage {
                seq: out.len() as u64,
                t: out.len() as f64,
                x: c0 * rx + n0 * ry,
                y: -n0 * rx + c0 * ry,
                z,
                heading: wrap(s.heading + err - s0.heading),
                stairs,
            });
        }
        out
    }

    /// The offset of each of the walk's floors (index into `walk.floors`): zero on the start's
    /// floor, growing by a draw per floor away from it.
    fn floor_offsets(&self, walk: &TrueWalk) -> Vec<f64> {
        let sigma = self.vertical.floor_offset;
        let mut offsets = vec![0.0; walk.floors.len()];
        let Some(z0) = walk.samples.first().map(|s| s.z) else {
            return offsets;
        };
        if sigma == 0.0 {
            return offsets;
        }
        let mut rng = StdRng::seed_from_u64(self.seed ^ 0x000F_F5E7);
        let mut order: Vec<usize> = (0..walk.floors.len()).collect();
        order.sort_by(|&a, &b| walk.floors[a].total_cmp(&walk.floors[b]));
        let start = order
            .iter()
            .position(|&k| (walk.floors[k] - z0).abs() < 1e-6)
            .unwrap_or(0);
        let mut acc = 0.0;
        for &k in &order[start + 1..] {
            acc += sigma * rng.sample::<f64, _>(StandardNormal);
            offsets[k] = acc;
        }
        acc = 0.0;
        for &k in order[..start].iter().rev() {
            acc += sigma * rng.sample::<f64, _>(StandardNormal);
            offsets[k] = acc;
        }
        offsets
    }

    /// The height after the height update, relative to the start: on a floor it is the floor's
    /// height (scaled) plus that floor's offset, exact otherwise; between floors it is noisy, more
    /// so while standing on a landing. Without floor elevations, floors are `floor_height` apart.
    fn height(&self, walk: &TrueWalk, z: f64, standing: bool, offsets: &[f64], n: &mut impl FnMut() -> f64) -> f64 {
        let z0 = walk.samples.first().map_or(0.0, |s| s.z);
        let dz = z - z0;
        let v = &self.vertical;
        let floor = if walk.floors.is_empty() {
            let floors = dz / self.floor_height;
            ((floors - floors.round()).abs() < 1e-6).then(|| (floors.round() * self.floor_height, 0.0))
        } else {
            walk.floors
                .iter()
                .position(|f| (z - f).abs() < 1e-6)
                .map(|k| (walk.floors[k] - z0, offsets[k]))
        };
        match floor {
            Some((h, offset)) => (1.0 + v.scale) * h + offset,
            None => {
                // Between floors the offset is that of the nearest floor below.
                let below = walk
                    .floors
                    .iter()
                    .enumerate()
                    .filter(|(_, f)| **f <= z)
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .map_or(0.0, |(k, _)| offsets[k]);
                let mut h = (1.0 + v.scale) * dz + below + self.stairs_z_noise * n();
                if standing && v.landing_noise > 0.0 {
                    h += v.landing_noise * n();
                }
                h
            }
        }
    }
}

/// `messages` cut or stretched to `count`: past the end of the walk the unit stands where it
/// stopped, one message a second (as the load benchmark's field units do until their hour is full).
pub fn standing_until(mut messages: Vec<NavShoeMessage>, count: usize) -> Vec<NavShoeMessage> {
    messages.truncate(count);
    if let Some(last) = messages.last().cloned() {
        for k in messages.len()..count {
            messages.push(NavShoeMessage {
                seq: k as u64,
                t: k as f64,
                stairs: Stairs::None,
                ..last.clone()
            });
        }
    }
    messages
}

/// An angle in [-pi, pi).
pub fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

#[cfg(test)]
mod tests;
