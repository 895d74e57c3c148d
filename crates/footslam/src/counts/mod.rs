//! The particles' transition counts on the faces of the prisms they have crossed, as persistent
//! (copy-on-write) tries of tiles that particles copied at resampling share until they change them.
//!
//! Layout: a tile holds the 8 face counters of 2 x 2 hexagons of one layer. A tile is found by a
//! key made of the zig-zag encoded tile coordinates (`key.rs`); each trie level consumes 4 bits of
//! it (16 children). The two lowest levels are 4 x 4 blocks of tiles of one layer
//! (bit-interleaved q and r: tiles close in space share trie paths), the next one picks the
//! layer, and above that levels of q and r alternate with levels of the layer. A foot walks on
//! one layer nearly all the time, so the levels that branch in space come first and are full,
//! which keeps the trie low and the path a particle copies at its first write short. The trie
//! grows in height when a key does not fit.
//!
//! All nodes of all particles of one filter live in one [`MapStore`] (`store.rs`), addressed by
//! plain indices: no allocation per node, no reference counts. Instead every node carries the
//! owner tag of the map that made it, and a map changes in place only the nodes that carry its
//! own tag. Sharing a map gives both the original and the copy fresh tags, so from then on neither
//! may change the nodes they have in common: the first write copies the root-to-tile path (a few
//! hundred bytes), later writes on that path are in place. Nodes that no map reaches any more are
//! found by marking from the live maps ([`MapStore::collect`]) whenever the store has grown by
//! half since the last collection. Branches with four children or fewer (most of them) take 32
//! bytes instead of 72. Ground the cloud has left is taken out of all maps at once
//! (`outside.rs`), for the map all particles share ([`crate::merged_ground`]).

mod key;
mod outside;
mod store;

use crate::hexgrid::{Face, PrismId};
pub use key::TileRect;
use key::{digit, locate, untile_key};
use store::Owner;
pub(crate) use store::grow_gently;
pub use store::{MapStore, NodeCounts};

/// Counters of one prism, one per face. One byte each: a tile is copied at every first write
/// after resampling, and tiles are much of a filter's memory. A counter that would pass 255
/// halves all eight of its prism (see [`TransitionCounts::add`]).
pub type FaceCounts = [u8; Face::COUNT];

/// Hexagons per side of a tile. A tile is what a particle copies at its first write into it after
/// resampling: 2 x 2 cut the peak memory of a filter by 13 % against 4 x 4, at the same speed.
pub const TILE_SIDE: i32 = 2;
const TILE_PRISMS: usize = (TILE_SIDE * TILE_SIDE) as usize;
const FANOUT: usize = 16;
const BITS: u32 = 4;
/// No node (an absent child, an empty map).
const NONE: u32 = u32::MAX;
/// No key is this (Morton keys use 63 bits).
const NO_KEY: u64 = u64::MAX;

/// A walk over many nodes or tiles fetches the one this many places ahead while it works on one:
/// each is nearly always a cache miss, and this way the misses of independent ones overlap.
pub(crate) const PREFETCH_AHEAD: usize = 8;

/// One particle's map: a root in the [`MapStore`]. Copying the struct does not copy the map, and
/// a plain copy must not be written to: use [`MapStore::share`] to make a writable copy.
#[derive(Clone, Copy, Debug)]
pub struct TransitionCounts {
    root: u32,
    /// Branch levels above the tiles.
    height: u32,
    owner: Owner,
    /// The tile last looked up or written, as (key, tile), so that the prisms of one tile are
    /// reached without walking the trie. `NONE` caches "no such tile".
    recent: (u64, u32),
    /// The lowest branch (whose children are tiles) last walked to, as (key >> 4, branch): the
    /// next prisms a foot reaches are nearly always under it (16 tiles, 8 x 8 hexagons), so a
    /// lookup costs two reads instead of a walk from the root. `NONE` caches "no such branch".
    recent_branch: (u64, u32),
}

impl TransitionCounts {
    /// A map with no counts, tagged `owner`.
    fn empty(owner: Owner) -> Self {
        TransitionCounts {
            root: NONE,
            height: 0,
            owner,
            recent: (NO_KEY, NONE),
            recent_branch: (NO_KEY, NONE),
        }
    }

    /// The tile with trie key `key`, or `NONE`.
    #[cfg(test)]
    fn find_tile(&mut self, store: &MapStore, key: u64) -> u32 {
        match self.lowest_branch(store, key) {
            NONE => NONE,
            branch => store.child(branch, digit(key, 0)),
        }
    }

