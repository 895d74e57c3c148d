//! The particles' transition counts on the faces of the prisms they have crossed, as persistent
//! (copy-on-write) tries of tiles that particles copied at resampling share until they change them.
//!
//! Layout: a tile holds the 8 face counters of 2 x 2 hexagons of one layer. A tile is found by a
//! key made of the zig-zag encoded tile coordinates (see [`tile_key`]); each trie level consumes
//! 4 bits of it (16 children). The two lowest levels are 4 x 4 blocks of tiles of one layer
//! (bit-interleaved q and r: tiles close in space share trie paths), the next one picks the
//! layer, and above that levels of q and r alternate with levels of the layer. A foot walks on
//! one layer nearly all the time, so the levels that branch in space come first and are full,
//! which keeps the trie low and the path a particle copies at its first write short. The trie
//! grows in height when a key does not fit.
//!
//! All nodes of all particles of one filter live in one [`MapStore`], addressed by plain indices:
//! no allocation per node, no reference counts. Instead every node carries the owner tag of the
//! map that made it, and a map changes in place only the nodes that carry its own tag. Sharing a
//! map gives both the original and the copy fresh tags, so from then on neither may change the
//! nodes they have in common: the first write copies the root-to-tile path (a few hundred bytes),
//! later writes on that path are in place. Nodes that no map reaches any more are found by
//! marking from the live maps ([`MapStore::collect`]) whenever the store has grown by half since the last
//! collection.

use crate::hexgrid::{Face, PrismId};

/// Counters of one prism, one per face. One byte each: a tile is copied at every first write
/// after resampling, and tiles are much of a filter's memory. A counter that would pass 255
/// halves all eight of its prism (see [`TransitionCounts::add`]).
pub type FaceCounts = [u8; Face::COUNT];

/// Hexagons per side of a tile. A tile is what a particle copies at its first write into it after
/// resampling: 2 x 2 cut the peak memory of a filter by 13 % against 4 x 4, at the same speed.
const TILE_SIDE: i32 = 2;
const TILE_PRISMS: usize = (TILE_SIDE * TILE_SIDE) as usize;
const FANOUT: usize = 16;
const BITS: u32 = 4;
/// No node (an absent child, an empty map).
const NONE: u32 = u32::MAX;
/// No key is this (Morton keys use 63 bits).
const NO_KEY: u64 = u64::MAX;
/// The store is collected when it has grown by half over what was live after the last collection.
/// Marking costs what is live, so collecting rarely keeps its share of the time small; the price
/// is memory (up to 1.5 times what is live). Memory is what limits how many responders one
/// server holds, and an update costs a fraction of its time budget, so the balance leans to memory.
fn collect_threshold(live: usize) -> usize {
    live + live / 2
}
/// The store is not collected before it holds this many nodes.
const MIN_COLLECT_AT: usize = 1 << 14;

/// Which map made a node; only that map changes it in place.
type Owner = u64;

#[derive(Clone, Copy)]
struct Branch {
    children: [u32; FANOUT],
    owner: Owner,
}

#[derive(Clone, Copy)]
struct Tile {
    counts: [FaceCounts; TILE_PRISMS],
    owner: Owner,
}

/// How many nodes a [`MapStore`] has in use (live, or dead and not yet collected), and their sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NodeCounts {
    pub branches: usize,
    pub tiles: usize,
    pub branch_bytes: usize,
    pub tile_bytes: usize,
}

/// The nodes of every map of one filter.
#[derive(Clone)]
pub struct MapStore {
    branches: Vec<Branch>,
    tiles: Vec<Tile>,
    free_branches: Vec<u32>,
    free_tiles: Vec<u32>,
    next_owner: Owner,
    /// Collect when this many nodes are in use ([`collect_threshold`] of what was live after the last collection).
    collect_at: usize,
    /// Mark bits, kept between collections to avoid reallocating them.
    live_branches: Marks,
    live_tiles: Marks,
}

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

/// Where a prism lives: the trie key of its tile and its slot in the tile.
fn locate(id: PrismId) -> (u64, usize) {
    let (tq, tr) = (id.q.div_euclid(TILE_SIDE), id.r.div_euclid(TILE_SIDE));
    let slot = (id.q.rem_euclid(TILE_SIDE) * TILE_SIDE + id.r.rem_euclid(TILE_SIDE)) as usize;
    (tile_key(tq, tr, id.layer), slot)
}

