//! One particle: a pose in the building frame, its own odometry error state and its own map.
//!
//! Motion model (docs/footslam.md, "Noise model"): per message the particle's heading offset (the
//! rotation from the NavShoe frame to the building frame) takes a random-walk step whose variance
//! grows with elapsed time and with the angle turned, plus the particle's own gyro scale error
//! times the turn; the NavShoe displacement is rotated by the offset, scaled by the particle's
//! step-scale error and blurred by a small additive noise that grows with the distance walked.
//! Heights follow the vertical model ([`crate::vertical`]): the NavShoe's on stairs, the floor's
//! elevation on flat ground. What a gap or a jump can add is bounded ([`crate::bounds`]).

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::ancestry::{History, HistoryStore, Pose};
use crate::bounds::{MAX_BLUR_METRES, MAX_HEADING_SIGMA, MAX_TRAVERSED_METRES};
use crate::counts::{MapStore, TransitionCounts};
use crate::filter::GAP_SECONDS;
use crate::floors::FloorFold;
use crate::hexgrid::{Crossing, Face, HexGrid, PrismId};
use crate::merged_ground::MergedGround;
use crate::message::NavShoeMessage;
use crate::path::wrap_angle;
use crate::transition::{PriorAlpha, transition_factor};
use crate::vertical::{Building, Contradiction, Floor, Vertical, classify};

/// `sigma_heading` is the heading-offset random walk accumulated over this many seconds.
pub const HEADING_SIGMA_SECONDS: f64 = 3600.0;

/// What the NavShoe reported between two fused messages, in its own frame.
#[derive(Clone, Copy, Debug)]
pub struct Step {
    pub dx: f64,
    pub dy: f64,
    pub dz: f64,
    /// Heading change, wrapped to [-pi, pi].
    pub dheading: f64,
    /// Seconds since the last fused message.
    pub dt: f64,
    /// A climb or flat ground (the height decides, see [`crate::vertical`]).
    pub vertical: Vertical,
    /// How the stairs flag contradicts the height, if it does.
    pub contradiction: Option<Contradiction>,
}

/// A step shorter than this, horizontally and vertically, is a foot standing still.
const STILL_METRES: f64 = 0.05;
/// A turn smaller than this (radians) is a foot standing still.
const STILL_RADIANS: f64 = 0.05;

impl Step {
    /// What the NavShoe reported from `from` to `to`.
    pub fn between(from: &NavShoeMessage, to: &NavShoeMessage) -> Step {
        let dz = to.z - from.z;
        let (vertical, contradiction) = classify(dz, to.stairs);
        Step {
            dx: to.x - from.x,
            dy: to.y - from.y,
            dz,
            dheading: wrap_angle(to.heading - from.heading),
            dt: to.t - from.t,
            vertical,
            contradiction,
        }
    }

    /// Whether the unit stood still: each particle moves by no more than a few centimetres and
    /// its noise on them, so the path over such steps needs no kept pose (a responder waiting at
    /// a door for half an hour adds nothing to the filter's memory).
    pub fn is_still(&self) -> bool {
        self.dx.hypot(self.dy) < STILL_METRES
            && self.dz.abs() < STILL_METRES
            && self.dheading.abs() < STILL_RADIANS
            && self.dt <= GAP_SECONDS
    }
}

/// Noise magnitudes of the motion model, derived from the configuration.
#[derive(Clone, Copy, Debug)]
pub struct MotionNoise {
    /// Heading random walk, radians per square root of second.
    pub heading_per_sqrt_s: f64,
    /// Heading noise per radian turned.
    pub turn: f64,
    /// Horizontal position noise, metres per square root of metre walked.
    pub step_per_sqrt_m: f64,
}

/// The noise of one step, the same for every particle (so computed once per message).
#[derive(Clone, Copy, Debug)]
pub struct StepNoise {
    /// Standard deviation of the heading-offset change, radians.
    pub heading: f64,
    /// Standard deviation of the horizontal position noise on each axis, metres.
    pub blur: f64,
}

impl StepNoise {
    pub fn new(step: &Step, noise: &MotionNoise) -> StepNoise {
        let dt = step.dt.max(0.0);
        // The offset drifts with time and with every turn (gyro scale-factor error).
        let turn = step.dheading.abs();
        // Beyond a half turn of spread the heading is unknown either way (a gap of hours).
        let heading = (noise.heading_per_sqrt_s.powi(2) * dt + (noise.turn * turn).powi(2))
            .sqrt()
            .min(MAX_HEADING_SIGMA);
        // Position noise grows with the distance walked (a standing foot does not jitter across
        // faces); across a gap it also grows with the time nobody heard from the unit. (Without
        // noise on the centimetre steps of a unit at rest the mean error without a prior grew
        // from 0.74 to 1.22 m on the long walk: those steps keep the cloud from collapsing during stops.)
        let distance = step.dx.hypot(step.dy);
        // The noise of a long gap is bounded: the cloud is widened once around the last fix, by at
        // most a room's size, whatever the gap (`bounds`).
        let gap = if dt > GAP_SECONDS { dt } else { 0.0 };
        let blur = (noise.step_per_sqrt_m * (distance + gap).sqrt()).min(MAX_BLUR_METRES);
        StepNoise { heading, blur }
    }
}

