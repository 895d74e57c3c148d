//! Small synthetic walks for this crate's tests and benchmarks: rectangular loops and an
//! out-and-back corridor, walked at 1.3 m/s, and a straight line of new ground, seen through a drifting NavShoe (heading bias,
//! heading random walk, gyro scale error on turns, step-scale error). The full building simulator
//! with its fixed sensor models is `crates/sim`; this one only has to exercise the filter.

use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, StandardNormal};

use crate::message::{NavShoeMessage, Stairs};

/// Drift of the synthetic NavShoe.
#[derive(Clone, Copy, Debug)]
pub struct Drift {
    /// Heading bias, radians per second.
    pub bias: f64,
    /// Heading random walk, radians per square root of second.
    pub random_walk: f64,
    /// Fraction of every turn added to the heading error.
    pub gyro_scale: f64,
    /// Step-scale error (fraction).
    pub step_scale: f64,
}

impl Drift {
    /// Consumer-grade: 1.5 degrees per minute bias, 1 % gyro scale error, 2 % step scale error.
    pub fn consumer() -> Drift {
        Drift {
            bias: 1.5f64.to_radians() / 60.0,
            random_walk: 0.05f64.to_radians(),
            gyro_scale: 0.01,
            step_scale: 0.02,
        }
    }
}

/// True positions (x, y, heading) once per second and the NavShoe's messages for them.
pub struct SyntheticWalk {
    pub truth: Vec<[f64; 3]>,
    pub messages: Vec<NavShoeMessage>,
}

/// The corners of one round: a 30 x 12 m loop, then a 20 m corridor out and back.
const ROUND: [[f64; 2]; 7] = [
    [30.0, 0.0],
    [30.0, 12.0],
    [0.0, 12.0],
    [0.0, 0.0],
    [-20.0, 0.0],
    [-20.0, 0.5],
    [0.0, 0.5],
];

/// A walk of `seconds` seconds from (0, 0) heading +x, repeating `ROUND`.
pub fn corridor_and_loops(seconds: usize, drift: Drift, seed: u64) -> SyntheticWalk {
    let speed = 1.3;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut truth = Vec::with_capacity(seconds + 1);
    let (mut pos, mut heading) = ([0.0f64, 0.0f64], 0.0f64);
    let mut corner = 0;
    truth.push([pos[0], pos[1], heading]);
    while truth.len() <= seconds {
        // Walk one second toward the current corner, turning there.
        let mut left = speed;
        while left > 1e-9 {
            let target = ROUND[corner % ROUND.len()];
            let (dx, dy) = (target[0] - pos[0], target[1] - pos[1]);
            let dist = dx.hypot(dy);
            if dist <= left {
                pos = target;
                left -= dist;
                corner += 1;
            } else {
                pos = [pos[0] + dx / dist * left, pos[1] + dy / dist * left];
                left = 0.0;
            }
            if dist > 1e-9 {
                heading = dy.atan2(dx);
            }
        }
        truth.push([pos[0], pos[1], heading]);
    }
    let messages = drifted(&truth, drift, &mut rng);
    SyntheticWalk { truth, messages }
}

/// A straight walk of `seconds` seconds from (0, 0) along +x at `speed` m/s: new ground all the
/// way (the worst case for the memory of the particles' maps).
pub fn straight(seconds: usize, speed: f64, drift: Drift, seed: u64) -> SyntheticWalk {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let truth: Vec<[f64; 3]> = (0..=seconds).map(|k| [speed * k as f64, 0.0, 0.0]).collect();
    let messages = drifted(&truth, drift, &mut rng);
    SyntheticWalk { truth, messages }
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The NavShoe view of `truth`: every true step rotated by the accumulated heading error.
fn drifted(truth: &[[f64; 3]], drift: Drift, rng: &mut Xoshiro256PlusPlus) -> Vec<NavShoeMessage> {
    let (mut x, mut y, mut error) = (0.0, 0.0, 0.0f64);
    let mut out = Vec::with_capacity(truth.len());
    for (i, w) in truth.windows(2).enumerate() {
        if i == 0 {
            out.push(NavShoeMessage {
                seq: 0,
                t: 0.0,
                x,
                y,
                z: 0.0,
                heading: wrap(w[0][2]),
                stairs: Stairs::None,
            });
        }
        let turn = wrap(w[1][2] - w[0][2]);
        let noise: f64 = StandardNormal.sample(rng);
        error += drift.bias + drift.random_walk * noise + drift.gyro_scale * turn;
        let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
        let (s, c) = error.sin_cos();
        let k = 1.0 + drift.step_scale;
        x += k * (c * dx - s * dy);
        y += k * (s * dx + c * dy);
        out.push(NavShoeMessage {
            seq: i as u64 + 1,
            t: i as f64 + 1.0,
            x,
            y,
            z: 0.0,
            heading: wrap(w[1][2] + error),
            stairs: Stairs::None,
        });
    }
    out
}
