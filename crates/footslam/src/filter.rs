//! The particle filter: motion, map weighting, resampling, the real-time estimate and the
//! non-real-time path. How other crates use it:
//!
//! ```ignore
//! let mut slam = FootSlam::new(config, start, prior /* Option<Arc<PriorMap>> */);
//! let estimate: Result<Estimate, InputError> = slam.update(&message);
//! let path: Vec<PathPoint> = slam.path();      // non-real-time: the final cloud's ancestry, weighted
//! let learned: PriorMap = slam.learned_map();  // counts of the best particle
//! ```

use std::sync::Arc;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::adaptive::{KldBound, Sequential};
use crate::ancestry::HistoryStore;
use crate::config::{FilterConfig, StartPose};
use crate::counts::{FaceCounts, MapStore};
use crate::estimate::{OffsetSum, Ring, radius_of_members, weighted_centre, weighted_radius};
use crate::floors::FloorFold;
use crate::hexgrid::{Crossing, HexGrid, PrismId};
use crate::levels::Levels;
use crate::merged_ground::{MergeStats, MergedGround};
use crate::message::NavShoeMessage;
use crate::modes::ModeFinder;
use crate::particle::{HEADING_SIGMA_SECONDS, MotionNoise, Particle, Step, StepNoise};
use crate::path::{LineErrors, Rebuilt, rebuild, wrap_angle};
use crate::prior_map::PriorMap;
use crate::transition::PriorAlpha;
use crate::validate::{check_against, check_fields};
use crate::vertical::{Building, Floor, StairsAreas};

/// The real-time estimate after one message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub seq: u64,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub level: i32,
    pub heading: f64,
    /// Radius of the circle around (x, y) that holds 95 % of the particle weight, metres (of all
    /// of it: a cloud with several modes has a radius that reaches the others).
    pub radius95: f64,
    pub converged: bool,
    /// Separate places the weight gathers in (modes holding at least 5 % of it); (x, y, z) and
    /// the heading are the heaviest mode's ([`crate::modes`]).
    #[serde(default = "one_mode")]
    pub modes: u32,
    /// The reported mode's share of the weight.
    #[serde(default = "all_weight")]
    pub mode_weight: f64,
    /// Radius around (x, y) holding 95 % of the reported mode's own weight, metres.
    #[serde(default)]
    pub mode_radius95: f64,
}

fn one_mode() -> u32 {
    1
}

fn all_weight() -> f64 {
    1.0
}

/// One point of the non-real-time path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathPoint {
    pub seq: u64,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub level: i32,
    pub heading: f64,
}

/// One particle as seen from outside the filter (for recordings and diagnostics).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleView {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Building-frame heading after the last fused message, radians.
    pub heading: f64,
    /// Rotation from the NavShoe frame to the building frame, radians.
    pub heading_offset: f64,
    /// Step-scale error (0.01 = steps 1 % longer than reported).
    pub scale: f64,
    /// Normalised weight (the weights of all particles sum to 1).
    pub weight: f64,
}

/// Why a message was not fused. Every field problem names the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InputError {
    #[error("field `{field}` is not a finite number")]
    NonFinite { field: &'static str },
    #[error("field `heading` = {value} is outside [-pi, pi]")]
    HeadingOutOfRange { value: f64 },
    #[error("jump of {metres:.1} m in {seconds:.1} s exceeds the limit")]
    Jump { metres: f64, seconds: f64 },
    #[error("seq {seq} is a duplicate")]
    Duplicate { seq: u64 },
    #[error("seq {seq} is out of order (last fused: {last})")]
    OutOfOrder { seq: u64, last: u64 },
    #[error("field `t` = {t} goes backwards (last: {last})")]
    TimeBackwards { t: f64, last: f64 },
}

/// How a resampled particle gets its parent's transition counts: shared until one of them writes
/// (the filter), or copied whole (the baseline the benchmarks measure the sharing against).
#[cfg_attr(not(any(test, feature = "bench")), allow(dead_code))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MapCopy {
    #[default]
    OnWrite,
    Deep,
}

/// A size check between resamplings resamples when the KLD bound's size differs from the present
/// one by more than this fraction (a resampling costs diversity: not for a few per cent).
pub const RESIZE_MARGIN: f64 = 0.2;

/// The map nodes of the particle this many places ahead are fetched while one is moved.
const PREFETCH_AHEAD: usize = 4;

/// A gap longer than this between two fused messages is counted in [`FilterStats::gaps`]; across
/// it the position noise grows with the elapsed time too (the heading noise always does).
pub const GAP_SECONDS: f64 = 10.0;

