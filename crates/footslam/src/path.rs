//! The non-real-time path, rebuilt from a particle's kept poses.
//!
//! A particle keeps one pose every [`crate::FilterConfig::history_every`] messages in which the
//! unit moved, not one per message: the poses of ten thousand diverging lines are most of a
//! filter's memory otherwise (and a unit standing still adds none).
//! Between two kept poses the path is what the particle itself did, replayed: the NavShoe's own
//! steps, turned by the particle's heading offset (which drifts with its own gyro scale error)
//! and stretched by its own step-scale error. Only the noise the particle drew on the way is
//! unknown, and its most likely value given both ends is a bridge: the mismatch at the far end
//! spread over the steps in proportion to how much noise each step could add (distance walked for
//! the position, time and turning for the heading). Kept poses are reproduced exactly; in
//! between the path is within centimetres of the particle's own poses (see the tests).

use crate::ancestry::Pose;
use crate::message::NavShoeMessage;
use crate::particle::{MotionNoise, Step, StepNoise};

/// A pose of the rebuilt path: building frame, heading in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rebuilt {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub heading: f64,
}

/// The constant odometry errors of one particle's line (drawn at the start, inherited at
/// resampling, never changed).
#[derive(Clone, Copy, Debug)]
pub struct LineErrors {
    pub scale: f64,
    pub gyro_scale: f64,
}

