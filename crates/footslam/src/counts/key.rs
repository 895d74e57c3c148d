//! Where a prism's counters live in the trie: the key of its tile, and the digits of that key
//! that pick a child at each trie level (see the layout in [`super`]).

use super::{BITS, TILE_SIDE};
use crate::hexgrid::PrismId;

/// Where a prism lives: the trie key of its tile and its slot in the tile.
pub(super) fn locate(id: PrismId) -> (u64, usize) {
    let (tq, tr) = (id.q.div_euclid(TILE_SIDE), id.r.div_euclid(TILE_SIDE));
    let slot = (id.q.rem_euclid(TILE_SIDE) * TILE_SIDE + id.r.rem_euclid(TILE_SIDE)) as usize;
    (tile_key(tq, tr, id.layer), slot)
}

/// The child index of `key` at trie level `level` (0: the level whose children are tiles).
pub(super) fn digit(key: u64, level: u32) -> usize {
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
pub(super) fn untile_key(key: u64) -> (i32, i32, i32) {
    let (q, r) = plane_codes(key);
    (unzigzag(q), unzigzag(r), unzigzag(gather_nibbles(key >> 8)))
}

/// Tile coordinates, inclusive ranges along q and r, and layers: a box of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TileRect {
    pub q: (i32, i32),
    pub r: (i32, i32),
    pub layer: (i32, i32),
}

impl TileRect {
    /// The tiles that hold the prisms of axial coordinates q in `q` and r in `r`, on the layers
    /// `layer` (all inclusive).
    pub fn of_prisms(q: (i32, i32), r: (i32, i32), layer: (i32, i32)) -> TileRect {
        let tile = |v: i32| v.div_euclid(TILE_SIDE);
        TileRect {
            q: (tile(q.0), tile(q.1)),
            r: (tile(r.0), tile(r.1)),
            layer,
        }
    }

    fn meets(&self, [q, r, layer]: [(i32, i32); 3]) -> bool {
        let meets = |a: (i32, i32), b: (i32, i32)| a.0 <= b.1 && b.0 <= a.1;
        meets(self.q, q) && meets(self.r, r) && meets(self.layer, layer)
    }

    fn holds(&self, [q, r, layer]: [(i32, i32); 3]) -> bool {
        let holds = |a: (i32, i32), b: (i32, i32)| a.0 <= b.0 && b.1 <= a.1;
        holds(self.q, q) && holds(self.r, r) && holds(self.layer, layer)
    }

    pub(super) fn holds_tile(&self, key: u64) -> bool {
        let (q, r, layer) = untile_key(key);
        self.holds([(q, q), (r, r), (layer, layer)])
    }
}

/// Where the tiles under a branch lie against a rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Extent {
    Inside,
    Outside,
    Across,
}

/// Bits of the zig-zag encoded layer in a key.
const LAYER_BITS: u32 = 28;

/// Where the tiles under the branch at trie level `level` on the path of `prefix` (the digits
/// above `level`) lie against `rect`. Below the branch the low bits of the zig-zag encoded q, r
/// and layer are free: a range of 2^b codes, which is a range of coordinates and its mirror
/// image across zero (codes 2v for v >= 0, -2v - 1 for v < 0).
pub(super) fn extent(prefix: u64, level: u32, rect: &TileRect) -> Extent {
    // Plane digits at or below `level`: digit 0, then digits 1, 3, 5, ... (two bits of q and two
    // of r each); layer digits: 2, 4, 6, ... (four bits each).
    let free = (2 * (1 + level.div_ceil(2))).min(PLANE_BITS);
    if free >= PLANE_BITS {
        return Extent::Across;
    }
    let free_layer = (4 * (level / 2)).min(LAYER_BITS);
    let (zq, zr) = plane_codes(prefix);
    let zl = gather_nibbles(prefix >> 8);
    let halves = |code: u64, free: u32| {
        if free == 0 {
            let v = unzigzag(code);
            return [(v, v); 2];
        }
        let lo = (code >> free << free) as i64;
        let hi = lo + (1i64 << free);
        [
            ((lo / 2) as i32, (hi / 2 - 1) as i32),
            ((-hi / 2) as i32, (-lo / 2 - 1) as i32),
        ]
    };
    let (qs, rs, ls) = (halves(zq, free), halves(zr, free), halves(zl, free_layer));
    let (mut any_in, mut all_in) = (false, true);
    for q in qs {
        for r in rs {
            for l in ls {
                any_in |= rect.meets([q, r, l]);
                all_in &= rect.holds([q, r, l]);
            }
        }
    }
    match (any_in, all_in) {
        (false, _) => Extent::Outside,
        (true, true) => Extent::Inside,
        (true, false) => Extent::Across,
    }
}

/// The zig-zag codes of q and r in a key.
fn plane_codes(key: u64) -> (u64, u64) {
    let plane = (key & 0xff) | gather_nibbles(key >> 12) << 8;
    let (mut q, mut r) = (0u64, 0u64);
    for bit in 0..PLANE_BITS {
        q |= ((plane >> (2 * bit)) & 1) << bit;
        r |= ((plane >> (2 * bit + 1)) & 1) << bit;
    }
    (q, r)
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