/// Heap bytes of one filter by part (see [`FootSlam::memory`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FilterMemory {
    pub particles: usize,
    /// The map store: every particle's transition counts.
    pub maps: usize,
    /// The ground the cloud left, merged over the particles ([`crate::merged_ground`]).
    pub merged: usize,
    pub map_nodes: crate::counts::NodeCounts,
    /// The history store: every particle's past poses.
    pub histories: usize,
    pub poses: usize,
    /// The fused messages the non-real-time path is rebuilt from.
    pub inputs: usize,
}

impl FilterMemory {
    /// All of it: [`FootSlam::memory_bytes`].
    pub fn total(&self) -> usize {
        self.particles + self.maps + self.merged + self.histories + self.inputs
    }
}

impl std::fmt::Display for FilterMemory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "maps {:.1} MB ({} branches of which {} sparse, {} tiles in use), histories {:.1} MB ({} poses), particles {:.1} MB, messages {:.1} MB",
            self.maps as f64 / 1e6,
            self.map_nodes.branches,
            self.map_nodes.sparse_branches,
            self.map_nodes.tiles,
            self.histories as f64 / 1e6,
            self.poses,
            self.particles as f64 / 1e6,
            self.inputs as f64 / 1e6
        )?;
        if self.merged > 0 {
            write!(f, ", merged ground {:.1} MB", self.merged as f64 / 1e6)?;
        }
        Ok(())
    }
}

/// Counters of what the filter did, for summaries.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FilterStats {
    pub fused: u64,
    pub rejected: u64,
    pub duplicates: u64,
    pub resamplings: u64,
    pub gaps: u64,
    /// Messages whose stairs flag contradicted their height (the height decided: `vertical`).
    #[serde(default)]
    pub stairs_contradictions: u64,
    /// Messages after which some particle moved too far to be traced and was relocated (`bounds`).
    #[serde(default)]
    pub relocations: u64,
    /// Resamplings forced by a size check (the adaptive count), included in `resamplings`.
    #[serde(default)]
    pub resizes: u64,
    /// The fewest and the most particles the cloud has had.
    #[serde(default)]
    pub particles_least: usize,
    #[serde(default)]
    pub particles_most: usize,
}

/// The filter: particles, each with a pose, odometry errors, counts and history. `Clone` copies
/// the whole filter state (benchmarks restart from a warmed-up copy).
#[derive(Clone)]
pub struct FootSlam {
    config: FilterConfig,
    /// How resampled particles get their parent's map (the deep copy is a benchmark's baseline).
    map_copy: MapCopy,
    grid: HexGrid,
    /// The start pose the particles are drawn from.
    start: StartPose,
    /// Without a prior: the start's own spread, kept out of the particles (the start defines the
    /// frame) and added to the estimate's 95 % radius instead ([`FootSlam::frame_radius95`]).
    frame_sigma: (f64, f64),
    /// Which level a height is on: the building's own levels, or one floor height from the start.
    levels: Levels,
    /// Where learned counts are kept when floors share them; None: each prism its own.
    fold: Option<Arc<FloorFold>>,
    /// The prior's stairs areas, where levels change (None without a prior or stairs in it).
    stairs: Option<Arc<StairsAreas>>,
    alpha: PriorAlpha,
    noise: MotionNoise,
    particles: Vec<Particle>,
    /// The next generation is built here at resampling (kept to reuse its allocation).
    resampled: Vec<Particle>,
    /// Every particle's transition counts and every particle's history.
    maps: MapStore,
    /// The counts of ground the cloud left long ago, merged over the particles (the memory budget).
    merged: MergedGround,
    histories: HistoryStore,
    rng: Xoshiro256PlusPlus,
    /// Every fused message, in order (the last one is what the next is checked against and
    /// stepped from): the non-real-time path is rebuilt from them between the poses the
    /// particles keep.
    inputs: Vec<NavShoeMessage>,
    /// The inputs at which every particle kept a pose: the first, then one every `history_every`
    /// messages in which the unit moved (all particles keep at the same inputs).
    kept_at: Vec<u32>,
    /// The fixed-lag smoother's pose at each kept input older than the last `smoothing_lag`.
    lagged: Vec<crate::ancestry::Pose>,
    /// Messages with movement since the last kept pose.
    moved_since_kept: u32,
    crossings: Vec<Crossing>,
    radius_scratch: Vec<Ring>,
    modes: ModeFinder,
    /// The KLD bound of an adaptive particle count (None: a fixed count).
    kld: Option<KldBound>,
    /// Messages since the last resampling or size check.
    since_size_check: u32,
    kld_scratch: Vec<(u64, f64)>,
    stats: FilterStats,
}

fn normal(rng: &mut Xoshiro256PlusPlus) -> f64 {
    StandardNormal.sample(rng)
}

/// A positive finite value, or the default when the configured one is not.
fn positive_or(value: f64, default: f64) -> f64 {
    if value.is_finite() && value > 0.0 {
        value
    } else {
        default
    }
}

