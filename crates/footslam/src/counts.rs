//! A particle's transition counts on the faces of the prisms it has crossed, as a persistent
//! (copy-on-write) trie of tiles, so that particles copied at resampling share every tile they
//! have not changed since.
//!
//! Layout: a tile holds the 8 face counters of 4 x 4 hexagons of one layer. Tiles are found by a
//! key made of the zig-zag encoded tile coordinates, bit-interleaved (Morton order) so that tiles
//! close in space share trie paths; each trie level consumes 4 bits (16 children). The trie grows
//! in height when a key does not fit. Writing copies only the nodes on one root-to-tile path, and
//! only those still shared with another particle (`Arc::make_mut`).
//!
//! The tile the particle is working in is kept as a private copy next to the trie (the "work
//! tile"): reads and writes there touch no shared node, and it is written back into the trie (one
//! path copy) only when the particle moves on to another tile. Copying a particle copies the work
//! tile (256 bytes, no reference counts).

use std::collections::HashSet;
use std::sync::Arc;

use crate::hexgrid::{Face, PrismId};

/// Counters of one prism, one per face.
pub type FaceCounts = [u16; Face::COUNT];

const TILE_SIDE: i32 = 4;
const TILE_PRISMS: usize = (TILE_SIDE * TILE_SIDE) as usize;
const FANOUT: usize = 16;
const BITS: u32 = 4;

#[derive(Clone)]
enum Node {
    Branch([Option<Arc<Node>>; FANOUT]),
    Tile([FaceCounts; TILE_PRISMS]),
}

/// The counts of one particle. `Clone` is O(1): it shares the trie and copies the work tile.
#[derive(Clone, Default)]
pub struct TransitionCounts {
    root: Option<Arc<Node>>,
    /// Branch levels above the tiles.
    height: u32,
    work: Option<WorkTile>,
}

/// The private copy of the tile being written, with its trie key.
#[derive(Clone)]
struct WorkTile {
    key: u64,
    counts: [FaceCounts; TILE_PRISMS],
    dirty: bool,
}

/// Where a prism lives: the trie key of its tile and its slot in the tile.
fn locate(id: PrismId) -> (u64, usize) {
    let (tq, tr) = (id.q.div_euclid(TILE_SIDE), id.r.div_euclid(TILE_SIDE));
    let slot = (id.q.rem_euclid(TILE_SIDE) * TILE_SIDE + id.r.rem_euclid(TILE_SIDE)) as usize;
    (morton(zigzag(tq), zigzag(tr), zigzag(id.layer)), slot)
}

fn zigzag(v: i32) -> u64 {
    ((v << 1) ^ (v >> 31)) as u32 as u64
}

/// Interleave the low 21 bits of three numbers.
fn morton(a: u64, b: u64, c: u64) -> u64 {
    let mut key = 0u64;
    for bit in 0..21 {
        key |= ((a >> bit) & 1) << (3 * bit);
        key |= ((b >> bit) & 1) << (3 * bit + 1);
        key |= ((c >> bit) & 1) << (3 * bit + 2);
    }
    key
}

fn empty_branch() -> Node {
    Node::Branch(Default::default())
}

impl TransitionCounts {
    pub fn new() -> Self {
        Self::default()
    }

    /// The counters of prism `id` (zeros if never crossed).
    pub fn get(&self, id: PrismId) -> FaceCounts {
        let (key, slot) = locate(id);
        match &self.work {
            Some(w) if w.key == key => w.counts[slot],
            _ => self.trie_tile(key).map_or([0; Face::COUNT], |t| t[slot]),
        }
    }