    /// The branch at level 0 on the path to `key`, or `NONE` (remembered as the recent one).
    #[cfg(test)]
    fn lowest_branch(&mut self, store: &MapStore, key: u64) -> u32 {
        if self.recent_branch.0 == key >> BITS {
            return self.recent_branch.1;
        }
        if self.root == NONE || (self.height < 16 && key >> (BITS * self.height) != 0) {
            return NONE;
        }
        let mut node = self.root;
        for level in (1..self.height).rev() {
            node = store.child(node, digit(key, level));
            if node == NONE {
                break;
            }
        }
        self.recent_branch = (key >> BITS, node);
        node
    }

    /// The counters of prism `id` (zeros if never crossed). The filter reads counters as it adds
    /// to them ([`Self::add_returning_previous`]); this lookup is for the tests.
    #[cfg(test)]
    pub fn get(&mut self, store: &MapStore, id: PrismId) -> FaceCounts {
        let (key, slot) = locate(id);
        if self.recent.0 != key {
            self.recent = (key, self.find_tile(store, key));
        }
        match self.recent.1 {
            NONE => [0; Face::COUNT],
            tile => store.tile_counts(tile)[slot],
        }
    }

    /// Adds one crossing to face `face` of prism `id`. A counter at 255 first halves all eight
    /// counters of the prism (rounding up, so no crossed face falls back to zero): the
    /// predictive probabilities stay what they were (their pseudo-counts aside), and a prism
    /// crossed hundreds of times by one particle is certain either way.
    pub fn add(&mut self, store: &mut MapStore, id: PrismId, face: Face) {
        self.add_returning_previous(store, id, face);
    }

    /// Adds one crossing to face `face` of prism `id` (as [`Self::add`]) and returns the prism's
    /// counters as they were before: what the weight of the crossing is computed from.
    pub fn add_returning_previous(&mut self, store: &mut MapStore, id: PrismId, face: Face) -> FaceCounts {
        let (key, slot) = locate(id);
        let tile = self.own_tile(store, key);
        let counts = &mut store.tile_counts_mut(tile)[slot];
        let previous = *counts;
        if counts[face.index()] == u8::MAX {
            for n in counts.iter_mut() {
                *n = n.div_ceil(2);
            }
        }
        counts[face.index()] += 1;
        previous
    }

    /// The tile at `key`, made this map's own if it is not yet (and remembered as the recent one).
    fn own_tile(&mut self, store: &mut MapStore, key: u64) -> u32 {
        let (recent_key, recent_tile) = self.recent;
        let owned = recent_key == key && recent_tile != NONE && store.owns_tile(recent_tile, self.owner);
        let tile = if owned {
            recent_tile
        } else {
            self.writable_path(store, key)
        };
        self.recent = (key, tile);
        tile
    }

    /// Makes every node from the root to the tile at `key` this map's own (copying shared ones,
    /// creating missing ones) and returns the tile.
    fn writable_path(&mut self, store: &mut MapStore, key: u64) -> u32 {
        let branch = self.writable_lowest_branch(store, key);
        let d = digit(key, 0);
        let old = store.child(branch, d);
        let tile = store.writable_tile(old, self.owner);
        if tile != old {
            store.set_child(branch, d, tile);
        }
        tile
    }

    /// The branch at level 0 on the path to `key`, with the path to it made this map's own and
    /// room in every branch on it for the next digit of `key`. A branch this map owns hangs from
    /// branches it owns (sharing gives new tags), so the recent one, when owned and with room for
    /// the tile, needs no walk.
    fn writable_lowest_branch(&mut self, store: &mut MapStore, key: u64) -> u32 {
        let (recent_key, recent) = self.recent_branch;
        if recent_key == key >> BITS && recent != NONE && store.writable_in_place(recent, self.owner, digit(key, 0)) {
            return recent;
        }
        self.grow_to_fit(store, key);
        self.root = store.writable_branch(self.root, self.owner, digit(key, self.height - 1));
        let mut branch = self.root;
        for level in (1..self.height).rev() {
            let d = digit(key, level);
            let child = store.writable_branch(store.child(branch, d), self.owner, digit(key, level - 1));
            store.set_child(branch, d, child);
            branch = child;
        }
        self.recent_branch = (key >> BITS, branch);
        branch
    }