/// The child index of `key` at trie level `level` (0: the level whose children are tiles).
fn digit(key: u64, level: u32) -> usize {
    ((key >> (BITS * level)) & 0xf) as usize
}

/// Bits of each zig-zag encoded tile coordinate q and r in a key (tiles 450 km apart share keys).
const PLANE_BITS: u32 = 18;

/// The trie key of the tile (tq, tr) on layer `layer`, digit by digit from level 0: two digits of
/// q and r (bits q0 r0 q1 r1, then q2 r2 q3 r3), a digit of the layer, then digits of q and r and
/// of the layer in turn. This runs for every crossing, so it moves bits with masks, not a loop.
fn tile_key(tq: i32, tr: i32, layer: i32) -> u64 {
    let plane = spread2(zigzag(tq)) | spread2(zigzag(tr)) << 1;
    (plane & 0xff) | spread_nibbles(plane >> 8) << 12 | spread_nibbles(zigzag(layer) & 0x0fff_ffff) << 8
}

/// The tile coordinates and layer of a key: the inverse of [`tile_key`].
fn untile_key(key: u64) -> (i32, i32, i32) {
    let plane = (key & 0xff) | gather_nibbles(key >> 12) << 8;
    let layer = gather_nibbles(key >> 8);
    let (mut q, mut r) = (0u64, 0u64);
    for bit in 0..PLANE_BITS {
        q |= ((plane >> (2 * bit)) & 1) << bit;
        r |= ((plane >> (2 * bit + 1)) & 1) << bit;
    }
    (unzigzag(q), unzigzag(r), unzigzag(layer))
}

fn zigzag(v: i32) -> u64 {
    ((v << 1) ^ (v >> 31)) as u32 as u64
}

fn unzigzag(v: u64) -> i32 {
    let v = v as u32;
    ((v >> 1) as i32) ^ -((v & 1) as i32)
}

/// Moves bit i of the low [`PLANE_BITS`] bits of `v` to bit 2i.
fn spread2(v: u64) -> u64 {
    let mut x = v & ((1 << PLANE_BITS) - 1);
    x = (x | x << 16) & 0x0000_ffff_0000_ffff;
    x = (x | x << 8) & 0x00ff_00ff_00ff_00ff;
    x = (x | x << 4) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | x << 2) & 0x3333_3333_3333_3333;
    x = (x | x << 1) & 0x5555_5555_5555_5555;
    x
}

/// Moves nibble g of the low 28 bits of `v` to bits 8g..8g+4 (a free nibble between each two).
fn spread_nibbles(v: u64) -> u64 {
    let mut x = v & 0x0fff_ffff;
    x = (x | x << 16) & 0x0000_ffff_0000_ffff;
    x = (x | x << 8) & 0x00ff_00ff_00ff_00ff;
    x = (x | x << 4) & 0x0f0f_0f0f_0f0f_0f0f;
    x
}

/// The inverse of [`spread_nibbles`]: nibble g from bits 8g..8g+4, for g in 0..7.
fn gather_nibbles(v: u64) -> u64 {
    (0..7).fold(0, |x, g| x | ((v >> (8 * g)) & 0xf) << (4 * g))
}

impl Default for MapStore {
    fn default() -> Self {
        Self::new()
    }
}

impl MapStore {
    pub fn new() -> Self {
        MapStore {
            branches: Vec::new(),
            tiles: Vec::new(),
            free_branches: Vec::new(),
            free_tiles: Vec::new(),
            next_owner: 0,
            collect_at: MIN_COLLECT_AT,
            live_branches: Marks::default(),
            live_tiles: Marks::default(),
        }
    }

    fn fresh_owner(&mut self) -> Owner {
        self.next_owner += 1;
        self.next_owner
    }

    /// A map with no counts.
    pub fn new_map(&mut self) -> TransitionCounts {
        TransitionCounts {
            root: NONE,
            height: 0,
            owner: self.fresh_owner(),
            recent: (NO_KEY, NONE),
            recent_branch: (NO_KEY, NONE),
        }
    }

    /// A copy of `map` that shares all its nodes, in constant time. Both `map` and the copy get
    /// fresh owner tags, so that neither changes what they now have in common.
    pub fn share(&mut self, map: &mut TransitionCounts) -> TransitionCounts {
        map.owner = self.fresh_owner();
        TransitionCounts {
            owner: self.fresh_owner(),
            ..*map
        }
    }

