//! The ground the cloud has left, merged over all particles into one map they all share, as a
//! prior: what keeps a filter within its memory budget on any walk.
//!
//! Each particle's map holds the counts of all the ground its line has walked; where the lines
//! have not merged into one ancestor (new ground gives every particle the same weight, so a
//! straight walk never resamples) every particle holds its own copy of every tile, and memory grows
//! with particles times distance. So each particle keeps its own counts only within a keep box
//! around its own prism (the keep distance along each axis of the grid, [`KEEP_HEIGHT`] up and
//! down); beyond it they are taken out of its map and added here, weighted by the particle's
//! weight. A particle that walks there later reads them as pseudo-counts on top of the prior's
//! ([`MergedGround::add_to`]): the cloud's consensus about that ground instead of its own
//! hypothesis. What is lost is the difference between the particles' hypotheses there, which is
//! what a loop closure weighs; so the keep distance starts generous ([`MERGE_DISTANCE`]), halves
//! only while a pass leaves the filter over [`LIVE_AFTER`] of its budget, and grows back when it
//! is well under.
//!
//! Why it holds for any walk: the keep distance never goes below the one at which every map,
//! however its particle walked, fits ([`hard_distance`]: the tiles and branches of a full box,
//! times the particles). A pass runs every [`MERGE_EVERY`] messages once the filter holds
//! [`PASS_AT`] of its budget, at once past [`URGENT_AT`], and collects the store after it, so it
//! leaves at most [`LIVE_AFTER`] of the budget; what the store keeps to grow is a quarter of what
//! is in use. The particles' lines of kept poses are cut at the same passes (the filter's). Not
//! bounded by the particles: this map and the fused messages, which grow with the walk (tens of
//! bytes a metre).
//!
//! Deterministic: the pass walks the maps in a fixed order, and this map is keyed by prism with a
//! fixed hash.

use std::collections::HashMap;
use std::hash::BuildHasherDefault;

use crate::counts::{MapStore, TileRect};
use crate::hexgrid::{Face, HexGrid, PrismId};
use crate::particle::Particle;
use crate::transition::{PrismAlpha, PrismHasher};

/// Messages between two passes while the filter holds [`PASS_AT`] of its budget: each pass takes
/// what the cloud left in that time, so that no single update pays for much.
pub const MERGE_EVERY: u32 = 60;

/// The keep distance a filter starts with, and the most it grows back to (metres, along each axis
/// of the grid): a loop closure within it still weighs each particle's own hypothesis.
pub const MERGE_DISTANCE: f64 = 40.0;

/// How far up and down a particle keeps its own counts, metres (no more than the keep distance):
/// a flight of stairs above and below, the whole of the floor it is on.
pub const KEEP_HEIGHT: f64 = 4.0;

/// A keep distance below this is none: each particle keeps its own lattice cell on its own layer
/// (the last resort, whose size the budget must fit).
const LEAST_DISTANCE: f64 = 0.5;

/// Share of the budget past which a pass runs every [`MERGE_EVERY`] messages.
pub const PASS_AT: f64 = 0.5;
/// Share of the budget past which a pass runs at once.
pub const URGENT_AT: f64 = 0.7;
/// Share of the budget a pass leaves at most: it halves the keep distance and passes again
/// until the filter holds no more (a full box at [`hard_distance`] fits in it).
pub const LIVE_AFTER: f64 = 0.35;

/// Share of the budget the merged map may hold: past it, its prisms of the least counts are
/// dropped (the threshold doubling until it fits), those the cloud agreed on least.
pub const MERGED_AT_MOST: f64 = 0.1;

/// Keep boxes are centred on a lattice of this many prisms along q and r: particles close to
/// each other keep the same box, so a branch they share is cut and copied once for all of them.
const BOX_LATTICE: i32 = 8;

/// Bytes of a tile, a branch and a small branch ([`crate::counts`]): the worst case of a map.
const TILE_BYTES: f64 = 40.0;
const BRANCH_BYTES: f64 = 72.0;
const SMALL_BRANCH_BYTES: f64 = 32.0;

/// A merged prism whose counts sum to less than this is dropped: next to `alpha0` on every face it
/// says nothing, and without a floor the merged map would grow with the cloud's spread.
const MIN_MERGED_SUM: f32 = 0.05;

/// A merged counter past this halves its prism's eight, as a particle's own counters do.
const MAX_MERGED: f32 = 255.0;

