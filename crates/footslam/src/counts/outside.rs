//! Taking the ground outside each map's own keep box out of every map at once, each prism's
//! counters handed over with the summed weight of the maps that lost them (what
//! [`crate::merged_ground`] keeps).
//!
//! The maps are one graph of shared nodes, and maps that share a node may keep different boxes
//! around it, so the pass has two halves:
//! - **Hand-over**, on the graph as it is: one trie level at a time from the top, the (node, box)
//!   pairs reached are sorted and their duplicates merged, their weights summed (the maps reaching
//!   a node by different parents are different maps: a map reaches a node at one place only). A
//!   branch wholly inside its box is left, one across the edge is walked into, one wholly outside
//!   is handed over: those are merged by node alone and walked to their tiles.
//! - **Cut**, map by map: the path across its box's edge is rebuilt without what lies outside. A
//!   branch the map owns changes in place (no other map reaches it); a shared one is copied, once
//!   per (node, box), under a tag no map holds (so that every map writing there copies it again,
//!   as after a resampling). A map's branches hang from branches it owns, so nothing it owns
//!   hangs from a copy.
//!
//! The work is what lies outside and the branches across the edges, not maps x nodes.

use std::collections::HashMap;

use super::key::{Extent, TileRect, extent, untile_key};
use super::store::Owner;
use super::{BITS, FaceCounts, MapStore, NO_KEY, NONE, PREFETCH_AHEAD, TILE_SIDE, TransitionCounts};
use crate::hexgrid::PrismId;

/// A node met on the walk: its reference, the key bits above its level, its keep box (an index;
/// 0 on the handed-over side, where boxes no longer matter) and its weight.
type Reached = (u32, u64, usize, f64);

/// Sorts `nodes` and merges those met more than once with the same box, summing their weights
/// (in a fixed order, the smallest first: the same sums bit for bit on every run; weights are
/// positive, so their bits sort as they do).
fn distinct(nodes: &mut Vec<Reached>) {
    nodes.sort_unstable_by_key(|&(node, _, keep, w)| (node, keep, w.to_bits()));
    nodes.dedup_by(|later, kept| {
        let same = later.0 == kept.0 && later.2 == kept.2;
        if same {
            kept.3 += later.3;
        }
        same
    });
}

/// Where the child at `key` of a branch at `level` lies against `keep`.
fn place(key: u64, level: u32, keep: &TileRect) -> Extent {
    if level == 0 {
        if keep.holds_tile(key) {
            Extent::Inside
        } else {
            Extent::Outside
        }
    } else {
        extent(key, level - 1, keep)
    }
}

/// One map to cut: the map, its weight, and the index of its keep box.
pub type Kept<'a> = (&'a mut TransitionCounts, f64, usize);