impl FootSlam {
    /// A filter for a responder starting at `start`. A prior map with its own grid imposes that
    /// grid (so prism ids match); otherwise the grid follows the configuration, with layer
    /// boundaries half a layer below the start height. Configuration values that make no sense
    /// (a floor of zero particles, non-positive sizes) fall back to the defaults: see
    /// [`FilterConfig::problems`] to report them instead.
    pub fn new(config: FilterConfig, start: StartPose, prior: Option<Arc<PriorMap>>) -> FootSlam {
        let defaults = FilterConfig::default();
        let mut config = config;
        config.hexagon_radius = positive_or(config.hexagon_radius, defaults.hexagon_radius);
        config.floor_height = positive_or(config.floor_height, defaults.floor_height);
        config.layers_per_floor = config.layers_per_floor.max(1);
        config.history_every = config.history_every.max(1);
        config.smoothing_lag = config.smoothing_lag.min(crate::config::MAX_SMOOTHING_LAG);
        config.alpha0 = positive_or(config.alpha0, defaults.alpha0);
        config.prior_alpha0 = positive_or(config.prior_alpha0, config.alpha0);
        // A start sigma that is no number means an exact start; a negative one its size
        // (`StartPose::problems` names both, for tools to refuse them).
        let mut start = start;
        for sigma in [&mut start.sigma_xy, &mut start.sigma_heading] {
            *sigma = if sigma.is_finite() { sigma.abs() } else { 0.0 };
        }
        // Without a prior nothing can narrow the start's spread: a map learned on the walk turns
        // and shifts with the walk. Drawn into the particles, the spread only widens the cloud that
        // has to close loops (on the suite's test set, in the start's frame: 2.44 m RT with it,
        // 1.10 m without); so the start defines the frame, and its uncertainty is reported.
        let frame_sigma = if prior.is_none() {
            let sigma = (start.sigma_xy, start.sigma_heading);
            (start.sigma_xy, start.sigma_heading) = (0.0, 0.0);
            sigma
        } else {
            (0.0, 0.0)
        };
        let layer_height = config.floor_height / config.layers_per_floor as f64;
        let grid = prior.as_ref().and_then(|p| p.grid).unwrap_or(HexGrid::new(
            config.hexagon_radius,
            layer_height,
            start.z - 0.5 * layer_height,
        ));
        let noise = MotionNoise {
            heading_per_sqrt_s: config.sigma_heading.abs() / HEADING_SIGMA_SECONDS.sqrt(),
            turn: config.sigma_turn.abs(),
            step_per_sqrt_m: config.sigma_step.abs(),
        };
        let levels = Levels::uniform(config.floor_height, start.level, start.z);
        FootSlam {
            fold: Self::floor_fold(&config, &grid, &levels, start.level, prior.as_deref()),
            alpha: PriorAlpha::new(prior.clone(), config.alpha0, config.prior_alpha0, config.pmwf.max(0.0)),
            rng: Xoshiro256PlusPlus::seed_from_u64(config.seed),
            grid,
            levels,
            stairs: prior.as_deref().and_then(StairsAreas::of).map(Arc::new),
            start,
            frame_sigma,
            noise,
            particles: Vec::new(),
            resampled: Vec::new(),
            maps: MapStore::new(),
            merged: MergedGround::default(),
            histories: HistoryStore::new(),
            inputs: Vec::new(),
            kept_at: Vec::new(),
            lagged: Vec::new(),
            moved_since_kept: 0,
            crossings: Vec::with_capacity(16),
            radius_scratch: Vec::new(),
            modes: ModeFinder::default(),
            kld: KldBound::of(&config),
            since_size_check: 0,
            kld_scratch: Vec::new(),
            stats: FilterStats::default(),
            map_copy: MapCopy::OnWrite,
            config,
        }
    }

    /// Fuses one message. The first message anchors the NavShoe frame at the start pose.
    pub fn update(&mut self, m: &NavShoeMessage) -> Result<Estimate, InputError> {
        let checked = check_fields(m).and_then(|()| match self.inputs.last() {
            Some(last) => check_against(last, m),
            None => Ok(()),
        });
        if let Err(e) = checked {
            match e {
                InputError::Duplicate { .. } => self.stats.duplicates += 1,
                _ => self.stats.rejected += 1,
            }
            return Err(e);
        }
        let offsets = match self.inputs.last().cloned() {
            None => self.anchor(m),
            Some(last) => self.advance(&last, m),
        };
        self.inputs.push(m.clone());
        self.stats.fused += 1;
        let estimate = self.estimate(m, offsets);
        self.resample_if_degenerate();
        self.collect_garbage();
        self.bound_memory();
        Ok(estimate)
    }

