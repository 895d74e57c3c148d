//! The grid of hexagonal prisms: hexagons of circumradius `radius` in the horizontal plane, times
//! layers of height `layer_height` in z.
//!
//! CONTRACT (other crates rely on it; the engine owner may add, not change):
//! - hexagons are pointy-top; axial coordinates (q, r); side face k (0..6) has its outward normal at
//!   angle k * 60 degrees counter-clockwise from +x, so the neighbour across side k lies at distance
//!   sqrt(3) * radius in that direction;
//! - face 6 is the top, face 7 the bottom;
//! - layer k spans z in [z_origin + k * layer_height, z_origin + (k + 1) * layer_height).

use serde::{Deserialize, Serialize};

/// One prism of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct PrismId {
    pub q: i32,
    pub r: i32,
    pub layer: i32,
}

/// One of the 8 faces of a prism: 0..6 sides (outward normal at k * 60 degrees), 6 top, 7 bottom.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Face(pub u8);

impl Face {
    pub const TOP: Face = Face(6);
    pub const BOTTOM: Face = Face(7);
    pub const COUNT: usize = 8;
}

/// A segment leaving prism `from` through `face` into `to`, at fraction `t` of the segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    pub from: PrismId,
    pub face: Face,
    pub to: PrismId,
    pub t: f64,
}

/// Grid geometry.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HexGrid {
    pub radius: f64,
    pub layer_height: f64,
    pub z_origin: f64,
}