/// A particle is plain data: its map and history are handles into the filter's stores, so copying
/// a particle shares them (see [`MapStore::share`] for making the copy's map writable).
#[derive(Clone, Copy)]
pub struct Particle {
    pub pos: [f64; 3],
    /// Building heading = NavShoe heading + offset.
    pub offset: f64,
    pub scale: f64,
    pub gyro_scale: f64,
    pub prism: PrismId,
    pub entered_by: Option<Face>,
    pub weight: f64,
    /// Sum of the log weight factors of this particle's whole line (kept across resampling).
    pub log_likelihood: f64,
    pub counts: TransitionCounts,
    pub history: History,
    /// The level the particle last stood on (vertical model).
    pub floor: Floor,
}

fn normal<R: Rng>(rng: &mut R) -> f64 {
    StandardNormal.sample(rng)
}

impl Particle {
    /// Moves by one NavShoe step with this particle's errors and fresh noise; returns the sine and
    /// cosine of the new heading offset.
    pub fn propagate<R: Rng>(&mut self, step: &Step, noise: &StepNoise, rng: &mut R) -> (f64, f64) {
        self.offset += self.gyro_scale * step.dheading + noise.heading * normal(rng);
        // The step as this particle believes it happened.
        let (sin, cos) = self.offset.sin_cos();
        let k = 1.0 + self.scale;
        let x = self.pos[0] + (k * (cos * step.dx - sin * step.dy) + noise.blur * normal(rng));
        let y = self.pos[1] + (k * (sin * step.dx + cos * step.dy) + noise.blur * normal(rng));
        // One store of the whole position: the traversal reads it back at once, and a read
        // that spans two separate stores waits for them to reach the cache.
        self.pos = [x, y, self.pos[2] + step.dz];
        (sin, cos)
    }

    /// Sets the height after `step` from `from_z` by the vertical model; returns the weight factor
    /// of a level change (1 but off the stairs).
    pub fn settle(&mut self, from_z: f64, step: &Step, building: Building) -> f64 {
        let (z, factor) = self.floor.settle(from_z, step.dz, step.vertical, self.prism, building);
        self.pos[2] = z;
        factor
    }

    /// Whether the move from `from` is too long to trace prism by prism (a jump across a gap): see
    /// [`Self::relocate`].
    pub fn moved_too_far(&self, from: [f64; 3]) -> bool {
        let d = [self.pos[0] - from[0], self.pos[1] - from[1], self.pos[2] - from[2]];
        // Finite positions give a finite or infinite distance, never NaN.
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() > MAX_TRAVERSED_METRES
    }

    /// Puts the particle in the prism of its position without tracing the way there and without
    /// counting any crossing: bounded work for a move no one saw (the cost of a trace grows with its
    /// length).
    pub fn relocate(&mut self, grid: &HexGrid) {
        self.prism = grid.prism_of(self.pos);
        self.entered_by = None;
    }

    /// Traces the segment from `from` to the current position through the grid, counts every
    /// crossing and returns the product of the weight factors.
    #[allow(clippy::too_many_arguments)]
    pub fn cross(
        &mut self,
        grid: &HexGrid,
        from: [f64; 3],
        alpha: &PriorAlpha,
        fold: Option<&FloorFold>,
        merged: &MergedGround,
        scratch: &mut Vec<Crossing>,
        maps: &mut MapStore,
    ) -> f64 {
        scratch.clear();
        self.prism = grid.traverse_from(self.prism, from, self.pos, scratch);
        // With alike floors, counts are kept on the floor a prism folds onto.
        let key = |id: PrismId| match fold {
            Some(fold) => fold.key(id),
            None => id,
        };
        // A product, not a sum of logs: one logarithm per particle and message instead of one per
        // crossing (a step crosses a handful of faces, each factor at most 8: no underflow).
        let mut factor = 1.0;
        for c in scratch.iter() {
            // One counter per physical face, seen from both prisms; the weight comes from the
            // counts as they were before this crossing.
            let counts = self.counts.add_returning_previous(maps, key(c.from), c.face);
            // Ground the cloud left long ago counts as the cloud's merged counts on top of the prior.
            let mut pseudo = alpha.alpha(c.from);
            merged.add_to(key(c.from), &mut pseudo);
            factor *= transition_factor(&counts, self.entered_by, &pseudo, c.face);
            self.counts.add(maps, key(c.to), c.face.opposite());
            self.entered_by = Some(c.face.opposite());
        }
        factor
    }

    /// Appends the current pose (with building heading `heading`) to the history.
    pub fn record(&mut self, heading: f64, store: &mut HistoryStore) {
        let [x, y, z] = self.pos;
        store.push(
            &mut self.history,
            Pose {
                x: x as f32,
                y: y as f32,
                z: z as f32,
                heading: heading as f32,
            },
        );
    }
}