    /// Places every particle at the start pose, with the start uncertainty and its own errors: a
    /// fixed count, or as many as KLD-sampling asks for the start's spread (drawn one after
    /// another until the bins they fill meet the bound).
    fn anchor(&mut self, m: &NavShoeMessage) -> OffsetSum {
        let mut sequential = self.kld.map(Sequential::new);
        let n = match self.kld {
            None => self.config.particles,
            Some(bound) => bound.max,
        };
        let mut particles = Vec::with_capacity(if sequential.is_some() { 0 } else { n });
        while particles.len() < n && !sequential.as_ref().is_some_and(Sequential::enough) {
            let rng = &mut self.rng;
            let pos = [
                self.start.x + self.start.sigma_xy * normal(rng),
                self.start.y + self.start.sigma_xy * normal(rng),
                self.start.z,
            ];
            let offset = self.start.heading - m.heading + self.start.sigma_heading * normal(rng);
            let mut p = Particle {
                pos,
                offset,
                scale: self.config.sigma_scale * normal(rng),
                gyro_scale: self.config.sigma_gyro_scale * normal(rng),
                prism: self.grid.prism_of(pos),
                entered_by: None,
                weight: 1.0,
                log_likelihood: 0.0,
                counts: self.maps.new_map(),
                history: Default::default(),
                floor: Floor {
                    level: self.levels.level_of(self.start.z),
                    ..Floor::default()
                },
            };
            p.record(wrap_angle(m.heading + offset), &mut self.histories);
            if let Some(s) = sequential.as_mut() {
                s.add(p.prism, p.offset);
            }
            particles.push(p);
        }
        let weight = 1.0 / particles.len() as f64;
        for p in particles.iter_mut() {
            p.weight = weight;
        }
        self.particles = particles;
        self.note_size();
        self.kept_at.push(0);
        OffsetSum::of(&self.particles)
    }

    /// Whether the particles keep their poses after `step` (the message about to be fused is
    /// number `inputs.len()`): once per `history_every` messages in which the unit moved.
    fn keeps_a_pose(&mut self, step: &Step) -> bool {
        if step.is_still() {
            return false;
        }
        self.moved_since_kept += 1;
        if self.moved_since_kept < self.config.history_every {
            return false;
        }
        self.moved_since_kept = 0;
        self.kept_at.push(self.inputs.len() as u32);
        true
    }

    /// Propagates every particle by the step from `last` to `m`, weighs it by its map; returns the
    /// sum of the new heading offsets.
    fn advance(&mut self, last: &NavShoeMessage, m: &NavShoeMessage) -> OffsetSum {
        let step = Step::between(last, m);
        if step.dt > GAP_SECONDS {
            self.stats.gaps += 1;
        }
        if step.contradiction.is_some() {
            self.stats.stairs_contradictions += 1;
        }
        let mut relocated = false;
        let mut total = 0.0;
        let mut offsets = OffsetSum::default();
        let noise = StepNoise::new(&step, &self.noise);
        let keep = self.keeps_a_pose(&step);
        let fold = self.fold.as_deref();
        let building = Building {
            levels: &self.levels,
            stairs: self.stairs.as_deref(),
        };
        for i in 0..self.particles.len() {
            if let Some(ahead) = self.particles.get(i + PREFETCH_AHEAD) {
                self.maps.prefetch(&ahead.counts);
            }
            let p = &mut self.particles[i];
            let from = p.pos;
            let offset = p.propagate(&step, &noise, &mut self.rng);
            let vertical = p.settle(from[2], &step, building);
            let factor = if p.moved_too_far(from) {
                p.relocate(&self.grid);
                relocated = true;
                vertical
            } else {
                let merged = &self.merged;
                vertical
                    * p.cross(
                        &self.grid,
                        from,
                        &self.alpha,
                        fold,
                        merged,
                        &mut self.crossings,
                        &mut self.maps,
                    )
            };
            if factor != 1.0 {
                p.weight *= factor;
                p.log_likelihood += factor.ln();
            }
            if keep {
                p.record(wrap_angle(m.heading + p.offset), &mut self.histories);
            }
            total += p.weight;
            offsets.add(p.weight, offset);
        }
        self.stats.relocations += u64::from(relocated);
        let n = self.particles.len() as f64;
        let underflowed = !(total > 0.0 && total.is_finite());
        for p in self.particles.iter_mut() {
            // A cloud whose weights all underflowed starts over with equal weights.
            p.weight = if underflowed { 1.0 / n } else { p.weight / total };
        }
        if underflowed {
            offsets = OffsetSum::of(&self.particles);
        }
        if keep {
            self.smooth_lagged();
        }
        offsets
    }

