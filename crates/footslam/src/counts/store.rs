//! The nodes of every map of one filter: branches of two sizes, tiles, their owner tags, and the
//! collection of the nodes no map reaches any more.
//!
//! A branch has 16 children, but most branches of a filter hold a few: the paths a particle owns
//! alone are thin (the lowest branches it wrote since its last resampling hold one to three
//! tiles; a level of the layer digit holds one floor). So a branch starts *sparse*, four children
//! in 32 bytes, and is widened to a *full* one (72 bytes) when a fifth is added. A reference to a
//! branch says which kind it is in its top bit.

use super::{FANOUT, FaceCounts, NONE, TILE_PRISMS, TransitionCounts};
use crate::hexgrid::Face;

/// Which map made a node; only that map changes it in place.
pub(super) type Owner = u64;

/// The store is collected when it has grown by half over what was live after the last collection.
/// Marking costs what is live, so collecting rarely keeps its share of the time small; the price
/// is memory (up to 1.5 times what is live). Memory is what limits how many responders one
/// server holds, and an update costs a fraction of its time budget, so the balance leans to memory.
fn collect_threshold(live: usize) -> usize {
    live + live / 2
}
/// The store is not collected before it holds this many nodes.
const MIN_COLLECT_AT: usize = 1 << 14;

/// The top bit of a branch reference: set for a full branch, clear for a sparse one.
const FULL: u32 = 1 << 31;
/// Children of a sparse branch.
const SPARSE_SLOTS: usize = 4;

/// A branch reference taken apart: which pool, and the index in it.
#[derive(Clone, Copy)]
enum Kind {
    Full(usize),
    Sparse(usize),
}

fn kind(branch: u32) -> Kind {
    if branch & FULL != 0 {
        Kind::Full((branch & !FULL) as usize)
    } else {
        Kind::Sparse(branch as usize)
    }
}

#[derive(Clone, Copy)]
struct FullBranch {
    children: [u32; FANOUT],
    owner: Owner,
}

/// Up to four children, those of the set bits of `digits` in digit order.
#[derive(Clone, Copy)]
struct SparseBranch {
    digits: u16,
    children: [u32; SPARSE_SLOTS],
    owner: Owner,
}

impl SparseBranch {
    fn empty(owner: Owner) -> Self {
        SparseBranch {
            digits: 0,
            children: [NONE; SPARSE_SLOTS],
            owner,
        }
    }

    /// Where the child of digit `d` is (or would go) among `children`.
    #[inline]
    fn slot(&self, d: usize) -> usize {
        (self.digits & ((1 << d) - 1)).count_ones() as usize
    }

    #[inline]
    fn child(&self, d: usize) -> u32 {
        if self.digits >> d & 1 == 0 {
            NONE
        } else {
            self.children[self.slot(d)]
        }
    }

    /// Whether digit `d` has a child or there is a free slot for one.
    #[inline]
    fn has_room(&self, d: usize) -> bool {
        self.digits >> d & 1 == 1 || (self.digits.count_ones() as usize) < SPARSE_SLOTS
    }

    /// Sets the child of digit `d`; it must have room ([`Self::has_room`]).
    #[inline]
    fn set(&mut self, d: usize, child: u32) {
        let slot = self.slot(d);
        if self.digits >> d & 1 == 0 {
            self.children.copy_within(slot..SPARSE_SLOTS - 1, slot + 1);
            self.digits |= 1 << d;
        }
        self.children[slot] = child;
    }

    /// Removes the child of digit `d`, if any.
    fn remove(&mut self, d: usize) {
        if self.digits >> d & 1 == 1 {
            let slot = self.slot(d);
            self.children.copy_within(slot + 1.., slot);
            self.children[SPARSE_SLOTS - 1] = NONE;
            self.digits &= !(1 << d);
        }
    }

    /// (digit, child) of every child.
    fn each(&self) -> impl Iterator<Item = (usize, u32)> + '_ {
        let digits = (0..FANOUT).filter(|&d| self.digits >> d & 1 == 1);
        digits.zip(self.children)
    }

    fn widened(&self, owner: Owner) -> FullBranch {
        let mut children = [NONE; FANOUT];
        for (d, child) in self.each() {
            children[d] = child;
        }
        FullBranch { children, owner }
    }
}