    /// A copy of `map` that shares nothing (the benchmark baseline `MapSharing::DeepCopy`).
    pub fn deep_copy(&mut self, map: &TransitionCounts) -> TransitionCounts {
        let owner = self.fresh_owner();
        let root = match map.root {
            NONE => NONE,
            root => self.copy_subtree(root, map.height - 1, owner),
        };
        TransitionCounts {
            root,
            height: map.height,
            owner,
            recent: (NO_KEY, NONE),
            recent_branch: (NO_KEY, NONE),
        }
    }

    fn copy_subtree(&mut self, branch: u32, level: u32, owner: Owner) -> u32 {
        let mut children = self.branches[branch as usize].children;
        for child in children.iter_mut().filter(|c| **c != NONE) {
            *child = if level == 0 {
                let tile = self.tiles[*child as usize];
                self.alloc_tile(Tile { owner, ..tile })
            } else {
                self.copy_subtree(*child, level - 1, owner)
            };
        }
        self.alloc_branch(Branch { children, owner })
    }

    fn alloc_branch(&mut self, branch: Branch) -> u32 {
        match self.free_branches.pop() {
            Some(i) => {
                self.branches[i as usize] = branch;
                i
            }
            None => {
                grow_gently(&mut self.branches);
                self.branches.push(branch);
                (self.branches.len() - 1) as u32
            }
        }
    }

    fn alloc_tile(&mut self, tile: Tile) -> u32 {
        match self.free_tiles.pop() {
            Some(i) => {
                self.tiles[i as usize] = tile;
                i
            }
            None => {
                grow_gently(&mut self.tiles);
                self.tiles.push(tile);
                (self.tiles.len() - 1) as u32
            }
        }
    }

    /// `branch` if `owner` may change it in place, else a copy it may change (a new empty branch
    /// for `NONE`).
    fn writable_branch(&mut self, branch: u32, owner: Owner) -> u32 {
        match branch {
            NONE => self.alloc_branch(Branch {
                children: [NONE; FANOUT],
                owner,
            }),
            b if self.branches[b as usize].owner == owner => b,
            b => {
                let copy = self.branches[b as usize];
                self.alloc_branch(Branch { owner, ..copy })
            }
        }
    }

    /// Like [`Self::writable_branch`], for a tile.
    fn writable_tile(&mut self, tile: u32, owner: Owner) -> u32 {
        match tile {
            NONE => self.alloc_tile(Tile {
                counts: [[0; Face::COUNT]; TILE_PRISMS],
                owner,
            }),
            t if self.tiles[t as usize].owner == owner => t,
            t => {
                let copy = self.tiles[t as usize];
                self.alloc_tile(Tile { owner, ..copy })
            }
        }
    }

    /// Starts bringing the nodes that `map` is most likely to need next into the cache: its
    /// recent tile and lowest branch, where its next crossing nearly always starts. The filter
    /// asks for this a few particles ahead of the one it moves, so that the misses overlap.
    pub fn prefetch(&self, map: &TransitionCounts) {
        if let Some(tile) = self.tiles.get(map.recent.1 as usize) {
            prefetch(tile);
        }
        if let Some(branch) = self.branches.get(map.recent_branch.1 as usize) {
            prefetch(branch);
        }
    }

    /// Nodes in use (live, or unreachable and not yet collected).
    fn in_use(&self) -> usize {
        self.branches.len() - self.free_branches.len() + self.tiles.len() - self.free_tiles.len()
    }

    /// Whether enough nodes may have become unreachable for [`Self::collect`] to be worth it.
    pub fn wants_collection(&self) -> bool {
        self.in_use() >= self.collect_at
    }