/// What the merge passes did, for the filter's statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MergeStats {
    pub passes: u64,
    /// Tiles taken out of the maps (a tile lost by maps of different boxes counts once for each).
    pub tiles: u64,
    /// The keep distance of the last pass, metres.
    pub distance: f64,
    /// The smallest keep distance the budget may need ([`hard_distance`]), metres.
    pub hard_distance: f64,
    /// The least budget that holds for the particles whatever the walk ([`least_budget_bytes`]),
    /// bytes besides what the filter holds outside its maps.
    pub least_budget: f64,
    /// The least sum of counts a merged prism kept at the last pass that had to drop some to
    /// fit ([`MERGED_AT_MOST`]); 0 before.
    pub least_merged: f32,
}

/// The merged counts of the ground the cloud has left, keyed as the particles' maps are.
#[derive(Clone, Default)]
pub struct MergedGround {
    counts: HashMap<PrismId, [f32; Face::COUNT], BuildHasherDefault<PrismHasher>>,
    since_pass: u32,
    /// The keep distance now, metres (0 before the first pass).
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

    /// After a message, with the filter holding `other` bytes besides the map store and this map
    /// against a budget of `budget` bytes (0: no bound): runs a pass when one is due (see the
    /// module's comment), which takes each particle's ground outside its keep box, collects the
    /// store, and halves the keep distance and passes again while the filter holds more than
    /// [`LIVE_AFTER`] of its budget. Returns None when no pass ran, else whether anything was
    /// taken.
    pub fn bound(
        &mut self,
        budget: usize,
        other: usize,
        particles: &mut [Particle],
        maps: &mut MapStore,
        grid: &HexGrid,
    ) -> Option<bool> {
        self.since_pass = self.since_pass.saturating_add(1);
        if budget == 0 || particles.is_empty() {
            return None;
        }
        let budget = budget as f64;
        let held = |merged: &Self, maps: &MapStore| (other + maps.in_use_bytes() + merged.memory_bytes()) as f64;
        let now = held(self, maps);
        let due = self.since_pass >= MERGE_EVERY && now > PASS_AT * budget;
        if !(due || now > URGENT_AT * budget) {
            return None;
        }
        self.since_pass = 0;
        let target = LIVE_AFTER * budget;
        let hard = hard_distance(target - other as f64 - MERGED_AT_MOST * budget, particles.len(), grid);
        if self.distance == 0.0 {
            self.distance = MERGE_DISTANCE;
        }
        self.distance = self.distance.max(hard);
        let mut taken = 0;
        loop {
            taken += self.take_outside_boxes(particles, maps, grid);
            self.fit(MERGED_AT_MOST * budget);
            let mut all: Vec<_> = particles.iter_mut().map(|p| &mut p.counts).collect();
            maps.collect(&mut all);
            let after = held(self, maps);
            if after <= target || self.distance <= hard {
                if after < target / 4.0 {
                    self.distance = (2.0 * self.distance).min(MERGE_DISTANCE.max(hard));
                }
                break;
            }
            self.distance /= 2.0;
            if self.distance < LEAST_DISTANCE {
                self.distance = 0.0;
            }
            self.distance = self.distance.max(hard);
        }
        self.stats.passes += 1;
        self.stats.tiles += taken as u64;
        self.stats.distance = self.distance;
        self.stats.hard_distance = hard;
        self.stats.least_budget = least_budget_bytes(particles.len());
        Some(taken > 0)
    }

    /// Drops the merged prisms of the least counts until the map holds at most `room` bytes.
    fn fit(&mut self, room: f64) {
        let mut least = MIN_MERGED_SUM;
        while self.memory_bytes() as f64 > room && !self.counts.is_empty() {
            least *= 2.0;
            self.counts.retain(|_, c| c.iter().sum::<f32>() >= least);
            self.counts.shrink_to_fit();
            self.stats.least_merged = least;
        }
    }

