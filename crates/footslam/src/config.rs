//! The one configuration struct of the filter, and the start pose.

use serde::{Deserialize, Serialize};

/// The longest smoothing lag accepted, kept poses (about half an hour of walking at the default
/// `history_every`): the smoother's work per kept pose is the particles times the lag.
pub const MAX_SMOOTHING_LAG: u32 = 256;

/// Filter parameters. Defaults follow the paper (0.5 m hexagons, six prism layers per floor) but
/// for the particle count, which follows the cloud (the paper's fixed 10,000 is `particles =
/// 10000`); sensor- and prior-dependent values come from `config/` (Table 4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FilterConfig {
    /// A fixed number of particles. 0 (the default): the count follows the spread of the cloud
    /// between `particles_min` and `particles_max` (KLD-sampling, [`crate::adaptive`]).
    pub particles: usize,
    /// Floor of the adaptive count.
    pub particles_min: usize,
    /// Ceiling of the adaptive count.
    pub particles_max: usize,
    /// KLD-sampling: bound on the Kullback-Leibler divergence between the sampled and the true
    /// distribution over the bins...
    pub kld_epsilon: f64,
    /// ...held with probability 1 - `kld_delta`.
    pub kld_delta: f64,
    /// KLD bins: the filter's prisms times this many heading-offset sectors of a full turn.
    pub kld_heading_bins: u32,
    /// With an adaptive count, the size is checked after this many messages without a resampling
    /// (a cloud can spread while its weights stay even), and the cloud is resampled to the new size
    /// when it differs by more than a fifth. 0: only at resamplings.
    pub particles_check_every: u32,
    /// Hexagon circumradius, metres.
    pub hexagon_radius: f64,
    /// Floor-to-floor height, metres.
    pub floor_height: f64,
    /// Prism layers per floor (layer height = floor_height / layers_per_floor).
    pub layers_per_floor: u32,
    /// Heading-offset random walk, see docs/footslam.md for its exact meaning.
    pub sigma_heading: f64,
    /// Step-scale error.
    pub sigma_scale: f64,
    /// Prior map weakening factor.
    pub pmwf: f64,
    /// Dirichlet pseudo-count added to every face of a prism the prior says nothing about.
    pub alpha0: f64,
    /// The same, on a prism the prior has counters for: how much of a plan prism's pseudo-counts
    /// say nothing. At `alpha0` it is 4 of a plan prism's 14 (PMWF 0.1), so a face the plan gives
    /// nothing to still costs a crossing only a factor of 3.5; the known plan's profiles set 0.01
    /// (docs/footslam.md, "Open areas").
    pub prior_alpha0: f64,
    /// Resample when the effective sample size falls below this fraction of `particles`.
    pub resample_threshold: f64,
    pub seed: u64,
    /// Heading noise per radian turned (fraction of each turn, one sigma): the gyro scale-factor
    /// error that a turn adds on top of the random walk.
    pub sigma_turn: f64,
    /// Per-particle constant gyro scale-factor error (fraction, one sigma), drawn at the start.
    pub sigma_gyro_scale: f64,
    /// Additive horizontal position noise, metres per square root of metre walked (and per square
    /// root of second across a gap).
    pub sigma_step: f64,
    /// The estimate is `converged` when its 95 % radius is at most this, metres.
    pub converged_radius: f64,
    /// Floors repeat (an office): transitions are counted per position within a floor, so that
    /// walking a corridor on one floor is evidence for the same corridor on the others (the
    /// paper's "same areas of different floors"). The prior map is never folded.
    pub floors_alike: bool,
    /// Each particle keeps one pose every this many messages in which the unit moved (1: every
    /// such message; a unit standing still adds none); the
    /// non-real-time path between kept poses is rebuilt from the NavShoe's steps and the
    /// particle's own errors (docs/footslam.md, "Memory"). The poses of diverging lines are
    /// most of a filter's memory otherwise.
    pub history_every: u32,
    /// Kept poses (of `history_every` moving messages each) between a pose and the cloud whose
    /// ancestors' weighted mean is its non-real-time pose (the fixed-lag smoother,
    /// docs/footslam.md "Resampling, estimates, path"). Long enough for the lines to have been
    /// weighed by what came after, short enough that they have not merged into one ancestor
    /// (how soon they merge depends on how often the cloud resamples: docs/footslam.md, "The
    /// smoother's lag"). A profile of config/filter.toml may set its own.
    pub smoothing_lag: u32,
    /// Heap the filter may hold, megabytes (0: no bound). Past half of it, each particle keeps its
    /// own counts only near itself, the rest merged into one map all particles share
    /// ([`crate::merged_ground`]), and the particles' oldest kept poses give way to the smoothed
    /// path; docs/footslam.md, "Memory budget".
    pub memory_budget_mb: f64,
    /// Start position uncertainty (metres, one sigma on each horizontal axis) a tool uses when the
    /// start pose does not give one: a unit aligned by hand at a door. The filter itself takes the
    /// start pose's own `sigma_xy`.
    pub start_sigma_xy: f64,
    /// Start heading uncertainty (radians, one sigma), likewise: about 15 degrees at a door.
    pub start_sigma_heading: f64,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            particles: 0,
            particles_min: 1_000,
            particles_max: 50_000,
            kld_epsilon: 0.05,
            kld_delta: 0.01,
            kld_heading_bins: 12,
            particles_check_every: 10,
            hexagon_radius: 0.5,
            floor_height: 3.0,
            layers_per_floor: 6,
            sigma_heading: 0.6,
            sigma_scale: 0.0,
            pmwf: 0.1,
            alpha0: 0.5,
            prior_alpha0: 0.5,
            resample_threshold: 0.5,
            seed: 1,
            sigma_turn: 0.01,
            sigma_gyro_scale: 0.01,
            sigma_step: 0.03,
            converged_radius: 2.0,
            floors_alike: true,
            history_every: 8,
            smoothing_lag: 4,
            memory_budget_mb: 300.0,
            start_sigma_xy: 0.5,
            start_sigma_heading: 15f64.to_radians(),
        }
    }
}