    /// Frees every node that none of `maps` reaches (all live maps must be given). When the
    /// store holds room for more than 2.5 times what is live (after the first resamplings of a
    /// walk, or once the cloud has narrowed again), the live nodes are moved to the front and the
    /// store shrinks to twice what is live, so that memory follows what is live, not the most
    /// that ever was. (At twice what is live, the deep-copy baseline, whose store holds twice
    /// what is live at every resampling, shrank and grew again every cycle.)
    pub fn collect(&mut self, maps: &mut [&mut TransitionCounts]) {
        self.mark(maps);
        let live_bytes = self.bytes_of(self.count_live_branches(), self.count_live_tiles());
        let held_bytes = self.bytes_of(self.branches.capacity(), self.tiles.capacity());
        let oversized = 2 * held_bytes > 5 * live_bytes;
        if self.branches.len() + self.tiles.len() > MIN_COLLECT_AT && oversized {
            self.compact(maps);
        } else {
            // Free lists in descending order, so that new nodes come from the front of the store.
            self.free_branches.clear();
            let live = &self.live_branches;
            self.free_branches
                .extend((0..self.branches.len() as u32).rev().filter(|&i| !live.get(i)));
            self.free_tiles.clear();
            let live = &self.live_tiles;
            self.free_tiles
                .extend((0..self.tiles.len() as u32).rev().filter(|&i| !live.get(i)));
        }
        self.collect_at = collect_threshold(self.in_use()).max(MIN_COLLECT_AT);
    }

    fn bytes_of(&self, branches: usize, tiles: usize) -> usize {
        branches * std::mem::size_of::<Branch>() + tiles * std::mem::size_of::<Tile>()
    }

    fn count_live_branches(&self) -> usize {
        self.live_branches.count()
    }

    fn count_live_tiles(&self) -> usize {
        self.live_tiles.count()
    }

    /// Sets the mark bits of every node reachable from `maps`. The branches wait in a queue, not
    /// a stack, and each is prefetched a few places before its turn: a branch is nearly always a
    /// cache miss, and this way the misses of independent branches overlap.
    fn mark(&mut self, maps: &[&mut TransitionCounts]) {
        const AHEAD: usize = 8;
        self.live_branches.clear(self.branches.len());
        self.live_tiles.clear(self.tiles.len());
        let mut queue: Vec<(u32, u32)> = Vec::with_capacity(maps.len());
        for map in maps.iter().filter(|m| m.root != NONE) {
            if !self.live_branches.test_and_set(map.root) {
                queue.push((map.root, map.height - 1));
            }
        }
        let mut next = 0;
        while let Some(&(branch, level)) = queue.get(next) {
            if let Some(&(ahead, _)) = queue.get(next + AHEAD) {
                prefetch(&self.branches[ahead as usize]);
            }
            next += 1;
            for &child in self.branches[branch as usize].children.iter().filter(|&&c| c != NONE) {
                if level == 0 {
                    self.live_tiles.test_and_set(child);
                } else if !self.live_branches.test_and_set(child) {
                    queue.push((child, level - 1));
                }
            }
        }
    }

    /// Moves the marked nodes to the front of the store (keeping their order), rewrites every
    /// index to them, and releases the rest of the memory but for room to grow.
    fn compact(&mut self, maps: &mut [&mut TransitionCounts]) {
        let new_branch = slide_to_front(&mut self.branches, &self.live_branches);
        let new_tile = slide_to_front(&mut self.tiles, &self.live_tiles);
        // Children of branches at level 0 are tiles, all others branches: only a walk from the
        // roots knows which, so rewrite along it, each branch once.
        let mut rewritten = vec![false; self.branches.len()];
        for map in maps.iter_mut().filter(|m| m.root != NONE) {
            map.root = new_branch[map.root as usize];
            if map.recent.1 != NONE {
                map.recent.1 = new_tile[map.recent.1 as usize];
            }
            if map.recent_branch.1 != NONE {
                map.recent_branch.1 = new_branch[map.recent_branch.1 as usize];
            }
            let mut stack = vec![(map.root, map.height - 1)];
            while let Some((branch, level)) = stack.pop() {
                if std::mem::replace(&mut rewritten[branch as usize], true) {
                    continue;
                }
                for child in self.branches[branch as usize]
                    .children
                    .iter_mut()
                    .filter(|c| **c != NONE)
                {
                    if level == 0 {
                        *child = new_tile[*child as usize];
                    } else {
                        *child = new_branch[*child as usize];
                        stack.push((*child, level - 1));
                    }
                }
            }
        }
        self.free_branches = Vec::new();
        self.free_tiles = Vec::new();
        self.branches.shrink_to(2 * self.branches.len());
        self.tiles.shrink_to(2 * self.tiles.len());
        self.live_branches = Marks::default();
        self.live_tiles = Marks::default();
    }

