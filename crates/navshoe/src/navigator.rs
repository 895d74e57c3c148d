//! The navigator: strapdown integration, stance detection, ZUPT / ZARU / HUPT and the messages.
//!
//! Each sample is integrated, its error covariance propagated, and, while the foot is in stance,
//! the error filter observes zero velocity and zero angular rate; once per stance it observes
//! the floor height. The detector's window is centred on the sample it classifies, so samples
//! wait half a window (a few milliseconds) before they are processed.

use crate::config::{Config, Threshold};
use crate::detector::StanceDetector;
use crate::ekf::{ErrorFilter, GYRO_BIAS, POS, ProcessNoise, VEL};
use crate::floor::FloorTracker;
use crate::sample::{ImuSample, Warning};
use crate::strapdown::Strapdown;
use nalgebra::Vector3;
use navshoe_message::{NavShoeMessage, Stairs};
use std::collections::VecDeque;

/// A stance counts as a footfall once it lasts this long (s): shorter dips are flicker.
const MIN_STANCE_S: f64 = 0.04;
/// A new footfall needs this much swing since the last one (s).
const MIN_SWING_S: f64 = 0.2;
/// Strides shorter than this (m) do not update the heading.
const MIN_STRIDE_M: f64 = 0.2;

/// One position of the foot, per processed sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    pub t: f64,
    pub position: [f64; 3],
    pub stance: bool,
}

/// One footfall: a stance phase of at least `MIN_STANCE_S`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footfall {
    pub start: f64,
    pub end: f64,
    pub position: [f64; 3],
}

/// Everything a run produces.
#[derive(Clone, Debug, Default)]
pub struct Navigation {
    pub messages: Vec<NavShoeMessage>,
    pub path: Vec<PathPoint>,
    pub footfalls: Vec<Footfall>,
    pub warnings: Vec<Warning>,
    /// The stance threshold used (after adaptation) and the window in samples.
    pub gamma: f64,
    pub window: usize,
}

/// The streaming navigator, started at a rest phase.
pub struct Navigator {
    config: Config,
    ins: Strapdown,
    filter: ErrorFilter,
    noise: ProcessNoise,
    detector: StanceDetector,
    gamma: f64,
    pending: VecDeque<ImuSample>,
    last_t: f64,
    floor: FloorTracker,
    stance_since: Option<f64>,
    footfall_open: bool,
    last_footfall_end: f64,
    last_stride_start: Option<Vector3<f64>>,
    heading: f64,
    next_message_t: f64,
    out: Navigation,
}

impl Navigator {
    /// Starts at rest: `rest` are the samples of the rest phase, `dt` the median interval.
    pub fn start(config: Config, rest: &[ImuSample], dt: f64) -> Self {
        let mean = |f: fn(&ImuSample) -> [f64; 3]| {
            let sum = rest.iter().fold(Vector3::zeros(), |a, s| a + Vector3::from(f(s)));
            sum / rest.len().max(1) as f64
        };
        let (rest_acc, rest_gyro) = (mean(|s| s.acc), mean(|s| s.gyro));
        let ins = Strapdown::levelled(rest_acc, rest_gyro);
        let mut detector = StanceDetector::new(&config.detector, dt, rest_acc.norm());
        let gamma = match config.detector.threshold {
            Threshold::Fixed(gamma) => gamma,
            Threshold::Adaptive { factor } => factor * rest_statistic(&mut detector, rest),
        };
        let detector = StanceDetector::new(&config.detector, dt, rest_acc.norm());
        let n = config.noise;
        let t0 = rest.first().map_or(0.0, |s| s.t);
        Navigator {
            config,
            ins,
            filter: ErrorFilter::new(initial_sigma()),
            noise: ProcessNoise {
                vel: n.acc_density * n.acc_density,
                att: n.gyro_density * n.gyro_density,
                acc_bias: n.acc_bias_walk * n.acc_bias_walk,
                gyro_bias: n.gyro_bias_walk * n.gyro_bias_walk,
            },
            gamma,
            pending: VecDeque::new(),
            last_t: t0,
            floor: FloorTracker::new(config.stairs_rise),
            stance_since: None,
            footfall_open: false,
            last_footfall_end: t0,
            last_stride_start: None,
            heading: 0.0,
            next_message_t: t0,
            out: Navigation {
                gamma,
                window: detector.window(),
                ..Navigation::default()
            },
            detector,
        }
    }

    /// Feeds one sample; messages become due as time passes.
    pub fn push(&mut self, sample: ImuSample) {
        self.pending.push_back(sample);
        if let Some(statistic) = self.detector.push(&sample) {
            // The window ending here is centred `half` samples back: classify up to there.
            let half = (self.detector.window() - 1) / 2;
            let stance = statistic < self.gamma;
            // Only a truly still foot (well below the stance threshold) also observes zero rate:
            // a rolling heel in stance still turns.
            let still = statistic < self.gamma * self.config.zaru_fraction;
            while self.pending.len() > half {
                let s = self.pending.pop_front().expect("pending is not empty");
                self.step(s, stance, still);
            }
        }
    }

