//! Unit checks from the rest phase: a still foot must read about 1 g and almost no rotation.
//!
//! A wrong unit is the most common mistake with a new sensor, and it ruins the path silently,
//! so the readers call [`check`] and refuse a recording whose rest phase disagrees with physics.

use crate::sample::{ImuSample, Recording};

/// One degree in radians.
pub const DEG: f64 = std::f64::consts::PI / 180.0;
/// Standard gravity, m/s^2 (the unit `g`).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// A quiet window lasts this long (s); quiet means every accelerometer axis is steady.
const QUIET_WINDOW_S: f64 = 0.25;
/// Per-axis accelerometer standard deviation below this fraction of |a| counts as quiet.
const QUIET_RELATIVE_STD: f64 = 0.02;
/// At rest |a| must lie in this band (m/s^2): gravity anywhere on Earth plus a bias.
const REST_GRAVITY_BAND: (f64, f64) = (7.8, 11.8);
/// A foot at rest cannot turn faster than this (rad/s): about 14 deg/s.
const REST_RATE_LIMIT: f64 = 0.25;
/// A walking foot turns faster than this somewhere (rad/s): about 29 deg/s (real walks peak
/// at 7 to 16 rad/s).
const WALKING_RATE_FLOOR: f64 = 0.5;
/// A departure of |a| from gravity (m/s^2) that shows the foot did move (heel strikes: 10+).
const MOTION_PEAK: f64 = 5.0;

/// The units of a recording contradict its rest phase.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum UnitError {
    #[error(
        "accelerometer reads {magnitude:.3} (declared m/s^2) while the sensor is at rest near t = {t:.1} s: expected about 9.81; {hint}"
    )]
    Accelerometer { magnitude: f64, t: f64, hint: String },
    #[error(
        "gyroscope reads {rate:.3} rad/s while the accelerometer shows rest near t = {t:.1} s: the values look like deg/s where rad/s is declared"
    )]
    GyroTooFastAtRest { rate: f64, t: f64 },
    #[error(
        "gyroscope never exceeds {peak:.4} rad/s although the foot moves: the values look like rad/s where deg/s is declared"
    )]
    GyroTooSlowWalking { peak: f64 },
}

/// A still stretch of samples: `[start, end)` indices, mean acceleration and angular rate.
#[derive(Clone, Copy, Debug)]
pub struct QuietWindow {
    pub start: usize,
    pub end: usize,
    pub mean_acc: [f64; 3],
    pub mean_gyro: [f64; 3],
}

/// The still windows of a recording, in time order (accelerometer only: no gyro unit assumed).
pub fn quiet_windows(samples: &[ImuSample], dt: f64) -> Vec<QuietWindow> {
    QuietWindows::new(samples, dt).collect()
}

/// The first still window, found without scanning the rest of the recording.
pub fn first_quiet_window(samples: &[ImuSample], dt: f64) -> Option<QuietWindow> {
    QuietWindows::new(samples, dt).next()
}

/// Slides a window of `QUIET_WINDOW_S` by half its length, and by a whole one after a hit.
struct QuietWindows<'a> {
    samples: &'a [ImuSample],
    len: usize,
    start: usize,
}

impl<'a> QuietWindows<'a> {
    fn new(samples: &'a [ImuSample], dt: f64) -> Self {
        let len = ((QUIET_WINDOW_S / dt.max(1e-6)).round() as usize).max(3);
        QuietWindows { samples, len, start: 0 }
    }
}

impl Iterator for QuietWindows<'_> {
    type Item = QuietWindow;

    fn next(&mut self) -> Option<QuietWindow> {
        while self.start + self.len <= self.samples.len() {
            let start = self.start;
            let window = &self.samples[start..start + self.len];
            let (mean, std) = mean_std(window.iter().map(|s| s.acc));
            let magnitude = norm(mean);
            if magnitude > 0.0 && std.iter().all(|&s| s < QUIET_RELATIVE_STD * magnitude) {
                self.start += self.len;
                let (mean_gyro, _) = mean_std(window.iter().map(|s| s.gyro));
                return Some(QuietWindow {
                    start,
                    end: start + self.len,
                    mean_acc: mean,
                    mean_gyro,
                });
            }
            self.start += self.len / 2;
        }
        None
    }
}

/// Checks the accelerometer and gyroscope units against the rest phase and the walk.
pub fn check(recording: &Recording) -> Result<(), UnitError> {
    let samples = &recording.samples;
    let quiet = quiet_windows(samples, recording.median_dt());
    let Some(first) = quiet.first() else {
        return Ok(()); // no rest at all: the navigator reports that, with its own error
    };
    let t = samples[first.start].t;
    let magnitude = median(quiet.iter().map(|w| norm(w.mean_acc)).collect());
    if magnitude < REST_GRAVITY_BAND.0 || magnitude > REST_GRAVITY_BAND.1 {
        return Err(UnitError::Accelerometer {
            magnitude,
            t,
            hint: accelerometer_hint(magnitude),
        });
    }
    let rate = median(quiet.iter().map(|w| norm(w.mean_gyro)).collect());
    if rate > REST_RATE_LIMIT {
        return Err(UnitError::GyroTooFastAtRest { rate, t });
    }
    let moved = samples.iter().any(|s| (norm(s.acc) - magnitude).abs() > MOTION_PEAK);
    let peak = samples.iter().map(|s| norm(s.gyro)).fold(0.0, f64::max);
    if moved && peak < WALKING_RATE_FLOOR {
        return Err(UnitError::GyroTooSlowWalking { peak });
    }
    Ok(())
}

fn accelerometer_hint(magnitude: f64) -> String {
    let in_g = magnitude / STANDARD_GRAVITY;
    if (0.8..1.2).contains(&magnitude) {
        "the values look like g where m/s^2 is declared".into()
    } else if (0.8..1.2).contains(&(in_g / STANDARD_GRAVITY)) {
        "the values look like m/s^2 where g is declared".into()
    } else {
        "check the accelerometer column and its unit".into()
    }
}

fn mean_std(values: impl Iterator<Item = [f64; 3]>) -> ([f64; 3], [f64; 3]) {
    let (mut n, mut sum, mut sq) = (0.0f64, [0.0; 3], [0.0; 3]);
    for v in values {
        n += 1.0;
        for k in 0..3 {
            sum[k] += v[k];
            sq[k] += v[k] * v[k];
        }
    }
    let mean = sum.map(|s| s / n.max(1.0));
    let std = std::array::from_fn(|k| (sq[k] / n.max(1.0) - mean[k] * mean[k]).max(0.0).sqrt());
    (mean, std)
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn median(mut v: Vec<f64>) -> f64 {
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}
