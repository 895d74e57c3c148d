//! Taking the ground outside a rectangle out of every map at once, each prism's counters handed
//! over with the summed weight of the maps that held them (what [`crate::merged_ground`] keeps).
//!
//! The maps are one graph of shared nodes, so the walk goes over distinct nodes, one trie level
//! at a time from the top: at each level the nodes reached are sorted and their duplicates merged,
//! their weights summed (the maps reaching a node by different parents are different maps: a map
//! reaches a node at one place only). A branch wholly inside the rectangle is left alone, one
//! across its edge is walked into, and one wholly outside is cut from its parent in place (every
//! map reaching the parent loses it alike, so owner tags do not matter) and walked to its tiles.
//! The work is what lies outside and the branches across the edge, not maps times nodes.

use super::key::{Extent, TileRect, extent, untile_key};
use super::{BITS, FaceCounts, MapStore, NO_KEY, NONE, TILE_SIDE, TransitionCounts};
use crate::hexgrid::PrismId;

/// A node met on the walk: its reference, the key bits above its level, and its weight.
type Reached = (u32, u64, f64);

/// Sorts `nodes` and merges those met more than once, summing their weights (in a fixed order:
/// the same sums bit for bit on every run).
fn distinct(nodes: &mut Vec<Reached>) {
    nodes.sort_by_key(|&(node, _, _)| node);
    nodes.dedup_by(|later, kept| {
        let same = later.0 == kept.0;
        if same {
            kept.2 += later.2;
        }
        same
    });
}

impl MapStore {
    /// Removes from every map of `maps` (with their weights) the tiles outside `keep`, all layers,
    /// and calls `merge` with every prism of them that has counts, its counters and the summed
    /// weight of the maps that held it. Returns the tiles taken (distinct nodes). All live maps
    /// must be given; their cached nodes are forgotten.
    pub fn take_outside(
        &mut self,
        maps: &mut [(&mut TransitionCounts, f64)],
        keep: &TileRect,
        mut merge: impl FnMut(PrismId, &FaceCounts, f64),
    ) -> usize {
        const LEVELS: usize = 16;
        let mut across: Vec<Vec<Reached>> = vec![Vec::new(); LEVELS];
        let mut outside: Vec<Vec<Reached>> = vec![Vec::new(); LEVELS];
        for (map, w) in maps.iter_mut() {
            map.recent = (NO_KEY, NONE);
            map.recent_branch = (NO_KEY, NONE);
            if map.root == NONE {
                continue;
            }
            let level = map.height - 1;
            match extent(0, level, keep) {
                Extent::Inside => {}
                Extent::Across => across[level as usize].push((map.root, 0, *w)),
                Extent::Outside => {
                    outside[level as usize].push((map.root, 0, *w));
                    map.root = NONE;
                    map.height = 0;
                }
            }
        }
        let mut taken = 0;
        for level in (0..LEVELS as u32).rev() {
            let mut here = std::mem::take(&mut across[level as usize]);
            distinct(&mut here);
            for &(branch, prefix, w) in &here {
                for (d, child) in self.children(branch).into_iter().enumerate() {
                    if child == NONE {
                        continue;
                    }
                    let key = prefix | (d as u64) << (BITS * level);
                    let place = if level == 0 {
                        if keep.holds_tile(key) {
                            Extent::Inside
                        } else {
                            Extent::Outside
                        }
                    } else {
                        extent(key, level - 1, keep)
                    };
                    match place {
                        Extent::Inside => {}
                        Extent::Across => across[level as usize - 1].push((child, key, w)),
                        Extent::Outside => {
                            self.remove_child(branch, d);
                            if level == 0 {
                                taken += 1;
                                self.hand_over(child, key, w, &mut merge);
                            } else {
                                outside[level as usize - 1].push((child, key, w));
                            }
                        }
                    }
                }
            }
            let mut gone = std::mem::take(&mut outside[level as usize]);
            distinct(&mut gone);
            for &(branch, prefix, w) in &gone {
                for (d, child) in self.children(branch).into_iter().enumerate() {
                    if child == NONE {
                        continue;
                    }
                    let key = prefix | (d as u64) << (BITS * level);
                    if level == 0 {
                        taken += 1;
                        self.hand_over(child, key, w, &mut merge);
                    } else {
                        outside[level as usize - 1].push((child, key, w));
                    }
                }
            }
        }
        taken
    }

    /// Calls `merge` with every prism of `tile` (at trie key `key`) that has counts.
    fn hand_over(&self, tile: u32, key: u64, w: f64, merge: &mut impl FnMut(PrismId, &FaceCounts, f64)) {
        let (tq, tr, layer) = untile_key(key);
        for (slot, c) in self.tile_counts(tile).iter().enumerate() {
            if c.iter().any(|&n| n > 0) {
                let q = tq * TILE_SIDE + slot as i32 / TILE_SIDE;
                let r = tr * TILE_SIDE + slot as i32 % TILE_SIDE;
                merge(PrismId { q, r, layer }, c, w);
            }
        }
    }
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
    /// layers: taking the ground outside a rectangle leaves each map exactly its prisms inside,
    /// hands over every prism outside with the summed weight of the maps that had it, leaves the
    /// maps writable as before, and a collection afterwards frees what was taken.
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
        let keep = TileRect::of_prisms((-40, 90), (-130, 10));
        let inside = |id: &PrismId| keep.holds_tile(super::super::key::locate(*id).0);
        let mut handed: HashMap<PrismId, [f64; 8]> = HashMap::new();
        let mut weighted: Vec<_> = maps.iter_mut().zip(&weights).map(|(m, w)| (m, *w)).collect();
        let taken = store.take_outside(&mut weighted, &keep, |id, c, w| {
            let e = handed.entry(id).or_insert([0.0; 8]);
            for (e, n) in e.iter_mut().zip(c) {
                *e += w * f64::from(*n);
            }
        });
        assert!(taken > 1000, "{taken} tiles taken");
        let mut expected: HashMap<PrismId, [f64; 8]> = HashMap::new();
        for (m, (map, w)) in maps.iter().zip(&weights).enumerate() {
            let kept: HashMap<_, _> = before[m]
                .iter()
                .filter(|(id, _)| inside(id))
                .map(|(k, v)| (*k, *v))
                .collect();
            assert_eq!(listed(map, &store), kept, "map {m} keeps its inside, and only it");
            for (id, c) in before[m].iter().filter(|(id, _)| !inside(id)) {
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
        // The maps go on as before, outside too, and a collection frees the taken tiles.
        let held = store.node_counts().tiles;
        let far = PrismId {
            q: 280,
            r: 150,
            layer: 1,
        };
        maps[0].add(&mut store, far, Face(2));
        let mut all: Vec<_> = maps.iter_mut().collect();
        store.collect(&mut all);
        assert!(
            store.node_counts().tiles < held / 2,
            "{} of {held} tiles",
            store.node_counts().tiles
        );
        assert_eq!(maps[0].get(&store, far)[2], 1);
        assert_eq!(maps[1].get(&store, far), [0; 8]);
    }
}