pub(crate) fn wrap_angle(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// One pose per input: `kept[k]` is the pose at input `kept_at[k]` (ascending, the first 0),
/// `last` the pose at the last input (the particle as it is now).
pub fn rebuild(
    kept: &[Pose],
    kept_at: &[u32],
    last: Rebuilt,
    inputs: &[NavShoeMessage],
    errors: LineErrors,
    noise: &MotionNoise,
) -> Vec<Rebuilt> {
    let Some(end) = inputs.len().checked_sub(1) else {
        return Vec::new();
    };
    // The anchors: every kept pose, and the last pose unless it was kept.
    let mut anchors: Vec<(usize, Rebuilt)> = kept_at
        .iter()
        .zip(kept)
        .map(|(&i, p)| (i as usize, widen(p)))
        .filter(|(i, _)| *i < end)
        .collect();
    anchors.push((end, last));
    let mut out = Vec::with_capacity(inputs.len());
    out.push(anchors[0].1);
    for pair in anchors.windows(2) {
        let ((a, from), (b, to)) = (pair[0], pair[1]);
        out.extend(bridge(from, to, &inputs[a..=b], errors, noise));
    }
    out
}

fn widen(p: &Pose) -> Rebuilt {
    Rebuilt {
        x: p.x as f64,
        y: p.y as f64,
        z: p.z as f64,
        heading: p.heading as f64,
    }
}

/// The poses after `from` up to and including `to`, over the inputs `span` (the first is the
/// input of `from`, the last that of `to`).
fn bridge(
    from: Rebuilt,
    to: Rebuilt,
    span: &[NavShoeMessage],
    errors: LineErrors,
    noise: &MotionNoise,
) -> Vec<Rebuilt> {
    let first = &span[0];
    let steps: Vec<Step> = span.windows(2).map(|w| Step::between(&w[0], &w[1])).collect();
    let noises: Vec<StepNoise> = steps.iter().map(|s| StepNoise::new(s, noise)).collect();
    // 1. The heading offset as the particle's own gyro error carried it, bridged to the far end
    //    by the random walk each step could add.
    let mut offset = wrap_angle(from.heading - first.heading);
    let mut offsets: Vec<f64> = steps
        .iter()
        .map(|step| {
            offset += errors.gyro_scale * step.dheading;
            offset
        })
        .collect();
    let offset_to = wrap_angle(to.heading - span[span.len() - 1].heading);
    let offset_miss = wrap_angle(offset_to - offset);
    let offset_shares = shares(noises.iter().map(|n| n.heading.powi(2)));
    for (o, f) in offsets.iter_mut().zip(&offset_shares) {
        *o += offset_miss * f;
    }
    // 2. The NavShoe steps as the particle turned and stretched them.
    let k = 1.0 + errors.scale;
    let (mut x, mut y) = (from.x, from.y);
    let points: Vec<(f64, f64)> = steps
        .iter()
        .zip(&offsets)
        .map(|(step, offset)| {
            let (sin, cos) = offset.sin_cos();
            x += k * (cos * step.dx - sin * step.dy);
            y += k * (sin * step.dx + cos * step.dy);
            (x, y)
        })
        .collect();
    // 3. The mismatch at the far end spread by the position noise each step could add.
    let (miss_x, miss_y) = (to.x - x, to.y - y);
    let blur_shares = shares(noises.iter().map(|n| n.blur.powi(2)));
    points
        .iter()
        .zip(&blur_shares)
        .zip(&offsets)
        .zip(&span[1..])
        .map(|(((&(x, y), &f), &offset), input)| Rebuilt {
            x: x + miss_x * f,
            y: y + miss_y * f,
            z: from.z + (input.z - first.z),
            heading: wrap_angle(input.heading + offset),
        })
        .collect()
}

/// For each step, the fraction of the total variance built up by its end (by step count when no
/// step adds any): the bridge's share of the mismatch at that step. The last share is 1.
fn shares(variances: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut cumulative: Vec<f64> = variances
        .scan(0.0, |sum, v| {
            *sum += v;
            Some(*sum)
        })
        .collect();
    let (n, total) = (cumulative.len(), cumulative.last().copied().unwrap_or(0.0));
    for (i, c) in cumulative.iter_mut().enumerate() {
        *c = if total > 0.0 {
            *c / total
        } else {
            (i + 1) as f64 / n as f64
        };
    }
    cumulative
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(seq: u64, x: f64, y: f64, heading: f64) -> NavShoeMessage {
        NavShoeMessage {
            seq,
            t: seq as f64,
            x,
            y,
            z: 0.1 * seq as f64,
            heading,
            stairs: Default::default(),
        }
    }

    const NO_ERRORS: LineErrors = LineErrors {
        scale: 0.0,
        gyro_scale: 0.0,
    };

    /// A pose as the history store keeps it.
    fn kept(p: Rebuilt) -> Pose {
        Pose {
            x: p.x as f32,
            y: p.y as f32,
            z: p.z as f32,
            heading: p.heading as f32,
        }
    }

    const NOISE: MotionNoise = MotionNoise {
        heading_per_sqrt_s: 0.01,
        turn: 0.02,
        step_per_sqrt_m: 0.03,
    };

    #[test]
    fn a_line_without_noise_is_rebuilt_exactly_between_its_kept_poses() {
        // A NavShoe walking east at 1 m/s, turned 90 degrees by the particle's offset and 2 %
        // longer: the particle walked north, 1.02 m per step, and its z follows the NavShoe's.
        let inputs: Vec<NavShoeMessage> = (0..10).map(|i| input(i, i as f64, 0.0, 0.0)).collect();
        let offset = std::f64::consts::FRAC_PI_2;
        let truth = |i: usize| Rebuilt {
            x: 5.0,
            y: 1.02 * i as f64,
            z: 7.0 + 0.1 * i as f64,
            heading: offset,
        };
        let poses: Vec<Pose> = (0..10).step_by(4).map(|i| kept(truth(i))).collect();
        let errors = LineErrors {
            scale: 0.02,
            ..NO_ERRORS
        };
        let path = rebuild(&poses, &[0, 4, 8], truth(9), &inputs, errors, &NOISE);
        assert_eq!(path.len(), 10);
        for (i, p) in path.iter().enumerate() {
            let t = truth(i);
            assert!(
                (p.x - t.x).abs() < 1e-5 && (p.y - t.y).abs() < 1e-5,
                "{i}: {p:?} vs {t:?}"
            );
            assert!(
                (p.z - t.z).abs() < 1e-5 && (p.heading - t.heading).abs() < 1e-6,
                "{i}: {p:?}"
            );
        }
    }

    #[test]
    fn the_mismatch_at_the_far_end_is_spread_by_distance_walked() {
        // Two steps of 1 m, then a stop: a 0.3 m mismatch at the end lands on the walked steps
        // only (a standing foot adds no position noise).
        let inputs = [
            input(0, 0.0, 0.0, 0.0),
            input(1, 1.0, 0.0, 0.0),
            input(2, 2.0, 0.0, 0.0),
            input(3, 2.0, 0.0, 0.0),
        ];
        let to = Rebuilt {
            x: 2.0,
            y: 0.3,
            z: 0.3,
            heading: 0.0,
        };
        let start = Rebuilt { x: 0.0, y: 0.0, ..to };
        let path = rebuild(&[kept(start)], &[0], to, &inputs, NO_ERRORS, &NOISE);
        let ys: Vec<f64> = path.iter().map(|p| p.y).collect();
        assert!((ys[1] - 0.15).abs() < 1e-9 && (ys[2] - 0.3).abs() < 1e-9, "{ys:?}");
        assert_eq!(path[3].y, 0.3);
    }

    #[test]
    fn no_inputs_no_path_and_one_input_is_the_last_pose() {
        let last = Rebuilt {
            x: 1.0,
            y: 2.0,
            z: 3.0,
            heading: 0.5,
        };
        assert!(rebuild(&[], &[], last, &[], NO_ERRORS, &NOISE).is_empty());
        assert_eq!(
            rebuild(&[kept(last)], &[0], last, &[input(0, 0.0, 0.0, 0.0)], NO_ERRORS, &NOISE),
            vec![last]
        );
    }
}