    /// Adds one crossing to face `face` of prism `id` (saturating).
    pub fn add(&mut self, id: PrismId, face: Face) {
        let (key, slot) = locate(id);
        if self.work.as_ref().is_none_or(|w| w.key != key) {
            self.flush();
            let counts = self.trie_tile(key).copied().unwrap_or([[0; Face::COUNT]; TILE_PRISMS]);
            self.work = Some(WorkTile {
                key,
                counts,
                dirty: false,
            });
        }
        let work = self.work.as_mut().expect("work tile loaded above");
        let c = &mut work.counts[slot][face.index()];
        *c = c.saturating_add(1);
        work.dirty = true;
    }

    /// Writes the work tile back into the trie.
    fn flush(&mut self) {
        if let Some(w) = self.work.take().filter(|w| w.dirty) {
            self.store_tile(w.key, w.counts);
        }
    }

    /// The tile with trie key `key`, if it exists.
    fn trie_tile(&self, key: u64) -> Option<&[FaceCounts; TILE_PRISMS]> {
        if self.height < 16 && key >> (BITS * self.height) != 0 {
            return None;
        }
        let mut node = self.root.as_ref()?;
        for level in (0..self.height).rev() {
            let Node::Branch(children) = node.as_ref() else {
                unreachable!("tiles sit at level 0")
            };
            node = children[((key >> (BITS * level)) & 0xf) as usize].as_ref()?;
        }
        match node.as_ref() {
            Node::Tile(counts) => Some(counts),
            Node::Branch(_) => unreachable!("level 0 holds tiles"),
        }
    }

    /// Puts `counts` at `key`, copying the shared nodes on the way (path copy).
    fn store_tile(&mut self, key: u64, tile: [FaceCounts; TILE_PRISMS]) {
        self.grow_to_fit(key);
        let mut node = self.root.get_or_insert_with(|| Arc::new(empty_branch()));
        for level in (0..self.height).rev() {
            let Node::Branch(children) = Arc::make_mut(node) else {
                unreachable!("branches above level 0")
            };
            let child = &mut children[((key >> (BITS * level)) & 0xf) as usize];
            if level == 0 {
                // The tile itself is replaced, never copied first.
                match child {
                    Some(node) => match Arc::get_mut(node) {
                        Some(Node::Tile(counts)) => *counts = tile,
                        _ => *node = Arc::new(Node::Tile(tile)),
                    },
                    None => *child = Some(Arc::new(Node::Tile(tile))),
                }
                return;
            }
            node = child.get_or_insert_with(|| Arc::new(empty_branch()));
        }
    }

    /// Adds branch levels on top until `key` fits under the root.
    fn grow_to_fit(&mut self, key: u64) {
        if self.height == 0 {
            self.height = 1;
            self.root = None;
        }
        while self.height < 16 && key >> (BITS * self.height) != 0 {
            if let Some(old) = self.root.take() {
                let mut children: [Option<Arc<Node>>; FANOUT] = Default::default();
                children[0] = Some(old);
                self.root = Some(Arc::new(Node::Branch(children)));
            }
            self.height += 1;
        }
    }

    /// A copy that shares nothing (the benchmark baseline `MapSharing::DeepCopy`).
    pub fn deep_copy(&self) -> Self {
        fn copy(node: &Node) -> Node {
            match node {
                Node::Tile(counts) => Node::Tile(*counts),
                Node::Branch(children) => {
                    Node::Branch(std::array::from_fn(|i| children[i].as_ref().map(|c| Arc::new(copy(c)))))
                }
            }
        }
        TransitionCounts {
            root: self.root.as_ref().map(|r| Arc::new(copy(r))),
            height: self.height,
            work: self.work.clone(),
        }
    }

    /// Every prism with a non-zero counter, with its counters.
    pub fn for_each(&self, f: impl FnMut(PrismId, &FaceCounts)) {
        let mut flushed = self.clone();
        flushed.flush();
        flushed.for_each_in_trie(f);
    }