    /// The fixed-lag smoother: once the particles have kept `smoothing_lag` more poses, the
    /// weighted mean of their ancestors' poses at a kept input is that input's non-real-time
    /// pose. The lines have had the lag's messages to be weighed but not long enough to have
    /// merged into one ancestor (as they do over minutes): a mean over the smoothing distribution,
    /// not one sample of it. N x lag steps back through the ancestry per kept pose.
    fn smooth_lagged(&mut self) {
        let lag = self.config.smoothing_lag as usize;
        let Some(k) = (self.kept_at.len()).checked_sub(lag + 1) else {
            return;
        };
        debug_assert_eq!(k, self.lagged.len());
        let lines: Vec<_> = self.particles.iter().map(|p| (p.history, p.weight)).collect();
        if let Some(pose) = self.histories.weighted_mean_back(&lines, lag) {
            self.lagged.push(pose);
        }
    }

    /// Where learned counts are kept when floors share them (`floors_alike`): per hexagon from the
    /// prior's walls, every floor onto the start's without a prior.
    fn floor_fold(
        config: &FilterConfig,
        grid: &HexGrid,
        levels: &Levels,
        start_level: i32,
        prior: Option<&PriorMap>,
    ) -> Option<Arc<FloorFold>> {
        if !config.floors_alike {
            return None;
        }
        Some(Arc::new(match prior {
            Some(prior) => FloorFold::from_prior(grid, levels, prior),
            None => FloorFold::all(grid, levels, start_level),
        }))
    }

    fn level_of(&self, z: f64) -> i32 {
        self.levels.level_of(z)
    }

    /// The 95 % radius of where `at` may be through the start's own uncertainty alone, when it is
    /// not in the particles (no prior): the start position's spread, and the start heading's
    /// turned through the distance from the start (2.45 sigma: 95 % of a 2-D normal).
    fn frame_radius95(&self, at: [f64; 3]) -> f64 {
        let (sigma_xy, sigma_heading) = self.frame_sigma;
        let d = (at[0] - self.start.x).hypot(at[1] - self.start.y);
        2.45 * sigma_xy.hypot(sigma_heading * d)
    }

    /// The building's own levels for every level this filter reports (without them, levels are
    /// one `floor_height` apart from the start's).
    pub fn with_levels(mut self, levels: Levels) -> FootSlam {
        self.levels = levels;
        let start_level = self.levels.level_of(self.start.z);
        self.fold = Self::floor_fold(&self.config, &self.grid, &self.levels, start_level, self.alpha.prior());
        self
    }

    pub fn levels(&self) -> &Levels {
        &self.levels
    }

    /// The real-time estimate after `m`, the particles' heading offsets summed in `offsets`.
    /// A cloud whose 95 % radius is larger than this is searched for modes; a narrower one is
    /// one mode (its mean cannot lie a wall away from most of it).
    const MODE_SEARCH_RADIUS: f64 = 1.0;

    /// The real-time estimate after `m`, the particles' heading offsets summed in `offsets`: the
    /// weighted mean of the heaviest mode of the cloud.
    fn estimate(&mut self, m: &NavShoeMessage, offsets: OffsetSum) -> Estimate {
        let mean = weighted_centre(&self.particles);
        let radius = weighted_radius(&self.particles, mean, 0.95, &mut self.radius_scratch);
        let (centre, heading, radius95, modes, mode_weight, mode_radius95) = if radius <= Self::MODE_SEARCH_RADIUS {
            (mean, offsets.angle(), radius, 1, 1.0, radius)
        } else {
            let modes = self.modes.find(&self.particles);
            let finder = &self.modes;
            let member = |p: &Particle| finder.in_heaviest(&modes, p.pos);
            let mut offset = OffsetSum::default();
            for p in self.particles.iter().filter(|p| member(p)) {
                offset.add(p.weight, p.offset.sin_cos());
            }
            let own = radius_of_members(&self.particles, modes.centre, 0.95, &mut self.radius_scratch, member);
            let all = weighted_radius(&self.particles, modes.centre, 0.95, &mut self.radius_scratch);
            (modes.centre, offset.angle(), all, modes.count, modes.weight, own)
        };
        let frame = self.frame_radius95(centre);
        let (radius95, mode_radius95) = (radius95.hypot(frame), mode_radius95.hypot(frame));
        Estimate {
            seq: m.seq,
            t: m.t,
            x: centre[0],
            y: centre[1],
            z: centre[2],
            level: self.level_of(centre[2]),
            heading: wrap_angle(m.heading + heading),
            radius95,
            converged: radius95 <= self.config.converged_radius,
            modes,
            mode_weight,
            mode_radius95,
        }
    }

    /// Every particle's pose, odometry errors and weight, in particle order (empty before the
    /// first message).
    pub fn particles(&self) -> Vec<ParticleView> {
        let heading = self.inputs.last().map_or(0.0, |m| m.heading);
        self.particles
            .iter()
            .map(|p| ParticleView {
                x: p.pos[0],
                y: p.pos[1],
                z: p.pos[2],
                heading: wrap_angle(heading + p.offset),
                heading_offset: p.offset,
                scale: p.scale,
                weight: p.weight,
            })
            .collect()
    }