    /// Nodes in use now (live or not yet collected) and nodes live at the last collection, as
    /// (branches, tiles) each: what [`Self::memory_bytes`] is made of.
    pub fn node_counts(&self) -> NodeCounts {
        NodeCounts {
            branches: self.branches.len() - self.free_branches.len(),
            tiles: self.tiles.len() - self.free_tiles.len(),
            branch_bytes: std::mem::size_of::<Branch>(),
            tile_bytes: std::mem::size_of::<Tile>(),
        }
    }

    /// Heap bytes held by the store, unreachable nodes not yet collected included.
    pub fn memory_bytes(&self) -> usize {
        self.branches.capacity() * std::mem::size_of::<Branch>()
            + self.tiles.capacity() * std::mem::size_of::<Tile>()
            + (self.free_branches.capacity() + self.free_tiles.capacity()) * std::mem::size_of::<u32>()
            + self.live_branches.bytes()
            + self.live_tiles.bytes()
    }
}

/// Makes room for one more item, growing by a quarter rather than doubling: a store is most of a
/// filter's memory, and a hundred filters run side by side in the server.
pub(crate) fn grow_gently<T>(items: &mut Vec<T>) {
    if items.len() == items.capacity() {
        items.reserve_exact((items.len() / 4).max(1024));
    }
}

