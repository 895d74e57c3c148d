//! The ground the cloud has left, merged over all particles into one map they all share, as a
//! prior: what keeps a filter within its memory budget on a long walk of new ground.
//!
//! Each particle's map holds the counts of all the ground its line has walked; where the lines
//! have not merged into one ancestor (new ground gives every particle the same weight, so a
//! straight walk never resamples) every particle holds its own copy of every tile, and memory grows
//! with particles times distance. Ground far from every particle is where no particle will be for
//! a while: once the filter holds more than a quarter of its budget, every [`MERGE_EVERY`]
//! messages the tiles farther than the merge distance from the cloud are taken out of all maps
//! and their counts, weighted by the particles that held them, added here. A particle that comes
//! back later reads them as pseudo-counts on top of the prior's ([`MergedGround::add_to`]): the
//! cloud's consensus about that ground instead of its own hypothesis. What is lost is the
//! difference between the particles' hypotheses there, which is what a loop closure weighs; so
//! the distance is generous and halves only while the filter stays over its budget. At the same
//! passes the particles' lines of kept poses are cut to their last few: the non-real-time path
//! before them is the fixed-lag smoother's, which does not need them.
//!
//! Deterministic: the pass walks the maps in a fixed order, and this map is keyed by prism with a
//! fixed hash.

use std::collections::HashMap;
use std::hash::BuildHasherDefault;

use crate::counts::{FaceCounts, MapStore, TileRect};
use crate::hexgrid::{Face, HexGrid, PrismId};
use crate::particle::Particle;
use crate::transition::{PrismAlpha, PrismHasher};

/// Messages between two merge passes: each pass takes what the cloud left in that time, so that
/// no single update pays for much.
pub const MERGE_EVERY: u32 = 60;

/// Ground farther than this from every particle (metres, along each axis of the grid) is merged
/// when the filter is over a quarter of its budget: a loop closure within it still weighs each
/// particle's own hypothesis.
pub const MERGE_DISTANCE: f64 = 40.0;

/// The merge distance does not shrink below this while the filter is over its budget, metres.
pub const MIN_MERGE_DISTANCE: f64 = 5.0;

/// A merged prism whose counts sum to less than this is dropped: next to `alpha0` on every face it
/// says nothing, and without a floor the merged map would grow with the cloud's spread.
const MIN_MERGED_SUM: f32 = 0.05;

/// A merged counter past this halves its prism's eight, as a particle's own counters do.
const MAX_MERGED: f32 = 255.0;

/// What the merge passes did, for the filter's statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MergeStats {
    pub passes: u64,
    /// Distinct tiles taken out of the maps.
    pub tiles: u64,
    /// The merge distance of the last pass, metres.
    pub distance: f64,
}

/// The merged counts of the ground the cloud has left, keyed as the particles' maps are.
#[derive(Clone, Default)]
pub struct MergedGround {
    counts: HashMap<PrismId, [f32; Face::COUNT], BuildHasherDefault<PrismHasher>>,
    since_pass: u32,
    /// The merge distance now, metres (0 before the first pass).
    distance: f64,
    stats: MergeStats,
}

impl MergedGround {
    /// Adds the merged counts of the prism the maps key `key` to `alpha`.
    #[inline]
    pub fn add_to(&self, key: PrismId, alpha: &mut PrismAlpha) {
        if self.counts.is_empty() {
            return;
        }
        if let Some(c) = self.counts.get(&key) {
            let mut faces = alpha.faces;
            for (a, n) in faces.iter_mut().zip(c) {
                *a += f64::from(*n);
            }
            *alpha = PrismAlpha::new(faces);
        }
    }

    /// Every merged prism with its counts.
    pub fn for_each(&self, mut f: impl FnMut(PrismId, &[f32; Face::COUNT])) {
        let mut keys: Vec<&PrismId> = self.counts.keys().collect();
        keys.sort();
        for k in keys {
            f(*k, &self.counts[k]);
        }
    }