#[derive(Clone, Copy)]
struct Tile {
    counts: [FaceCounts; TILE_PRISMS],
    owner: Owner,
}

/// How many nodes a [`MapStore`] has in use (live, or dead and not yet collected).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NodeCounts {
    /// Branches of both kinds.
    pub branches: usize,
    /// Of those, the sparse ones (four children or fewer).
    pub sparse_branches: usize,
    pub tiles: usize,
}

/// Nodes of one kind and their mark bits. The unmarked slots of the last collection are the free
/// ones: they are handed out in ascending order by a cursor over the mark bits (a lazy sweep, no
/// free list: building one cost a third of each collection).
#[derive(Clone)]
struct Pool<T> {
    items: Vec<T>,
    live: Marks,
    /// Free slots left at or after `cursor` (all of them below the length at the last collection).
    free: usize,
    /// Where the search for the next free slot starts.
    cursor: usize,
}

impl<T: Copy> Pool<T> {
    fn new() -> Self {
        Pool {
            items: Vec::new(),
            live: Marks::default(),
            free: 0,
            cursor: 0,
        }
    }

    #[inline]
    fn alloc(&mut self, item: T) -> u32 {
        if self.free > 0 {
            let i = self.live.next_clear(self.cursor);
            self.cursor = i + 1;
            self.free -= 1;
            self.items[i] = item;
            i as u32
        } else {
            grow_gently(&mut self.items);
            self.items.push(item);
            (self.items.len() - 1) as u32
        }
    }

    fn in_use(&self) -> usize {
        self.items.len() - self.free
    }

    /// Bytes held: capacity and mark bits.
    fn bytes(&self) -> usize {
        self.items.capacity() * std::mem::size_of::<T>() + self.live.bytes()
    }

    fn live_bytes(&self) -> usize {
        self.live.count() * std::mem::size_of::<T>()
    }

    /// Bytes of the items' capacity (what compaction gives back).
    fn item_bytes(&self) -> usize {
        self.items.capacity() * std::mem::size_of::<T>()
    }

    /// Makes the unmarked slots the free ones, new nodes going to the lowest first.
    fn free_unmarked(&mut self) {
        self.free = self.items.len() - self.live.count();
        self.cursor = 0;
    }

    /// Moves the marked items to the front (keeping their order), truncates the rest, releases
    /// the memory but for room to grow, and returns each old index's new index (meaningful for
    /// marked items only).
    fn slide_to_front(&mut self) -> Vec<u32> {
        let mut new_index = vec![NONE; self.items.len()];
        let mut next = 0usize;
        for (old, moved_to) in new_index.iter_mut().enumerate() {
            if self.live.get(old as u32) {
                self.items[next] = self.items[old];
                *moved_to = next as u32;
                next += 1;
            }
        }
        self.items.truncate(next);
        self.items.shrink_to(2 * next);
        self.live = Marks::default();
        self.free = 0;
        new_index
    }
}

/// The nodes of every map of one filter.
#[derive(Clone)]
pub struct MapStore {
    full: Pool<FullBranch>,
    sparse: Pool<SparseBranch>,
    tiles: Pool<Tile>,
    next_owner: Owner,
    /// Collect when this many nodes are in use ([`collect_threshold`] of what was live after the last collection).
    collect_at: usize,
}

impl Default for MapStore {
    fn default() -> Self {
        Self::new()
    }
}

impl MapStore {
    pub fn new() -> Self {
        MapStore {
            full: Pool::new(),
            sparse: Pool::new(),
            tiles: Pool::new(),
            next_owner: 0,
            collect_at: MIN_COLLECT_AT,
        }
    }

    pub(super) fn fresh_owner(&mut self) -> Owner {
        self.next_owner += 1;
        self.next_owner
    }