    /// Processes the samples still waiting for their window and returns the run.
    pub fn finish(mut self) -> Navigation {
        while let Some(s) = self.pending.pop_front() {
            self.step(s, false, false);
        }
        self.warn_if_no_stance(self.last_t);
        self.out
    }

    fn step(&mut self, s: ImuSample, stance: bool, still: bool) {
        let dt = s.t - self.last_t;
        self.last_t = s.t;
        let (acc, gyro) = (Vector3::from(s.acc), Vector3::from(s.gyro));
        // Integrate the sample and grow the error covariance over its interval.
        let step = self.ins.integrate(acc, gyro, dt);
        self.filter.propagate(&step.c, &step.f_nav, dt, &self.noise);
        if stance {
            self.stance_update(s.t, gyro, still);
        } else {
            self.swing(s.t);
        }
        let p = self.ins.position;
        self.out.path.push(PathPoint {
            t: s.t,
            position: [p.x, p.y, p.z],
            stance,
        });
        self.emit_due_messages(s.t);
    }

    /// ZUPT on every stance sample, ZARU on the still ones, HUPT once per level footfall.
    fn stance_update(&mut self, t: f64, gyro: Vector3<f64>, still: bool) {
        let n = self.config.noise;
        for k in 0..3 {
            self.filter
                .observe(VEL + k, -self.ins.velocity[k], n.zupt_sigma * n.zupt_sigma);
        }
        for k in (0..3).filter(|_| still) {
            let rate = gyro[k] - self.ins.gyro_bias[k];
            self.filter.observe(GYRO_BIAS + k, rate, n.zaru_sigma * n.zaru_sigma);
        }
        // A stance long enough is a footfall: a new one after a real swing, else the last resumed.
        let since = *self.stance_since.get_or_insert(t);
        if !self.footfall_open && t - since >= MIN_STANCE_S {
            if self.swing_long_enough(since) {
                self.footfall(t);
            }
            self.footfall_open = true;
        }
        let dx = self.filter.take_error();
        self.ins.correct(&dx);
        if self.footfall_open
            && let Some(last) = self.out.footfalls.last_mut()
        {
            last.end = t;
        }
    }

    /// A footfall needs enough swing since the previous one (the first needs none).
    fn swing_long_enough(&self, since: f64) -> bool {
        self.out.footfalls.is_empty() || since - self.last_footfall_end >= MIN_SWING_S
    }

    /// A new footfall: floor, stairs, stride heading.
    fn footfall(&mut self, t: f64) {
        self.warn_if_no_stance(t);
        let z = self.ins.position.z + self.filter.dx[POS + 2];
        if let Some(height) = self.floor.stance(z)
            && self.config.hupt
        {
            let sigma = self.config.noise.hupt_sigma;
            self.filter
                .observe(POS + 2, height - self.ins.position.z, sigma * sigma);
        }
        let here = self.ins.position + self.filter.dx.fixed_rows::<3>(POS);
        if let Some(start) = self.last_stride_start {
            let stride = here - start;
            if stride.xy().norm() >= MIN_STRIDE_M {
                self.heading = stride.y.atan2(stride.x);
            }
        }
        self.last_stride_start = Some(here);
        self.out.footfalls.push(Footfall {
            start: self.stance_since.unwrap_or(t),
            end: t,
            position: [here.x, here.y, here.z],
        });
    }

    fn swing(&mut self, t: f64) {
        if self.footfall_open {
            self.last_footfall_end = t;
        }
        self.footfall_open = false;
        self.stance_since = None;
    }

    /// Warns once per stretch of more than `no_stance_warning_s` without a footfall.
    fn warn_if_no_stance(&mut self, t: f64) {
        let from = self.out.footfalls.last().map_or(self.last_footfall_end, |f| f.end);
        if t - from > self.config.no_stance_warning_s {
            self.out.warnings.push(Warning::NoStance {
                from_t: from,
                seconds: t - from,
            });
        }
    }

    fn emit_due_messages(&mut self, t: f64) {
        while t >= self.next_message_t {
            let p = self.ins.position;
            self.out.messages.push(NavShoeMessage {
                seq: self.out.messages.len() as u64,
                t,
                x: p.x,
                y: p.y,
                z: p.z,
                heading: self.heading,
                stairs: self.floor.stairs,
            });
            self.next_message_t += self.config.message_interval;
        }
    }

    /// The stairs state as of the last footfall.
    pub fn stairs(&self) -> Stairs {
        self.floor.stairs
    }
}

/// Median of the SHOE statistic over the rest samples (the sensor's own noise floor).
fn rest_statistic(detector: &mut StanceDetector, rest: &[ImuSample]) -> f64 {
    let mut values: Vec<f64> = rest.iter().filter_map(|s| detector.push(s)).collect();
    if values.is_empty() {
        return 1.0;
    }
    let mid = values.len() / 2;
    *values.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Initial standard deviations: position and velocity known (at rest, origin), roll and pitch
/// from levelling, yaw zero by definition, biases from the sensor's grade.
fn initial_sigma() -> [f64; 15] {
    let (p, v, tilt, yaw, ba, bg) = (1e-3, 1e-3, 0.5f64.to_radians(), 1e-4, 0.05, 0.002);
    [p, p, p, v, v, v, tilt, tilt, yaw, ba, ba, ba, bg, bg, bg]
}