    pub fn stats(&self) -> MergeStats {
        self.stats
    }

    /// Heap bytes held (the table's capacity).
    pub fn memory_bytes(&self) -> usize {
        self.counts.capacity() * (std::mem::size_of::<(PrismId, [f32; Face::COUNT])>() + 1)
    }

    /// After a message: every [`MERGE_EVERY`] messages, when the filter holds `held` bytes, more
    /// than a quarter of `budget`, merges the ground farther than the merge distance from every
    /// particle. The distance starts at [`MERGE_DISTANCE`] and halves at each pass that finds the
    /// filter over its budget (down to [`MIN_MERGE_DISTANCE`]), growing back once it is under half
    /// of it. Returns None between passes, else whether anything was taken (the store then has
    /// garbage to collect).
    pub fn bound(
        &mut self,
        budget: usize,
        held: usize,
        particles: &mut [Particle],
        maps: &mut MapStore,
        grid: &HexGrid,
    ) -> Option<bool> {
        self.since_pass += 1;
        if budget == 0 || self.since_pass < MERGE_EVERY || held < budget / 4 || particles.is_empty() {
            return None;
        }
        self.since_pass = 0;
        self.distance = if self.distance == 0.0 {
            MERGE_DISTANCE
        } else if held > budget {
            (self.distance / 2.0).max(MIN_MERGE_DISTANCE)
        } else if held < budget / 2 {
            (self.distance * 2.0).min(MERGE_DISTANCE)
        } else {
            self.distance
        };
        let keep = keep_rect(particles, grid, self.distance);
        let mut weighted: Vec<_> = particles.iter_mut().map(|p| (&mut p.counts, p.weight)).collect();
        let mut touched = Vec::new();
        let counts = &mut self.counts;
        let taken = maps.take_outside(&mut weighted, &keep, |id, c, w| {
            merge_into(counts.entry(id).or_insert([0.0; Face::COUNT]), c, w);
            touched.push(id);
        });
        for id in touched {
            if let Some(c) = self.counts.get(&id)
                && c.iter().sum::<f32>() < MIN_MERGED_SUM
            {
                self.counts.remove(&id);
            }
        }
        self.stats.passes += 1;
        self.stats.tiles += taken as u64;
        self.stats.distance = self.distance;
        Some(taken > 0)
    }
}

/// Adds `w` times the counters `c` to the merged ones `into`.
fn merge_into(into: &mut [f32; Face::COUNT], c: &FaceCounts, w: f64) {
    for (m, n) in into.iter_mut().zip(c) {
        *m += (w * f64::from(*n)) as f32;
    }
    if into.iter().any(|&m| m > MAX_MERGED) {
        for m in into.iter_mut() {
            *m /= 2.0;
        }
    }
}

/// The tiles kept in the particles' maps: the rectangle of the grid's axial coordinates around
/// every particle's prism, widened by `distance` metres along each axis.
fn keep_rect(particles: &[Particle], grid: &HexGrid, distance: f64) -> TileRect {
    let (mut q, mut r) = ((i32::MAX, i32::MIN), (i32::MAX, i32::MIN));
    for p in particles {
        q = (q.0.min(p.prism.q), q.1.max(p.prism.q));
        r = (r.0.min(p.prism.r), r.1.max(p.prism.r));
    }
    // x = sqrt(3) R (q + r / 2), y = 1.5 R r: a point `distance` away in any direction is at most
    // this many steps of q and of r away.
    let radius = grid.radius;
    let margin = (distance * (1.0 / (3f64.sqrt() * radius) + 1.0 / (3.0 * radius))).ceil() as i32;
    TileRect::of_prisms(
        (q.0.saturating_sub(margin), q.1.saturating_add(margin)),
        (r.0.saturating_sub(margin), r.1.saturating_add(margin)),
    )
}