    fn for_each_in_trie(&self, mut f: impl FnMut(PrismId, &FaceCounts)) {
        fn walk(node: &Node, level: u32, prefix: u64, f: &mut dyn FnMut(PrismId, &FaceCounts)) {
            match node {
                Node::Branch(children) => {
                    for (i, child) in children.iter().enumerate() {
                        if let Some(child) = child {
                            let key = prefix | ((i as u64) << (BITS * (level - 1)));
                            walk(child, level - 1, key, f);
                        }
                    }
                }
                Node::Tile(counts) => {
                    let (tq, tr, layer) = unmorton(prefix);
                    for (slot, c) in counts.iter().enumerate() {
                        if c.iter().any(|&n| n > 0) {
                            let q = tq * TILE_SIDE + slot as i32 / TILE_SIDE;
                            let r = tr * TILE_SIDE + slot as i32 % TILE_SIDE;
                            f(PrismId { q, r, layer }, c);
                        }
                    }
                }
            }
        }
        if let Some(root) = &self.root {
            walk(root, self.height, 0, &mut f);
        }
    }

    /// Adds the nodes of this map not yet in `seen` to the tally; returns bytes added.
    pub fn count_new_bytes(&self, seen: &mut HashSet<usize>) -> usize {
        fn walk(node: &Arc<Node>, seen: &mut HashSet<usize>) -> usize {
            if !seen.insert(Arc::as_ptr(node) as usize) {
                return 0;
            }
            // Arc header (two counters) plus the node itself.
            let own = std::mem::size_of::<Node>() + 2 * std::mem::size_of::<usize>();
            match node.as_ref() {
                Node::Tile(_) => own,
                Node::Branch(children) => own + children.iter().flatten().map(|c| walk(c, seen)).sum::<usize>(),
            }
        }
        self.root.as_ref().map_or(0, |r| walk(r, seen))
    }
}

fn unzigzag(v: u64) -> i32 {
    let v = v as u32;
    ((v >> 1) as i32) ^ -((v & 1) as i32)
}

fn unmorton(key: u64) -> (i32, i32, i32) {
    let (mut a, mut b, mut c) = (0u64, 0u64, 0u64);
    for bit in 0..21 {
        a |= ((key >> (3 * bit)) & 1) << bit;
        b |= ((key >> (3 * bit + 1)) & 1) << bit;
        c |= ((key >> (3 * bit + 2)) & 1) << bit;
    }
    (unzigzag(a), unzigzag(b), unzigzag(c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_round_trip_and_copies_are_independent() {
        let mut a = TransitionCounts::new();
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
                a.add(*id, Face(i as u8));
            }
        }
        let b = a.clone();
        let mut c = a.deep_copy();
        c.add(ids[0], Face(0));
        a.add(ids[1], Face(1));
        assert_eq!(b.get(ids[0])[0], 1);
        assert_eq!(c.get(ids[0])[0], 2);
        assert_eq!(a.get(ids[1])[1], 3);
        assert_eq!(b.get(ids[1])[1], 2);
        assert_eq!(a.get(ids[2])[2], 3);
        assert_eq!(a.get(PrismId { q: 1, r: 0, layer: 0 }), [0; 8]);
        let mut listed = Vec::new();
        a.for_each(|id, c| listed.push((id, c.iter().map(|&n| n as u32).sum::<u32>())));
        listed.sort();
        assert_eq!(listed, vec![(ids[1], 3), (ids[0], 1), (ids[2], 3)]);
    }

    #[test]
    fn shared_copies_count_their_nodes_once() {
        let mut a = TransitionCounts::new();
        for q in 0..40 {
            a.add(PrismId { q, r: 0, layer: 0 }, Face(0));
        }
        let b = a.clone();
        let mut seen = HashSet::new();
        let first = a.count_new_bytes(&mut seen);
        assert!(first > 0);
        assert_eq!(b.count_new_bytes(&mut seen), 0);
        let mut seen = HashSet::new();
        a.count_new_bytes(&mut seen);
        assert_eq!(b.deep_copy().count_new_bytes(&mut seen), first);
    }
}