impl MapStore {
    /// Removes from every map of `maps` (with their weights and the index of their box in
    /// `boxes`) the tiles outside its box, and returns them as (tile, trie key, summed weight of
    /// maps that lost it); a tile may come more than once, the weights adding up to those of all
    /// maps that lost it. The tiles stay readable ([`Self::read_tile`]) until the next collection. All live maps must be given; their cached nodes are forgotten.
    pub fn take_outside(&mut self, maps: &mut [Kept], boxes: &[TileRect]) -> Vec<(u32, u64, f64)> {
        const LEVELS: usize = 16;
        let mut across: Vec<Vec<Reached>> = vec![Vec::new(); LEVELS];
        let mut outside: Vec<Vec<Reached>> = vec![Vec::new(); LEVELS];
        for (map, w, keep) in maps.iter_mut() {
            map.recent = (NO_KEY, NONE);
            map.recent_branch = (NO_KEY, NONE);
            if map.root == NONE {
                continue;
            }
            let level = map.height as usize - 1;
            match extent(0, map.height - 1, &boxes[*keep]) {
                Extent::Inside => {}
                Extent::Across => across[level].push((map.root, 0, *keep, *w)),
                Extent::Outside => outside[level].push((map.root, 0, 0, *w)),
            }
        }
        let mut taken = Vec::new();
        for level in (0..LEVELS as u32).rev() {
            let mut here = std::mem::take(&mut across[level as usize]);
            distinct(&mut here);
            for (i, &(branch, prefix, keep, w)) in here.iter().enumerate() {
                if let Some(&(ahead, ..)) = here.get(i + PREFETCH_AHEAD) {
                    self.prefetch_branch(ahead);
                }
                for (d, child) in self.children(branch).into_iter().enumerate() {
                    if child == NONE {
                        continue;
                    }
                    let key = prefix | (d as u64) << (BITS * level);
                    match place(key, level, &boxes[keep]) {
                        Extent::Inside => {}
                        Extent::Across => across[level as usize - 1].push((child, key, keep, w)),
                        Extent::Outside if level == 0 => taken.push((child, key, w)),
                        Extent::Outside => outside[level as usize - 1].push((child, key, 0, w)),
                    }
                }
            }
            let mut gone = std::mem::take(&mut outside[level as usize]);
            distinct(&mut gone);
            for (i, &(branch, prefix, _, w)) in gone.iter().enumerate() {
                if let Some(&(ahead, ..)) = gone.get(i + PREFETCH_AHEAD) {
                    self.prefetch_branch(ahead);
                }
                for (d, child) in self.children(branch).into_iter().enumerate() {
                    if child == NONE {
                        continue;
                    }
                    let key = prefix | (d as u64) << (BITS * level);
                    if level == 0 {
                        taken.push((child, key, w));
                    } else {
                        outside[level as usize - 1].push((child, key, 0, w));
                    }
                }
            }
        }
        // The cut, map by map, once the counts are handed over.
        let shared = self.fresh_owner();
        let mut copies: HashMap<(u32, usize), u32> = HashMap::new();
        for (map, _, keep) in maps.iter_mut() {
            if map.root == NONE {
                continue;
            }
            let keep_box = &boxes[*keep];
            let root = match extent(0, map.height - 1, keep_box) {
                Extent::Inside => map.root,
                Extent::Outside => NONE,
                Extent::Across => {
                    let mut cut = Cut {
                        keep: keep_box,
                        index: *keep,
                        owner: map.owner,
                        shared,
                        copies: &mut copies,
                    };
                    self.cut(map.root, map.height - 1, 0, &mut cut)
                }
            };
            map.root = root;
            if root == NONE {
                map.height = 0;
            }
        }
        taken
    }

    /// `branch` (across the edge of the box, at `level`, key bits `prefix` above it) without
    /// the tiles outside the box; `NONE` if nothing is left.
    fn cut(&mut self, branch: u32, level: u32, prefix: u64, cut: &mut Cut) -> u32 {
        let owned = self.owns_branch(branch, cut.owner);
        if !owned && let Some(&copy) = cut.copies.get(&(branch, cut.index)) {
            return copy;
        }
        let mut changes = Vec::new();
        let mut left = 0;
        for (d, child) in self.children(branch).into_iter().enumerate() {
            if child == NONE {
                continue;
            }
            let key = prefix | (d as u64) << (BITS * level);
            let now = match place(key, level, cut.keep) {
                Extent::Inside => child,
                Extent::Outside => NONE,
                Extent::Across => self.cut(child, level - 1, key, cut),
            };
            if now != child {
                changes.push((d, now));
            }
            left += usize::from(now != NONE);
        }
        let result = if changes.is_empty() {
            branch
        } else if left == 0 {
            NONE
        } else {
            self.with_children(branch, &changes, owned, cut.shared)
        };
        if !owned {
            cut.copies.insert((branch, cut.index), result);
        }
        result
    }

    /// Calls `merge` with every prism of `tile` (at trie key `key`) that has counts.
    pub fn read_tile(&self, tile: u32, key: u64, mut merge: impl FnMut(PrismId, &FaceCounts)) {
        let (tq, tr, layer) = untile_key(key);
        for (slot, c) in self.tile_counts(tile).iter().enumerate() {
            if c.iter().any(|&n| n > 0) {
                let q = tq * TILE_SIDE + slot as i32 / TILE_SIDE;
                let r = tr * TILE_SIDE + slot as i32 % TILE_SIDE;
                merge(PrismId { q, r, layer }, c);
            }
        }
    }
}