/// The known start pose of a responder in the building frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartPose {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Radians, counter-clockwise from the building's x axis.
    pub heading: f64,
    pub level: i32,
    /// Standard deviation of the start position (metres, each horizontal axis); 0 = exactly known.
    #[serde(default)]
    pub sigma_xy: f64,
    /// Standard deviation of the start heading (radians); 0 = exactly known.
    #[serde(default)]
    pub sigma_heading: f64,
}

impl StartPose {
    /// Problems with the start uncertainty, each named (a negative or non-finite sigma).
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, v, unit) in [
            ("sigma_xy", self.sigma_xy, "metres"),
            ("sigma_heading", self.sigma_heading, "radians"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                out.push(format!("start `{name}` = {v} must be a number of {unit} of at least 0"));
            }
        }
        for (name, v) in [("x", self.x), ("y", self.y), ("z", self.z), ("heading", self.heading)] {
            if !v.is_finite() {
                out.push(format!("start `{name}` = {v} must be a finite number"));
            }
        }
        out
    }

    /// A start pose known exactly (no start uncertainty).
    pub fn exact(x: f64, y: f64, z: f64, heading: f64, level: i32) -> StartPose {
        StartPose {
            x,
            y,
            z,
            heading,
            level,
            sigma_xy: 0.0,
            sigma_heading: 0.0,
        }
    }
}

/// How many particles a filter runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParticleCount {
    Fixed(usize),
    /// Between a floor and a ceiling, as the cloud needs (KLD-sampling).
    Adaptive {
        min: usize,
        max: usize,
    },
}

impl std::fmt::Display for ParticleCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParticleCount::Fixed(n) => write!(f, "{n}"),
            ParticleCount::Adaptive { min, max } => write!(f, "adaptive {min}-{max}"),
        }
    }
}

impl FilterConfig {
    /// The particle count this configuration asks for.
    pub fn particle_count(&self) -> ParticleCount {
        match self.particles {
            0 => ParticleCount::Adaptive {
                min: self.particles_min,
                max: self.particles_max,
            },
            n => ParticleCount::Fixed(n),
        }
    }

    /// Values the filter would replace by defaults, each named (for command-line tools).
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.particles == 0 {
            if self.particles_min == 0 {
                out.push("`particles_min` must be at least 1".to_string());
            }
            if self.particles_max < self.particles_min {
                out.push(format!(
                    "`particles_max` = {} must be at least `particles_min` = {}",
                    self.particles_max, self.particles_min
                ));
            }
            if !(self.kld_epsilon.is_finite() && self.kld_epsilon > 0.0) {
                out.push(format!(
                    "`kld_epsilon` = {} must be a positive number",
                    self.kld_epsilon
                ));
            }
            if !(self.kld_delta > 0.0 && self.kld_delta < 1.0) {
                out.push(format!("`kld_delta` = {} must be between 0 and 1", self.kld_delta));
            }
            if self.kld_heading_bins == 0 {
                out.push("`kld_heading_bins` must be at least 1".to_string());
            }
        }
        for (name, v) in [
            ("hexagon_radius", self.hexagon_radius),
            ("floor_height", self.floor_height),
            ("alpha0", self.alpha0),
            ("prior_alpha0", self.prior_alpha0),
        ] {
            if !(v.is_finite() && v > 0.0) {
                out.push(format!("`{name}` = {v} must be a positive number"));
            }
        }
        if self.layers_per_floor == 0 {
            out.push("`layers_per_floor` must be at least 1".to_string());
        }
        if self.smoothing_lag > MAX_SMOOTHING_LAG {
            out.push(format!(
                "`smoothing_lag` = {} must be at most {MAX_SMOOTHING_LAG} kept poses (each kept pose walks every line \
                 that far back)",
                self.smoothing_lag
            ));
        }
        for (name, v) in [
            ("start_sigma_xy", self.start_sigma_xy),
            ("start_sigma_heading", self.start_sigma_heading),
            ("memory_budget_mb", self.memory_budget_mb),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                out.push(format!("`{name}` = {v} must be a number of at least 0"));
            }
        }
        out
    }
}