/// Asks the processor to bring `item` into the cache (a hint: nothing is read or changed).
fn prefetch<T>(item: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and changes no memory; the address is that of a live reference.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((item as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = item;
}

/// One mark bit per node, packed: the bits of a whole store stay in cache while marking.
#[derive(Clone, Default)]
struct Marks {
    words: Vec<u64>,
}

impl Marks {
    /// All `n` bits cleared.
    fn clear(&mut self, n: usize) {
        self.words.clear();
        self.words.resize(n.div_ceil(64), 0);
    }

    fn get(&self, i: u32) -> bool {
        self.words[i as usize / 64] & 1 << (i % 64) != 0
    }

    /// Sets bit `i` and returns whether it was set before.
    fn test_and_set(&mut self, i: u32) -> bool {
        let (word, bit) = (&mut self.words[i as usize / 64], 1u64 << (i % 64));
        let was = *word & bit != 0;
        *word |= bit;
        was
    }

    fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    fn bytes(&self) -> usize {
        self.words.capacity() * std::mem::size_of::<u64>()
    }
}

/// Moves the items whose `live` bit is set to the front, in order, truncates the rest, and
/// returns each old index's new index (meaningful for live items only).
fn slide_to_front<T: Copy>(items: &mut Vec<T>, live: &Marks) -> Vec<u32> {
    let mut new_index = vec![NONE; items.len()];
    let mut next = 0usize;
    for old in 0..items.len() {
        if live.get(old as u32) {
            items[next] = items[old];
            new_index[old] = next as u32;
            next += 1;
        }
    }
    items.truncate(next);
    new_index
}

impl TransitionCounts {
    /// The tile with trie key `key`, or `NONE`.
    fn find_tile(&mut self, store: &MapStore, key: u64) -> u32 {
        match self.lowest_branch(store, key) {
            NONE => NONE,
            branch => store.branches[branch as usize].children[digit(key, 0)],
        }
    }

    /// The branch at level 0 on the path to `key`, or `NONE` (remembered as the recent one).
    fn lowest_branch(&mut self, store: &MapStore, key: u64) -> u32 {
        if self.recent_branch.0 == key >> BITS {
            return self.recent_branch.1;
        }
        if self.root == NONE || (self.height < 16 && key >> (BITS * self.height) != 0) {
            return NONE;
        }
        let mut node = self.root;
        for level in (1..self.height).rev() {
            node = store.branches[node as usize].children[digit(key, level)];
            if node == NONE {
                break;
            }
        }
        self.recent_branch = (key >> BITS, node);
        node
    }

    /// The counters of prism `id` (zeros if never crossed).
    pub fn get(&mut self, store: &MapStore, id: PrismId) -> FaceCounts {
        let (key, slot) = locate(id);
        if self.recent.0 != key {
            self.recent = (key, self.find_tile(store, key));
        }
        match self.recent.1 {
            NONE => [0; Face::COUNT],
            tile => store.tiles[tile as usize].counts[slot],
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
        let counts = &mut store.tiles[tile as usize].counts[slot];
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
        let owned = recent_key == key && recent_tile != NONE && store.tiles[recent_tile as usize].owner == self.owner;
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
        let tile = store.writable_tile(store.branches[branch as usize].children[d], self.owner);
        store.branches[branch as usize].children[d] = tile;
        tile
    }

    /// The branch at level 0 on the path to `key`, with the path to it made this map's own. A
    /// branch this map owns hangs from branches it owns (sharing gives new tags), so the recent
    /// one, when owned, needs no walk.
    fn writable_lowest_branch(&mut self, store: &mut MapStore, key: u64) -> u32 {
        let (recent_key, recent) = self.recent_branch;
        if recent_key == key >> BITS && recent != NONE && store.branches[recent as usize].owner == self.owner {
            return recent;
        }
        self.grow_to_fit(store, key);
        self.root = store.writable_branch(self.root, self.owner);
        let mut branch = self.root;
        for level in (1..self.height).rev() {
            let d = digit(key, level);
            let child = store.writable_branch(store.branches[branch as usize].children[d], self.owner);
            store.branches[branch as usize].children[d] = child;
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
                let mut children = [NONE; FANOUT];
                children[0] = self.root;
                self.root = store.alloc_branch(Branch {
                    children,
                    owner: self.owner,
                });
            }
            self.height += 1;
        }
    }

    /// Every prism with a non-zero counter, with its counters.
    pub fn for_each(&self, store: &MapStore, mut f: impl FnMut(PrismId, &FaceCounts)) {
        fn walk(store: &MapStore, branch: u32, level: u32, prefix: u64, f: &mut dyn FnMut(PrismId, &FaceCounts)) {
            for (i, &child) in store.branches[branch as usize].children.iter().enumerate() {
                if child == NONE {
                    continue;
                }
                let key = prefix | ((i as u64) << (BITS * level));
                if level > 0 {
                    walk(store, child, level - 1, key, f);
                    continue;
                }
                let (tq, tr, layer) = untile_key(key);
                for (slot, c) in store.tiles[child as usize].counts.iter().enumerate() {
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
    fn tile_keys_put_the_plane_first_and_invert() {
        // The layout digit by digit, written the slow way.
        let by_digits = |q: u64, r: u64, layer: u64| {
            let plane_digit = |k: u64| {
                ((q >> (2 * k)) & 1)
                    | ((r >> (2 * k)) & 1) << 1
                    | ((q >> (2 * k + 1)) & 1) << 2
                    | ((r >> (2 * k + 1)) & 1) << 3
            };
            let mut key = plane_digit(0) | plane_digit(1) << 4 | (layer & 0xf) << 8;
            for level in 3..16u64 {
                let digit = if level % 2 == 1 {
                    plane_digit(level.div_ceil(2))
                } else {
                    (layer >> (4 * (level / 2 - 1))) & 0xf
                };
                key |= digit << (4 * level);
            }
            key
        };
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..10_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let (q, r, layer) = (
                (x & 0x1_ffff) as i32 - 65_536,
                ((x >> 17) & 0x1_ffff) as i32 - 65_536,
                ((x >> 34) & 0xfff) as i32 - 2048,
            );
            let key = tile_key(q, r, layer);
            assert_eq!(key, by_digits(zigzag(q), zigzag(r), zigzag(layer)), "{q} {r} {layer}");
            assert_eq!(untile_key(key), (q, r, layer));
        }
        // A building's ground floor (tiles within 8 of the origin, layer 0) needs two levels.
        assert!(tile_key(-8, 7, 0) < 1 << 8);
        assert_eq!(untile_key(tile_key(0, 0, 0)), (0, 0, 0));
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
        let nodes = store.in_use();
        let mut b = store.share(&mut a);
        assert_eq!(store.in_use(), nodes, "sharing copies nothing");
        b.add(&mut store, PrismId { q: 1, r: 0, layer: 0 }, Face(2));
        let path = store.in_use() - nodes;
        assert_eq!(path as u32, b.height + 1, "one branch per level and the tile");
        b.add(&mut store, PrismId { q: 0, r: 0, layer: 0 }, Face(2));
        assert_eq!(store.in_use() - nodes, path, "later writes on the path are in place");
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
        assert_eq!(store.in_use() - nodes, path + 1, "a neighbouring tile costs one node");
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
        let garbage_and_live = store.in_use();
        store.collect(&mut [&mut a, &mut kept]);
        assert!(
            store.in_use() < garbage_and_live / 2,
            "{} of {garbage_and_live}",
            store.in_use()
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
        assert!(store.free_tiles.is_empty(), "compaction leaves no free list");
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