    /// Takes every particle's ground outside its keep box at the keep distance now into this map;
    /// returns the tiles taken.
    fn take_outside_boxes(&mut self, particles: &mut [Particle], maps: &mut MapStore, grid: &HexGrid) -> usize {
        let (margin, layers) = (margin_prisms(self.distance, grid), margin_layers(self.distance, grid));
        let mut boxes: Vec<TileRect> = Vec::new();
        let mut index: HashMap<TileRect, usize> = HashMap::new();
        let mut kept: Vec<_> = particles
            .iter_mut()
            .map(|p| {
                let keep = keep_box(p.prism, margin, layers);
                let i = *index.entry(keep).or_insert_with(|| {
                    boxes.push(keep);
                    boxes.len() - 1
                });
                (&mut p.counts, p.weight, i)
            })
            .collect();
        let mut taken = maps.take_outside(&mut kept, &boxes);
        // The copies of one tile in the maps that lost it, summed, then kept only if they say
        // something next to alpha0 (or add to a merged prism): a wide cloud hands over millions
        // of prisms that one particle alone crossed, and the table must not hold them even for
        // the pass.
        taken.sort_unstable_by_key(|&(tile, key, w)| (key, tile, w.to_bits()));
        let mut read = 0;
        for same in taken.chunk_by(|a, b| a.1 == b.1) {
            let mut sums: Vec<(PrismId, [f64; Face::COUNT])> = Vec::new();
            for &(tile, key, w) in same {
                // Tiles lie in the store in no order the keys follow: fetch the one a few places on.
                if let Some(&(ahead, ..)) = taken.get(read + crate::counts::PREFETCH_AHEAD) {
                    maps.prefetch_tile(ahead);
                }
                read += 1;
                maps.read_tile(tile, key, |id, c| {
                    let at = match sums.iter().position(|(p, _)| *p == id) {
                        Some(i) => i,
                        None => {
                            sums.push((id, [0.0; Face::COUNT]));
                            sums.len() - 1
                        }
                    };
                    for (s, n) in sums[at].1.iter_mut().zip(c) {
                        *s += w * f64::from(*n);
                    }
                });
            }
            for (id, sum) in sums {
                match self.counts.get_mut(&id) {
                    Some(merged) => merge_into(merged, &sum),
                    None if sum.iter().sum::<f64>() >= f64::from(MIN_MERGED_SUM) => {
                        merge_into(self.counts.entry(id).or_insert([0.0; Face::COUNT]), &sum)
                    }
                    None => {}
                }
            }
        }
        taken.len()
    }
}

/// Adds the weighted counters `sum` to the merged ones `into`.
fn merge_into(into: &mut [f32; Face::COUNT], sum: &[f64; Face::COUNT]) {
    for (m, n) in into.iter_mut().zip(sum) {
        *m += *n as f32;
    }
    if into.iter().any(|&m| m > MAX_MERGED) {
        for m in into.iter_mut() {
            *m /= 2.0;
        }
    }
}

/// Steps of q and of r at most `distance` metres away in any direction (x = sqrt(3) R (q + r / 2),
/// y = 1.5 R r).
fn margin_prisms(distance: f64, grid: &HexGrid) -> i32 {
    let radius = grid.radius;
    (distance * (1.0 / (3f64.sqrt() * radius) + 1.0 / (3.0 * radius))).ceil() as i32
}

/// Layers kept above and below a particle's own at keep distance `distance`: [`KEEP_HEIGHT`], or
/// the distance if it is less.
fn margin_layers(distance: f64, grid: &HexGrid) -> i32 {
    (distance.min(KEEP_HEIGHT) / grid.layer_height).ceil() as i32
}

/// The box a particle at `prism` keeps: its lattice cell widened by `margin` prisms along q and r,
/// and `layers` layers up and down.
fn keep_box(prism: PrismId, margin: i32, layers: i32) -> TileRect {
    let cell = |v: i32| v.div_euclid(BOX_LATTICE) * BOX_LATTICE;
    let (q, r) = (cell(prism.q), cell(prism.r));
    TileRect::of_prisms(
        (q.saturating_sub(margin), q.saturating_add(BOX_LATTICE - 1 + margin)),
        (r.saturating_sub(margin), r.saturating_add(BOX_LATTICE - 1 + margin)),
        (prism.layer.saturating_sub(layers), prism.layer.saturating_add(layers)),
    )
}

/// The most bytes one map can hold within a keep box of `margin` prisms and `layers` layers up and
/// down, however its particle walked: every tile of the box, and at each trie level (16 at most)
/// the branches whose ground meets the box. A range of `span` coordinates meets at most
/// 2 span / 2^b + 2 blocks of 2^b zig-zag codes (a range and its mirror image across zero), and
/// never more than `span`; a level holds no more branches than the one below it; a branch is a
/// small one (four children at most) unless the blocks below it can give it more.
pub fn map_bytes_bound(margin: i32, layers: i32) -> f64 {
    let span = f64::from((2 * margin + BOX_LATTICE) / crate::counts::TILE_SIDE + 1);
    let depth = f64::from(2 * layers + 1);
    let blocks = |span: f64, bits: u32| (2.0 * span / f64::from(1u32 << bits.min(31)) + 2.0).min(span);
    let mut bytes = TILE_BYTES * span * span * depth;
    // Blocks met along q (and r) and along the layers by the level below, and its branches.
    let (mut plane, mut height, mut below) = (span, depth, f64::INFINITY);
    for level in 0..16u32 {
        let plane_bits = (2 * (1 + level.div_ceil(2))).min(18);
        let layer_bits = (4 * (level / 2)).min(28);
        let layer_digit = level >= 2 && level % 2 == 0;
        let children = if layer_digit {
            height.min(16.0)
        } else {
            plane.min(4.0).powi(2)
        };
        let (next_plane, next_height) = (blocks(span, plane_bits), blocks(depth, layer_bits));
        let branches = (next_plane.powi(2) * next_height).min(below);
        bytes += branches
            * if children > 4.0 {
                BRANCH_BYTES
            } else {
                SMALL_BRANCH_BYTES
            };
        (plane, height, below) = (next_plane, next_height, branches);
    }
    bytes
}