    /// A map with no counts.
    pub fn new_map(&mut self) -> TransitionCounts {
        TransitionCounts::empty(self.fresh_owner())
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

    /// A copy of `map` that shares nothing (the benchmark baseline `MapCopy::Deep`).
    pub fn deep_copy(&mut self, map: &TransitionCounts) -> TransitionCounts {
        let mut copy = TransitionCounts::empty(self.fresh_owner());
        if map.root != NONE {
            copy.root = self.copy_subtree(map.root, map.height - 1, copy.owner);
            copy.height = map.height;
        }
        copy
    }

    fn copy_subtree(&mut self, branch: u32, level: u32, owner: Owner) -> u32 {
        let mut copy = self.branch_copy(branch, owner);
        for (d, child) in self
            .children(branch)
            .into_iter()
            .enumerate()
            .filter(|&(_, c)| c != NONE)
        {
            let child = if level == 0 {
                let tile = self.tiles.items[child as usize];
                self.tiles.alloc(Tile { owner, ..tile })
            } else {
                self.copy_subtree(child, level - 1, owner)
            };
            copy.set(d, child);
        }
        self.alloc_branch(copy)
    }

    // ---- branches of either kind, by reference ----

    /// The child of `branch` at digit `d`, or `NONE`.
    #[inline]
    pub(super) fn child(&self, branch: u32, d: usize) -> u32 {
        match kind(branch) {
            Kind::Full(i) => self.full.items[i].children[d],
            Kind::Sparse(i) => self.sparse.items[i].child(d),
        }
    }

    /// The children of `branch` by digit (`NONE` where there is none).
    pub(super) fn children(&self, branch: u32) -> [u32; FANOUT] {
        match kind(branch) {
            Kind::Full(i) => self.full.items[i].children,
            Kind::Sparse(i) => self.sparse.items[i].widened(0).children,
        }
    }

    /// The branch as a value of either kind, tagged `owner` (a working copy).
    fn branch_copy(&self, branch: u32, owner: Owner) -> AnyBranch {
        match kind(branch) {
            Kind::Full(i) => AnyBranch::Full(FullBranch {
                owner,
                ..self.full.items[i]
            }),
            Kind::Sparse(i) => AnyBranch::Sparse(SparseBranch {
                owner,
                ..self.sparse.items[i]
            }),
        }
    }

    #[inline]
    fn alloc_branch(&mut self, branch: AnyBranch) -> u32 {
        match branch {
            AnyBranch::Full(b) => self.full.alloc(b) | FULL,
            AnyBranch::Sparse(b) => self.sparse.alloc(b),
        }
    }

    /// A new branch whose only child, at digit 0, is `child`.
    pub(super) fn branch_above(&mut self, child: u32, owner: Owner) -> u32 {
        let mut branch = SparseBranch::empty(owner);
        branch.set(0, child);
        self.sparse.alloc(branch)
    }

    /// Sets the child of `branch` at digit `d`; `branch` must have room for it, as
    /// [`Self::writable_branch`] makes sure.
    #[inline]
    pub(super) fn set_child(&mut self, branch: u32, d: usize, child: u32) {
        match kind(branch) {
            Kind::Full(i) => self.full.items[i].children[d] = child,
            Kind::Sparse(i) => self.sparse.items[i].set(d, child),
        }
    }

    /// `branch` if `owner` may change it in place and it has room for a child at digit `d`, else
    /// a copy that `owner` may change and that has the room (widened if need be; a new empty
    /// branch for `NONE`). A sparse branch `owner` owns but that is full is left to the collector:
    /// only this map reached it, through the parent that now points at the wider copy.
    #[inline]
    pub(super) fn writable_branch(&mut self, branch: u32, owner: Owner, d: usize) -> u32 {
        if branch == NONE {
            return self.sparse.alloc(SparseBranch::empty(owner));
        }
        if self.writable_in_place(branch, owner, d) {
            return branch;
        }
        let copy = match self.branch_copy(branch, owner) {
            AnyBranch::Sparse(b) if !b.has_room(d) => AnyBranch::Full(b.widened(owner)),
            b => b,
        };
        self.alloc_branch(copy)
    }

    /// Whether `owner` may change `branch` in place (only the map of that tag reaches it).
    pub(super) fn owns_branch(&self, branch: u32, owner: Owner) -> bool {
        match kind(branch) {
            Kind::Full(i) => self.full.items[i].owner == owner,
            Kind::Sparse(i) => self.sparse.items[i].owner == owner,
        }
    }

    /// `branch` with the children at the digits of `changes` replaced (`NONE`: removed): in place
    /// if `in_place`, else as a new branch tagged `owner`. Only existing children are replaced or
    /// removed, so a sparse branch keeps room for them.
    pub(super) fn with_children(&mut self, branch: u32, changes: &[(usize, u32)], in_place: bool, owner: Owner) -> u32 {
        let mut b = self.branch_copy(branch, owner);
        for &(d, child) in changes {
            match (&mut b, child) {
                (AnyBranch::Full(f), _) => f.children[d] = child,
                (AnyBranch::Sparse(s), NONE) => s.remove(d),
                (AnyBranch::Sparse(s), _) => s.set(d, child),
            }
        }
        if !in_place {
            return self.alloc_branch(b);
        }
        match (kind(branch), b) {
            (Kind::Full(i), AnyBranch::Full(f)) => self.full.items[i].children = f.children,
            (Kind::Sparse(i), AnyBranch::Sparse(s)) => {
                self.sparse.items[i].digits = s.digits;
                self.sparse.items[i].children = s.children;
            }
            _ => unreachable!("a branch copy keeps its kind"),
        }
        branch
    }

    /// Like [`Self::writable_branch`], for a tile.
    #[inline]
    pub(super) fn writable_tile(&mut self, tile: u32, owner: Owner) -> u32 {
        match tile {
            NONE => self.tiles.alloc(Tile {
                counts: [[0; Face::COUNT]; TILE_PRISMS],
                owner,
            }),
            t if self.tiles.items[t as usize].owner == owner => t,
            t => {
                let copy = self.tiles.items[t as usize];
                self.tiles.alloc(Tile { owner, ..copy })
            }
        }
    }

    /// The counters of the prisms of `tile`.
    #[inline]
    pub(super) fn tile_counts(&self, tile: u32) -> &[FaceCounts; TILE_PRISMS] {
        &self.tiles.items[tile as usize].counts
    }

    #[inline]
    pub(super) fn tile_counts_mut(&mut self, tile: u32) -> &mut [FaceCounts; TILE_PRISMS] {
        &mut self.tiles.items[tile as usize].counts
    }

    /// Whether `owner` may change `tile` in place.
    #[inline]
    pub(super) fn owns_tile(&self, tile: u32, owner: Owner) -> bool {
        self.tiles.items[tile as usize].owner == owner
    }

    /// Whether `owner` may change `branch` in place and it has, or has room for, a child at digit `d`.
    #[inline]
    pub(super) fn writable_in_place(&self, branch: u32, owner: Owner, d: usize) -> bool {
        match kind(branch) {
            Kind::Full(i) => self.full.items[i].owner == owner,
            Kind::Sparse(i) => self.sparse.items[i].owner == owner && self.sparse.items[i].has_room(d),
        }
    }

    /// Starts bringing the nodes that `map` is most likely to need next into the cache: its
    /// recent tile and lowest branch, where its next crossing nearly always starts. The filter
    /// asks for this a few particles ahead of the one it moves, so that the misses overlap.
    pub fn prefetch(&self, map: &TransitionCounts) {
        if let Some(tile) = self.tiles.items.get(map.recent.1 as usize) {
            prefetch(tile);
        }
        if map.recent_branch.1 != NONE {
            self.prefetch_branch(map.recent_branch.1);
        }
    }

    /// Starts loading `tile`'s counters into the cache (a pass reads millions of them in an order
    /// unrelated to where they lie).
    pub fn prefetch_tile(&self, tile: u32) {
        if let Some(tile) = self.tiles.items.get(tile as usize) {
            prefetch(tile);
        }
    }

    // ---- collection ----

    /// Nodes in use (live, or unreachable and not yet collected).
    fn in_use(&self) -> usize {
        self.full.in_use() + self.sparse.in_use() + self.tiles.in_use()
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
        let live = self.full.live_bytes() + self.sparse.live_bytes() + self.tiles.live_bytes();
        let held = self.full.item_bytes() + self.sparse.item_bytes() + self.tiles.item_bytes();
        let stored = self.full.items.len() + self.sparse.items.len() + self.tiles.items.len();
        if stored > MIN_COLLECT_AT && 2 * held > 5 * live {
            self.compact(maps);
        } else {
            self.full.free_unmarked();
            self.sparse.free_unmarked();
            self.tiles.free_unmarked();
        }
        self.collect_at = collect_threshold(self.in_use()).max(MIN_COLLECT_AT);
    }

    /// Sets the mark bits of every node reachable from `maps`. The branches wait in a queue, not
    /// a stack, and each is prefetched a few places before its turn: a branch is nearly always a
    /// cache miss, and this way the misses of independent branches overlap.
    fn mark(&mut self, maps: &[&mut TransitionCounts]) {
        self.full.live.clear(self.full.items.len());
        self.sparse.live.clear(self.sparse.items.len());
        self.tiles.live.clear(self.tiles.items.len());
        let mut queue: Vec<(u32, u32)> = Vec::with_capacity(maps.len());
        for map in maps.iter().filter(|m| m.root != NONE) {
            if !self.mark_branch(map.root) {
                queue.push((map.root, map.height - 1));
            }
        }
        let mut next = 0;
        while let Some(&(branch, level)) = queue.get(next) {
            if let Some(&(ahead, _)) = queue.get(next + super::PREFETCH_AHEAD) {
                self.prefetch_branch(ahead);
            }
            next += 1;
            // The children by value: marking them changes the store.
            let (children, n) = match kind(branch) {
                Kind::Full(i) => (self.full.items[i].children, FANOUT),
                Kind::Sparse(i) => {
                    let sparse = &self.sparse.items[i];
                    let mut children = [NONE; FANOUT];
                    children[..SPARSE_SLOTS].copy_from_slice(&sparse.children);
                    (children, sparse.digits.count_ones() as usize)
                }
            };
            for &child in children[..n].iter().filter(|&&c| c != NONE) {
                if level == 0 {
                    self.tiles.live.test_and_set(child);
                } else if !self.mark_branch(child) {
                    queue.push((child, level - 1));
                }
            }
        }
    }

    /// Sets the mark bit of `branch`; returns whether it was set before.
    fn mark_branch(&mut self, branch: u32) -> bool {
        match kind(branch) {
            Kind::Full(i) => self.full.live.test_and_set(i as u32),
            Kind::Sparse(i) => self.sparse.live.test_and_set(i as u32),
        }
    }

    pub(super) fn prefetch_branch(&self, branch: u32) {
        match kind(branch) {
            Kind::Full(i) => prefetch(&self.full.items[i]),
            Kind::Sparse(i) => prefetch(&self.sparse.items[i]),
        }
    }

    /// Moves the marked nodes to the front of the store (keeping their order), rewrites every
    /// index to them, and releases the rest of the memory but for room to grow.
    fn compact(&mut self, maps: &mut [&mut TransitionCounts]) {
        let new_full = self.full.slide_to_front();
        let new_sparse = self.sparse.slide_to_front();
        let new_tile = self.tiles.slide_to_front();
        let moved = |branch: u32| match branch {
            NONE => NONE,
            b => match kind(b) {
                Kind::Full(i) => new_full[i] | FULL,
                Kind::Sparse(i) => new_sparse[i],
            },
        };
        // Children of branches at level 0 are tiles, all others branches: only a walk from the
        // roots knows which, so rewrite along it, each branch once.
        let mut rewritten = (vec![false; self.full.items.len()], vec![false; self.sparse.items.len()]);
        for map in maps.iter_mut().filter(|m| m.root != NONE) {
            map.root = moved(map.root);
            if map.recent.1 != NONE {
                map.recent.1 = new_tile[map.recent.1 as usize];
            }
            map.recent_branch.1 = moved(map.recent_branch.1);
            let mut stack = vec![(map.root, map.height - 1)];
            while let Some((branch, level)) = stack.pop() {
                let done = match kind(branch) {
                    Kind::Full(i) => &mut rewritten.0[i],
                    Kind::Sparse(i) => &mut rewritten.1[i],
                };
                if std::mem::replace(done, true) {
                    continue;
                }
                let mut rewrite = |child: &mut u32| {
                    if level == 0 {
                        *child = new_tile[*child as usize];
                    } else {
                        *child = moved(*child);
                        stack.push((*child, level - 1));
                    }
                };
                match kind(branch) {
                    Kind::Full(i) => {
                        let children = &mut self.full.items[i].children;
                        children.iter_mut().filter(|c| **c != NONE).for_each(&mut rewrite);
                    }
                    Kind::Sparse(i) => {
                        let sparse = &mut self.sparse.items[i];
                        let n = sparse.digits.count_ones() as usize;
                        sparse.children[..n].iter_mut().for_each(&mut rewrite);
                    }
                }
            }
        }
    }

    /// Nodes in use now (live or not yet collected): what [`Self::memory_bytes`] is made of.
    pub fn node_counts(&self) -> NodeCounts {
        NodeCounts {
            branches: self.full.in_use() + self.sparse.in_use(),
            sparse_branches: self.sparse.in_use(),
            tiles: self.tiles.in_use(),
        }
    }

    /// Bytes of the nodes in use (live, or unreachable and not yet collected): what the store
    /// holds but for the room it keeps to grow.
    pub fn in_use_bytes(&self) -> usize {
        self.full.in_use() * std::mem::size_of::<FullBranch>()
            + self.sparse.in_use() * std::mem::size_of::<SparseBranch>()
            + self.tiles.in_use() * std::mem::size_of::<Tile>()
    }

    /// Heap bytes held by the store, unreachable nodes not yet collected included.
    pub fn memory_bytes(&self) -> usize {
        self.full.bytes() + self.sparse.bytes() + self.tiles.bytes()
    }

    /// Nodes in use, as [`Self::in_use`] (for the tests).
    #[cfg(test)]
    pub(super) fn nodes_in_use(&self) -> usize {
        self.in_use()
    }

    /// Free tile slots (for the tests).
    #[cfg(test)]
    pub(super) fn free_tile_slots(&self) -> usize {
        self.tiles.free
    }
}

/// A branch of either kind, as a value.
enum AnyBranch {
    Full(FullBranch),
    Sparse(SparseBranch),
}

impl AnyBranch {
    /// Sets the child at digit `d` (a sparse branch must have room for it).
    fn set(&mut self, d: usize, child: u32) {
        match self {
            AnyBranch::Full(b) => b.children[d] = child,
            AnyBranch::Sparse(b) => b.set(d, child),
        }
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

    /// The first clear bit at or after `from`; there must be one among the words held.
    #[inline]
    fn next_clear(&self, from: usize) -> usize {
        let mut w = from / 64;
        let mut clear = !self.words[w] & (u64::MAX << (from % 64));
        while clear == 0 {
            w += 1;
            clear = !self.words[w];
        }
        w * 64 + clear.trailing_zeros() as usize
    }

    fn bytes(&self) -> usize {
        self.words.capacity() * std::mem::size_of::<u64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sparse_branch_keeps_its_children_in_digit_order_and_widens_intact() {
        let mut b = SparseBranch::empty(7);
        for (d, child) in [(9, 90), (2, 20), (15, 150), (0, 0)] {
            assert!(b.has_room(d));
            b.set(d, child);
        }
        assert_eq!(b.each().collect::<Vec<_>>(), vec![(0, 0), (2, 20), (9, 90), (15, 150)]);
        assert!(!b.has_room(5), "four children fill it");
        assert!(b.has_room(9), "a digit it has can be set again");
        b.set(9, 91);
        assert_eq!((b.child(9), b.child(5), b.child(15)), (91, NONE, 150));
        let full = b.widened(8);
        let mut expected = [NONE; FANOUT];
        for (d, c) in [(0, 0), (2, 20), (9, 91), (15, 150)] {
            expected[d] = c;
        }
        assert_eq!((full.children, full.owner), (expected, 8));
    }

    #[test]
    fn after_a_collection_the_unmarked_slots_are_handed_out_lowest_first_then_new_ones() {
        let mut pool: Pool<u32> = Pool::new();
        for i in 0..200 {
            pool.alloc(i);
        }
        // Live: every third slot, and the whole second word of mark bits.
        let live: Vec<u32> = (0..200).filter(|i| i % 3 == 0 || (64..128).contains(i)).collect();
        pool.live.clear(pool.items.len());
        for &i in &live {
            pool.live.test_and_set(i);
        }
        pool.free_unmarked();
        assert_eq!(pool.in_use(), live.len());
        let expected: Vec<u32> = (0..200).filter(|i| !live.contains(i)).chain(200..205).collect();
        let handed: Vec<u32> = (0..expected.len()).map(|k| pool.alloc(1000 + k as u32)).collect();
        assert_eq!(handed, expected);
        for &i in &live {
            assert_eq!(pool.items[i as usize], i, "live slot {i} kept its node");
        }
        assert_eq!(pool.in_use(), 205);
    }

    #[test]
    fn branches_are_small() {
        assert_eq!(std::mem::size_of::<SparseBranch>(), 32);
        assert_eq!(std::mem::size_of::<FullBranch>(), 72);
        assert_eq!(std::mem::size_of::<Tile>(), 40);
    }
}