    /// Effective sample size of the normalised weights.
    pub fn effective_sample_size(&self) -> f64 {
        1.0 / self.particles.iter().map(|p| p.weight * p.weight).sum::<f64>()
    }

    /// Particles now (with an adaptive count, the size of the last resampling).
    pub fn particle_count(&self) -> usize {
        self.particles.len()
    }

    fn note_size(&mut self) {
        let n = self.particles.len();
        let stats = &mut self.stats;
        stats.particles_least = if stats.particles_least == 0 {
            n
        } else {
            stats.particles_least.min(n)
        };
        stats.particles_most = stats.particles_most.max(n);
    }

    /// The size of the next generation, and whether to draw it now: at a resampling (the effective
    /// sample size below the threshold) the fixed count or the KLD bound's; between resamplings,
    /// every `particles_check_every` messages, the KLD bound's when it differs from the present
    /// size by more than [`RESIZE_MARGIN`] (the count can only change at a resampling, and a cloud
    /// spreading over an open hall may keep even weights for a long time).
    fn next_size(&mut self) -> Option<usize> {
        let n = self.particles.len();
        let degenerate = self.effective_sample_size() < self.config.resample_threshold * n as f64;
        let Some(bound) = self.kld else {
            return degenerate.then_some(n);
        };
        self.since_size_check += 1;
        let check_every = self.config.particles_check_every;
        if !degenerate && (check_every == 0 || self.since_size_check < check_every) {
            return None;
        }
        self.since_size_check = 0;
        let size = bound.size_for(&self.particles, &mut self.kld_scratch);
        if degenerate {
            return Some(size);
        }
        let change = size as f64 / n as f64;
        if !(1.0 / (1.0 + RESIZE_MARGIN)..=1.0 + RESIZE_MARGIN).contains(&change) {
            self.stats.resizes += 1;
            Some(size)
        } else {
            None
        }
    }

    /// Systematic resampling when the effective sample size is below the threshold, or when an
    /// adaptive count asks for another size ([`Self::next_size`]).
    fn resample_if_degenerate(&mut self) {
        if self.particles.is_empty() {
            return;
        }
        let Some(size) = self.next_size() else {
            return;
        };
        let n = self.particles.len();
        self.stats.resamplings += 1;
        // Which parent each new particle copies: one uniform draw, `size` evenly spaced pointers.
        let offset = self.rng.random::<f64>() / size as f64;
        let mut parents = Vec::with_capacity(size);
        let (mut cumulative, mut i) = (self.particles[0].weight, 0);
        for k in 0..size {
            let pointer = offset + k as f64 / size as f64;
            while pointer > cumulative && i + 1 < n {
                i += 1;
                cumulative += self.particles[i].weight;
            }
            parents.push(i);
        }
        // Children share their parent's map (or copy it whole, for the baseline) and history.
        let deep = self.map_copy == MapCopy::Deep;
        let weight = 1.0 / size as f64;
        let mut next = std::mem::take(&mut self.resampled);
        next.clear();
        for (k, &i) in parents.iter().enumerate() {
            // Systematic resampling lists each parent's children together.
            let only_child = (k == 0 || parents[k - 1] != i) && parents.get(k + 1) != Some(&i);
            let parent = &mut self.particles[i];
            let counts = if deep {
                self.maps.deep_copy(&parent.counts)
            } else if only_child {
                // The parent is gone after this: its only child takes the map over as it is,
                // still writable in place.
                parent.counts
            } else {
                self.maps.share(&mut parent.counts)
            };
            next.push(Particle {
                counts,
                weight,
                ..*parent
            });
        }
        self.resampled = std::mem::replace(&mut self.particles, next);
        if size != n {
            // A cloud that shrank gives back the room its larger generations held.
            for generation in [&mut self.particles, &mut self.resampled] {
                if generation.capacity() > 2 * size {
                    generation.truncate(size);
                    generation.shrink_to(size + size / 4);
                }
            }
            self.note_size();
        }
    }

    /// Frees the map nodes and poses that no particle reaches any more, when enough may have piled up.
    fn collect_garbage(&mut self) {
        if self.maps.wants_collection() {
            let mut maps: Vec<_> = self.particles.iter_mut().map(|p| &mut p.counts).collect();
            self.maps.collect(&mut maps);
        }
        if self.histories.wants_collection() {
            let mut histories: Vec<_> = self.particles.iter_mut().map(|p| &mut p.history).collect();
            self.histories.collect(&mut histories);
        }
    }