/// The smallest keep distance the budget needs: the largest (in steps of half a metre, up to
/// [`MERGE_DISTANCE`]) at which `particles` full keep boxes fit in `room` bytes; 0 if none does
/// (each particle then keeps its own lattice cell on its own layer, which a budget must fit:
/// [`least_budget_bytes`]).
pub fn hard_distance(room: f64, particles: usize, grid: &HexGrid) -> f64 {
    let fits = |d: f64| particles as f64 * map_bytes_bound(margin_prisms(d, grid), margin_layers(d, grid)) <= room;
    let mut d = MERGE_DISTANCE;
    while d >= LEAST_DISTANCE && !fits(d) {
        d -= 0.5;
    }
    if d < LEAST_DISTANCE { 0.0 } else { d }
}

/// The least budget the bound holds for with `particles` particles, bytes besides what the
/// filter holds outside its maps: their last-resort boxes and the merged map in [`LIVE_AFTER`] of it.
pub fn least_budget_bytes(particles: usize) -> f64 {
    particles as f64 * map_bytes_bound(0, 0) / (LIVE_AFTER - MERGED_AT_MOST)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A map with every prism of a full keep box crossed (across zero, where the zig-zag codes of
    /// both signs interleave, and far from it) holds no more than the bound the hard distance is
    /// computed from, and not much less: the bound is what a budget can rely on.
    #[test]
    fn a_full_keep_box_holds_no_more_than_its_bound() {
        for (margin, layers, centre) in [(3, 1, (0, 0, 0)), (12, 2, (-3, 5, 0)), (23, 1, (4000, -9000, 7))] {
            let mut store = MapStore::new();
            let mut map = store.new_map();
            let keep = keep_box(
                PrismId {
                    q: centre.0,
                    r: centre.1,
                    layer: centre.2,
                },
                margin,
                layers,
            );
            let mut prisms = 0;
            for q in keep.q.0 * 2..=keep.q.1 * 2 + 1 {
                for r in keep.r.0 * 2..=keep.r.1 * 2 + 1 {
                    for layer in keep.layer.0..=keep.layer.1 {
                        map.add(&mut store, PrismId { q, r, layer }, Face(0));
                        prisms += 1;
                    }
                }
            }
            let (held, bound) = (store.in_use_bytes() as f64, map_bytes_bound(margin, layers));
            assert!(held <= bound, "margin {margin}: {held} bytes over the bound {bound}");
            assert!(
                held > bound / 8.0,
                "margin {margin}: {held} bytes, bound {bound}: too loose"
            );
            assert!(prisms as f64 * 10.0 < held, "{prisms} prisms in {held} bytes");
        }
    }

    /// The hard distance is the largest at which the particles' full boxes fit, falling with the
    /// budget and with the particles.
    #[test]
    fn the_hard_distance_fits_the_particles_full_boxes_in_the_room() {
        let grid = HexGrid::new(0.5, 0.5, 0.0);
        let bytes = |d: f64| 1000.0 * map_bytes_bound(margin_prisms(d, &grid), margin_layers(d, &grid));
        let d = hard_distance(100e6, 1000, &grid);
        assert!(d > 1.0 && d < MERGE_DISTANCE, "{d} m");
        assert!(bytes(d) <= 100e6 && bytes(d + 0.5) > 100e6);
        assert!(hard_distance(100e6, 500, &grid) > d);
        assert!(hard_distance(30e6, 1000, &grid) < d);
        assert_eq!(hard_distance(1e3, 10_000, &grid), 0.0);
        assert!(least_budget_bytes(10_000) < 300e6, "{}", least_budget_bytes(10_000));
        assert_eq!(hard_distance(1e12, 10, &grid), MERGE_DISTANCE);
    }
}