/// What the cut of one map carries down its trie.
struct Cut<'a> {
    keep: &'a TileRect,
    /// The box's index: copies of shared branches are made once per (branch, box).
    index: usize,
    owner: Owner,
    /// The tag of the copies (no map holds it).
    shared: Owner,
    copies: &'a mut HashMap<(u32, usize), u32>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hexgrid::Face;
    use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
    use std::collections::HashMap;

    fn listed(map: &TransitionCounts, store: &MapStore) -> HashMap<PrismId, FaceCounts> {
        let mut out = HashMap::new();
        map.for_each(store, |id, c| {
            out.insert(id, *c);
        });
        out
    }

    /// Maps that share most of their nodes, written at random over a few hundred metres of two
    /// layers, each keeping one of four boxes (maps sharing a node keep different ones): taking
    /// the ground outside leaves each map exactly its prisms inside its box, hands over every
    /// prism outside with the summed weight of the maps that lost it, leaves the maps writable
    /// and independent as before, and a collection afterwards frees what was taken.
    #[test]
    fn taking_the_outside_leaves_the_inside_and_hands_over_weighted_counts() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut store = MapStore::new();
        let mut maps = vec![store.new_map()];
        for step in 0..30_000 {
            let i = rng.random_range(0..maps.len());
            if step % 500 == 0 && maps.len() < 30 {
                let copy = store.share(&mut maps[i]);
                maps.push(copy);
                continue;
            }
            let id = PrismId {
                q: rng.random_range(-300..300),
                r: rng.random_range(-200..200),
                layer: rng.random_range(0..2),
            };
            maps[i].add(&mut store, id, Face(rng.random_range(0..8)));
        }
        let weights: Vec<f64> = (0..maps.len()).map(|i| 1.0 + i as f64 / 10.0).collect();
        let before: Vec<_> = maps.iter().map(|m| listed(m, &store)).collect();
        let boxes = [
            TileRect::of_prisms((-40, 90), (-130, 10), (0, 1)),
            TileRect::of_prisms((-40, 90), (-130, 10), (1, 1)),
            TileRect::of_prisms((20, 250), (-20, 60), (-3, 5)),
            TileRect::of_prisms((-300, -280), (190, 200), (0, 0)),
        ];
        let keeps = |m: usize| m % boxes.len();
        let inside = |m: usize, id: &PrismId| boxes[keeps(m)].holds_tile(super::super::key::locate(*id).0);
        let mut handed: HashMap<PrismId, [f64; 8]> = HashMap::new();
        let mut weighted: Vec<_> = maps
            .iter_mut()
            .zip(&weights)
            .enumerate()
            .map(|(m, (map, w))| (map, *w, keeps(m)))
            .collect();
        let taken = store.take_outside(&mut weighted, &boxes);
        for &(tile, key, w) in &taken {
            store.read_tile(tile, key, |id, c| {
                let e = handed.entry(id).or_insert([0.0; 8]);
                for (e, n) in e.iter_mut().zip(c) {
                    *e += w * f64::from(*n);
                }
            });
        }
        assert!(taken.len() > 1000, "{} tiles taken", taken.len());
        let mut expected: HashMap<PrismId, [f64; 8]> = HashMap::new();
        for (m, (map, w)) in maps.iter().zip(&weights).enumerate() {
            let kept: HashMap<_, _> = before[m]
                .iter()
                .filter(|(id, _)| inside(m, id))
                .map(|(k, v)| (*k, *v))
                .collect();
            assert_eq!(listed(map, &store), kept, "map {m} keeps its inside, and only it");
            for (id, c) in before[m].iter().filter(|(id, _)| !inside(m, id)) {
                let e = expected.entry(*id).or_insert([0.0; 8]);
                for (e, n) in e.iter_mut().zip(c) {
                    *e += w * f64::from(*n);
                }
            }
        }
        assert_eq!(handed.len(), expected.len());
        for (id, e) in &expected {
            let h = handed[id];
            for f in 0..8 {
                assert!((h[f] - e[f]).abs() < 1e-9, "{id:?} face {f}: {} vs {}", h[f], e[f]);
            }
        }
        // The maps go on as before, independent: each writes one crossing inside its box (where
        // they shared nodes, some of them copies made by the cut) and one far outside, and sees
        // its own two and no other's; a collection frees the taken tiles.
        let held = store.node_counts().tiles;
        let near = PrismId { q: 60, r: 0, layer: 1 };
        let far = PrismId {
            q: 280,
            r: 150,
            layer: 1,
        };
        for (m, map) in maps.iter_mut().enumerate() {
            map.add(&mut store, near, Face((m % 8) as u8));
            map.add(&mut store, far, Face(2));
        }
        let mut all: Vec<_> = maps.iter_mut().collect();
        store.collect(&mut all);
        assert!(
            store.node_counts().tiles < held / 2,
            "{} of {held} tiles",
            store.node_counts().tiles
        );
        for (m, map) in maps.iter_mut().enumerate() {
            let mut expected: HashMap<_, _> = before[m]
                .iter()
                .filter(|(id, _)| inside(m, id))
                .map(|(k, v)| (*k, *v))
                .collect();
            expected.entry(near).or_insert([0; 8])[m % 8] += 1;
            expected.entry(far).or_insert([0; 8])[2] += 1;
            assert_eq!(listed(map, &store), expected, "map {m} after its writes");
        }
    }
}