    /// Keeps the filter within `memory_budget_mb`: merges the ground the cloud has left into the
    /// map all particles share ([`crate::merged_ground`]), and cuts the particles' lines of kept
    /// poses to their last few.
    fn bound_memory(&mut self) {
        let budget = self.config.memory_budget_mb;
        let budget = if budget.is_finite() && budget > 0.0 {
            (budget * 1e6) as usize
        } else {
            0
        };
        let other = self.memory_bytes() - self.maps.memory_bytes() - self.merged.memory_bytes();
        let passed = self
            .merged
            .bound(budget, other, &mut self.particles, &mut self.maps, &self.grid);
        if passed.is_none() {
            return;
        }
        if self
            .histories
            .trim(self.particles.iter().map(|p| p.history), self.bounded_line_poses())
        {
            let mut histories: Vec<_> = self.particles.iter_mut().map(|p| &mut p.history).collect();
            self.histories.collect(&mut histories);
        }
    }

    /// Kept poses a particle's line holds once the filter is past half its memory budget (twice
    /// what the fixed-lag smoother reads): the path before them is the smoother's.
    fn bounded_line_poses(&self) -> usize {
        2 * (self.config.smoothing_lag as usize + 1)
    }

    /// `kept` (one pose for each of the last kept inputs) with the fixed-lag smoother's poses
    /// before it for the inputs whose poses the lines no longer hold (cut by the memory budget).
    fn with_smoothed_past(&self, mut kept: Vec<crate::ancestry::Pose>) -> Vec<crate::ancestry::Pose> {
        let missing = self.kept_at.len().saturating_sub(kept.len()).min(self.lagged.len());
        if missing > 0 {
            kept.splice(0..0, self.lagged[..missing].iter().copied());
        }
        kept
    }

    /// What the merging of far ground has done so far.
    pub fn merge_stats(&self) -> MergeStats {
        self.merged.stats()
    }

    /// The particle whose whole line has the highest likelihood.
    fn best(&self) -> Option<&Particle> {
        self.particles
            .iter()
            .max_by(|a, b| a.log_likelihood.total_cmp(&b.log_likelihood))
    }

    /// Non-real-time path, one point per fused message: at every kept pose the weighted mean of
    /// the poses that the lines of the final cloud's heaviest mode had there, each line weighted by
    /// its particle's final weight (the particles' ancestry, [`crate::ancestry`]); rebuilt between
    /// the kept poses with the lines' mean odometry errors ([`crate::path`]). Where the lines have
    /// merged into one ancestor this is that ancestor's pose; near the end, where they have not,
    /// it is the mean of the mode and not one sample of it.
    pub fn path(&self) -> Vec<PathPoint> {
        let Some(m) = self.inputs.last() else {
            return Vec::new();
        };
        if self.particles.is_empty() {
            return Vec::new();
        }
        let mut scratch = Vec::new();
        let mean = weighted_centre(&self.particles);
        let wide = weighted_radius(&self.particles, mean, 0.95, &mut scratch) > Self::MODE_SEARCH_RADIUS;
        let mut finder = ModeFinder::default();
        let modes = wide.then(|| finder.find(&self.particles));
        let members: Vec<&Particle> = self
            .particles
            .iter()
            .filter(|p| modes.as_ref().is_none_or(|modes| finder.in_heaviest(modes, p.pos)))
            .collect();
        let total: f64 = members.iter().map(|p| p.weight).sum();
        if total.is_nan() || total <= 0.0 {
            return self.best_line_path();
        }
        let (mut pos, mut sin, mut cos, mut scale, mut gyro_scale) = ([0.0; 3], 0.0, 0.0, 0.0, 0.0);
        for p in &members {
            let w = p.weight / total;
            for (a, b) in pos.iter_mut().zip(p.pos) {
                *a += w * b;
            }
            let (s, c) = p.offset.sin_cos();
            (sin, cos) = (sin + w * s, cos + w * c);
            scale += w * p.scale;
            gyro_scale += w * p.gyro_scale;
        }
        let last = Rebuilt {
            x: pos[0],
            y: pos[1],
            z: pos[2],
            heading: wrap_angle(m.heading + sin.atan2(cos)),
        };
        let lines: Vec<_> = members.iter().map(|p| (p.history, p.weight)).collect();
        let mut kept = self.with_smoothed_past(self.histories.weighted_means(&lines));
        // Before the last lag, the fixed-lag smoother's poses.
        for (k, lagged) in kept.iter_mut().zip(&self.lagged) {
            *k = *lagged;
        }
        self.points(&kept, last, LineErrors { scale, gyro_scale })
    }