    /// Adds branch levels on top until `key` fits under the root.
    fn grow_to_fit(&mut self, store: &mut MapStore, key: u64) {
        if self.height == 0 {
            self.height = 1;
        }
        while self.height < 16 && key >> (BITS * self.height) != 0 {
            if self.root != NONE {
                self.root = store.branch_above(self.root, self.owner);
            }
            self.height += 1;
        }
    }

    /// Every prism with a non-zero counter, with its counters.
    pub fn for_each(&self, store: &MapStore, mut f: impl FnMut(PrismId, &FaceCounts)) {
        fn walk(store: &MapStore, branch: u32, level: u32, prefix: u64, f: &mut dyn FnMut(PrismId, &FaceCounts)) {
            for (i, child) in store.children(branch).into_iter().enumerate() {
                if child == NONE {
                    continue;
                }
                let key = prefix | ((i as u64) << (BITS * level));
                if level > 0 {
                    walk(store, child, level - 1, key, f);
                    continue;
                }
                let (tq, tr, layer) = untile_key(key);
                for (slot, c) in store.tile_counts(child).iter().enumerate() {
                    if c.iter().any(|&n| n > 0) {
                        let q = tq * TILE_SIDE + slot as i32 / TILE_SIDE;
                        let r = tr * TILE_SIDE + slot as i32 % TILE_SIDE;
                        f(PrismId { q, r, layer }, c);
                    }
                }
            }
        }
        if self.root != NONE {
            walk(store, self.root, self.height - 1, 0, &mut f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn listed(map: &TransitionCounts, store: &MapStore) -> Vec<(PrismId, u32)> {
        let mut out = Vec::new();
        map.for_each(store, |id, c| out.push((id, c.iter().map(|&n| n as u32).sum::<u32>())));
        out.sort();
        out
    }

    #[test]
    fn counts_round_trip_and_copies_are_independent() {
        let mut store = MapStore::new();
        let mut a = store.new_map();
        let ids = [
            PrismId { q: 0, r: 0, layer: 0 },
            PrismId { q: -5, r: 7, layer: -2 },
            PrismId {
                q: 300,
                r: -123,
                layer: 17,
            },
        ];
        for (i, id) in ids.iter().enumerate() {
            for _ in 0..=i {
                a.add(&mut store, *id, Face(i as u8));
            }
        }
        let mut b = store.share(&mut a);
        let mut c = store.deep_copy(&a);
        c.add(&mut store, ids[0], Face(0));
        a.add(&mut store, ids[1], Face(1));
        assert_eq!(b.get(&store, ids[0])[0], 1);
        assert_eq!(c.get(&store, ids[0])[0], 2);
        assert_eq!(a.get(&store, ids[1])[1], 3);
        assert_eq!(b.get(&store, ids[1])[1], 2);
        assert_eq!(a.get(&store, ids[2])[2], 3);
        assert_eq!(a.get(&store, PrismId { q: 1, r: 0, layer: 0 }), [0; 8]);
        assert_eq!(listed(&a, &store), vec![(ids[1], 3), (ids[0], 1), (ids[2], 3)]);
        assert_eq!(listed(&b, &store), vec![(ids[1], 2), (ids[0], 1), (ids[2], 3)]);
        // A map that read a block before its copy wrote there still reads the block as it was,
        // in a tile it had not looked at yet (through its cached lowest branch).
        let (near, next_tile) = (PrismId { q: 0, r: 1, layer: 0 }, PrismId { q: 2, r: 0, layer: 0 });
        a.add(&mut store, next_tile, Face(5));
        let mut d = store.share(&mut a);
        assert_eq!(d.get(&store, near), [0; 8]);
        a.add(&mut store, next_tile, Face(5));
        a.add(&mut store, near, Face(6));
        assert_eq!(d.get(&store, next_tile)[5], 1);
        assert_eq!(d.get(&store, near), [0; 8]);
        assert_eq!(a.get(&store, next_tile)[5], 2);
        assert_eq!(a.get(&store, near)[6], 1);
    }

    /// Many maps under random adds, shares, deep copies, drops and collections, each checked
    /// against a plain hash map of its counters: copy-on-write, widening of sparse branches,
    /// collection and compaction must never let one map see another's writes or lose its own.
    #[test]
    fn maps_under_random_sharing_and_collection_match_a_plain_model() {
        use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
        use std::collections::HashMap;
        type Model = HashMap<PrismId, FaceCounts>;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut store = MapStore::new();
        let mut maps: Vec<(TransitionCounts, Model)> = vec![(store.new_map(), Model::new())];
        let (mut widened, mut compacted) = (false, false);
        for step in 0..40_000 {
            if step == 20_000 {
                // A burst of far crossings (long paths of their own) in copies that die: the
                // store is then mostly garbage, and the next collection compacts it.
                for _ in 0..30 {
                    let mut copy = store.share(&mut maps[0].0);
                    for _ in 0..400 {
                        let far = PrismId {
                            q: rng.random_range(-50_000..50_000),
                            r: rng.random_range(-50_000..50_000),
                            layer: 0,
                        };
                        copy.add(&mut store, far, Face(0));
                    }
                }
            }
            let i = rng.random_range(0..maps.len());
            match rng.random_range(0..100) {
                // Mostly crossings, in a few blocks (so branches fill past four children) on
                // three layers, with a far prism now and then (the trie grows in height).
                0..85 => {
                    let id = if rng.random_range(0..200) == 0 {
                        PrismId {
                            q: rng.random_range(-5000..5000),
                            r: rng.random_range(-5000..5000),
                            layer: rng.random_range(-40..40),
                        }
                    } else {
                        PrismId {
                            q: rng.random_range(-20..20),
                            r: rng.random_range(-12..12),
                            layer: rng.random_range(0..3),
                        }
                    };
                    let face = Face(rng.random_range(0..8));
                    let (map, model) = &mut maps[i];
                    let before = map.add_returning_previous(&mut store, id, face);
                    let expected = model.entry(id).or_default();
                    assert_eq!(before, *expected, "step {step}: counters before the add");
                    if expected[face.index()] == u8::MAX {
                        expected.iter_mut().for_each(|n| *n = n.div_ceil(2));
                    }
                    expected[face.index()] += 1;
                }
                85..92 if maps.len() < 40 => {
                    let copy = store.share(&mut maps[i].0);
                    let model = maps[i].1.clone();
                    maps.push((copy, model));
                }
                92..94 if maps.len() < 40 => {
                    let copy = store.deep_copy(&maps[i].0);
                    let model = maps[i].1.clone();
                    maps.push((copy, model));
                }
                94..99 if maps.len() > 1 => {
                    maps.swap_remove(i);
                }
                _ => {
                    widened |= store.node_counts().branches > store.node_counts().sparse_branches;
                    let held = store.memory_bytes();
                    let mut live: Vec<_> = maps.iter_mut().map(|(m, _)| m).collect();
                    store.collect(&mut live);
                    compacted |= store.memory_bytes() < held / 2;
                }
            }
            if step % 1000 == 999 {
                for (map, model) in &mut maps {
                    let mut listed = Model::new();
                    map.for_each(&store, |id, c| {
                        listed.insert(id, *c);
                    });
                    let nonzero: Model = model
                        .iter()
                        .filter(|(_, c)| c.iter().any(|&n| n > 0))
                        .map(|(k, v)| (*k, *v))
                        .collect();
                    assert_eq!(listed, nonzero, "step {step}");
                    for (id, c) in &nonzero {
                        assert_eq!(map.get(&store, *id), *c, "step {step}: {id:?}");
                    }
                }
            }
        }
        assert!(widened, "some branch grew past four children");
        assert!(compacted, "some collection compacted the store");
    }

    #[test]
    fn a_counter_at_255_halves_its_prism_and_keeps_the_proportions() {
        let mut store = MapStore::new();
        let mut map = store.new_map();
        let id = PrismId { q: 3, r: -2, layer: 1 };
        for _ in 0..255 {
            map.add(&mut store, id, Face(0));
        }
        for _ in 0..85 {
            map.add(&mut store, id, Face(3));
        }
        map.add(&mut store, id, Face(7));
        assert_eq!(map.get(&store, id), [255, 0, 0, 85, 0, 0, 0, 1]);
        let before = map.add_returning_previous(&mut store, id, Face(0));
        assert_eq!(before, [255, 0, 0, 85, 0, 0, 0, 1]);
        assert_eq!(map.get(&store, id), [129, 0, 0, 43, 0, 0, 0, 1]);
    }

    #[test]
    fn a_shared_map_copies_one_path_on_its_first_write_only() {
        let mut store = MapStore::new();
        let mut a = store.new_map();
        for q in 0..40 {
            a.add(&mut store, PrismId { q, r: 0, layer: 0 }, Face(0));
        }
        let nodes = store.nodes_in_use();
        let mut b = store.share(&mut a);
        assert_eq!(store.nodes_in_use(), nodes, "sharing copies nothing");
        b.add(&mut store, PrismId { q: 1, r: 0, layer: 0 }, Face(2));
        let path = store.nodes_in_use() - nodes;
        assert_eq!(path as u32, b.height + 1, "one branch per level and the tile");
        b.add(&mut store, PrismId { q: 0, r: 0, layer: 0 }, Face(2));
        assert_eq!(
            store.nodes_in_use() - nodes,
            path,
            "later writes on the path are in place"
        );
        // The next tile along q hangs from the same lowest branch: only the tile is copied.
        b.add(
            &mut store,
            PrismId {
                q: TILE_SIDE,
                r: 0,
                layer: 0,
            },
            Face(2),
        );
        assert_eq!(
            store.nodes_in_use() - nodes,
            path + 1,
            "a neighbouring tile costs one node"
        );
        assert_eq!(a.get(&store, PrismId { q: 1, r: 0, layer: 0 })[2], 0);
    }

    #[test]
    fn collection_frees_what_no_map_reaches_and_keeps_the_rest_intact() {
        let mut store = MapStore::new();
        let mut a = store.new_map();
        for q in 0..200 {
            a.add(
                &mut store,
                PrismId {
                    q,
                    r: q / 3,
                    layer: q % 5,
                },
                Face((q % 8) as u8),
            );
        }
        let before = listed(&a, &store);
        // A hundred short-lived copies, each writing once and then dropped.
        for q in 0..100 {
            let mut b = store.share(&mut a);
            b.add(&mut store, PrismId { q, r: 0, layer: 0 }, Face(1));
        }
        let mut kept = store.share(&mut a);
        kept.add(&mut store, PrismId { q: 7, r: 7, layer: 7 }, Face(3));
        let garbage_and_live = store.nodes_in_use();
        store.collect(&mut [&mut a, &mut kept]);
        assert!(
            store.nodes_in_use() < garbage_and_live / 2,
            "{} of {garbage_and_live}",
            store.nodes_in_use()
        );
        assert_eq!(listed(&a, &store), before);
        assert_eq!(kept.get(&store, PrismId { q: 7, r: 7, layer: 7 })[3], 1);
        // Freed nodes are reused and do not disturb the survivors.
        let mut c = store.share(&mut kept);
        for q in 0..50 {
            c.add(&mut store, PrismId { q: -q, r: q, layer: 1 }, Face(4));
        }
        assert_eq!(listed(&a, &store), before);
        assert_eq!(kept.get(&store, PrismId { q: -3, r: 3, layer: 1 })[4], 0);
        assert_eq!(c.get(&store, PrismId { q: -3, r: 3, layer: 1 })[4], 1);
    }

    #[test]
    fn a_store_that_is_nearly_all_garbage_is_compacted_and_its_maps_still_read_right() {
        let mut store = MapStore::new();
        let mut keep = store.new_map();
        for q in 0..64 {
            keep.add(&mut store, PrismId { q, r: -q, layer: 2 }, Face((q % 8) as u8));
        }
        let before = listed(&keep, &store);
        // Thousands of maps that each own a long path, then die (a walk before its first resampling).
        for m in 0..2_000 {
            let mut dead = store.new_map();
            for k in 0..8 {
                dead.add(
                    &mut store,
                    PrismId {
                        q: 4 * k,
                        r: m,
                        layer: 0,
                    },
                    Face(0),
                );
            }
        }
        let mut reader = store.share(&mut keep);
        let probe = PrismId {
            q: 10,
            r: -10,
            layer: 2,
        };
        assert_eq!(reader.get(&store, probe)[2], 1);
        let held = store.memory_bytes();
        store.collect(&mut [&mut keep, &mut reader]);
        assert!(store.free_tile_slots() == 0, "compaction leaves no free list");
        assert!(
            store.memory_bytes() * 10 < held,
            "{} of {held} bytes kept",
            store.memory_bytes()
        );
        assert_eq!(listed(&keep, &store), before);
        // The cached tile and lowest branch of `reader` were moved with the rest: a prism of
        // another tile under the same branch is read through the cached branch.
        assert_eq!(reader.get(&store, probe)[2], 1);
        assert_eq!(
            reader.get(
                &store,
                PrismId {
                    q: 11,
                    r: -11,
                    layer: 2
                }
            )[3],
            1
        );
        reader.add(&mut store, probe, Face(2));
        assert_eq!(reader.get(&store, probe)[2], 2);
        assert_eq!(keep.get(&store, probe)[2], 1);
    }
}