    /// The best particle's whole line (the highest log-likelihood since the start), one point
    /// per fused message: one sample of the smoothed path, where [`Self::path`] is its mean.
    pub fn best_line_path(&self) -> Vec<PathPoint> {
        let (Some(best), Some(m)) = (self.best(), self.inputs.last()) else {
            return Vec::new();
        };
        let last = Rebuilt {
            x: best.pos[0],
            y: best.pos[1],
            z: best.pos[2],
            heading: wrap_angle(m.heading + best.offset),
        };
        let errors = LineErrors {
            scale: best.scale,
            gyro_scale: best.gyro_scale,
        };
        let kept = self.with_smoothed_past(self.histories.poses(&best.history));
        self.points(&kept, last, errors)
    }

    /// The path through `kept` (one pose per kept input) ending at `last`, one point per input.
    fn points(&self, kept: &[crate::ancestry::Pose], last: Rebuilt, errors: LineErrors) -> Vec<PathPoint> {
        rebuild(kept, &self.kept_at, last, &self.inputs, errors, &self.noise)
            .iter()
            .zip(&self.inputs)
            .map(|(pose, input)| PathPoint {
                seq: input.seq,
                t: input.t,
                x: pose.x,
                y: pose.y,
                z: pose.z,
                level: self.level_of(pose.z),
                heading: pose.heading,
            })
            .collect()
    }

    /// The learned map: counts of the best particle, as a prior for a later walk on this grid.
    /// Folded counts (alike floors) are written out on every floor the walk has been on.
    pub fn learned_map(&self) -> PriorMap {
        let mut map = PriorMap {
            grid: Some(self.grid),
            counters: Default::default(),
        };
        if let Some(best) = self.best() {
            best.counts.for_each(&self.maps, |id, c| {
                self.unfold(id, |id| add_counts(&mut map, id, c, 1.0))
            });
        }
        self.add_merged_ground(&mut map);
        map
    }

    /// The learned map as the weight-averaged counts of all particles.
    pub fn learned_map_merged(&self) -> PriorMap {
        let mut map = PriorMap {
            grid: Some(self.grid),
            counters: Default::default(),
        };
        for p in &self.particles {
            p.counts.for_each(&self.maps, |id, c| {
                self.unfold(id, |id| add_counts(&mut map, id, c, p.weight))
            });
        }
        self.add_merged_ground(&mut map);
        map
    }

    /// Adds the merged counts of the ground the cloud left to a learned map: every particle's map
    /// held them before they were merged.
    fn add_merged_ground(&self, map: &mut PriorMap) {
        self.merged.for_each(|id, c| {
            self.unfold(id, |id| {
                let entry = map.counters.entry(id).or_insert([0.0; 8]);
                for (e, n) in entry.iter_mut().zip(c) {
                    *e += *n;
                }
            })
        });
    }

    /// Calls `f` with every real prism a counted prism stands for.
    fn unfold(&self, id: PrismId, mut f: impl FnMut(PrismId)) {
        match &self.fold {
            Some(fold) => fold.unfold(id, f),
            None => f(id),
        }
    }

    /// Heap bytes held by the particles, the stores of their maps and histories (shared parts
    /// once; nodes that died since the last collection included) and the fused messages.
    pub fn memory_bytes(&self) -> usize {
        self.memory().total()
    }

    /// Poses the particles' lines reach (what the history store must keep), counted by a walk
    /// over them: for diagnostics and tests, not for every message.
    pub fn live_poses(&self) -> usize {
        self.histories.reachable(self.particles.iter().map(|p| p.history))
    }

    /// What [`Self::memory_bytes`] is made of.
    pub fn memory(&self) -> FilterMemory {
        FilterMemory {
            particles: (self.particles.capacity() + self.resampled.capacity()) * std::mem::size_of::<Particle>(),
            maps: self.maps.memory_bytes(),
            merged: self.merged.memory_bytes(),
            map_nodes: self.maps.node_counts(),
            histories: self.histories.memory_bytes(),
            poses: self.histories.poses_in_use(),
            inputs: self.inputs.capacity() * std::mem::size_of::<NavShoeMessage>()
                + self.kept_at.capacity() * std::mem::size_of::<u32>()
                + self.lagged.capacity() * std::mem::size_of::<crate::ancestry::Pose>(),
        }
    }

    /// Switches how maps are copied at the next resamplings (benchmarks warm up copying on
    /// write, then measure the deep-copy baseline from the same state).
    #[cfg(any(test, feature = "bench"))]
    pub fn set_map_copy(&mut self, copy: MapCopy) {
        self.map_copy = copy;
    }

    pub fn grid(&self) -> HexGrid {
        self.grid
    }

    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    pub fn stats(&self) -> &FilterStats {
        &self.stats
    }
}

fn add_counts(map: &mut PriorMap, id: PrismId, counts: &FaceCounts, weight: f64) {
    let entry = map.counters.entry(id).or_insert([0.0; 8]);
    for (e, n) in entry.iter_mut().zip(counts) {
        *e += (weight * *n as f64) as f32;
    }
}

#[cfg(test)]
mod tests;
