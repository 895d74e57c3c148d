//! The octree's cube, the integer grid points are stored on, and node keys (level + cell).

use crate::Error;

/// An axis-aligned box in the cloud's own frame (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Bounds {
    /// The empty box, to be grown point by point.
    pub fn empty() -> Bounds {
        Bounds {
            min: [f64::INFINITY; 3],
            max: [f64::NEG_INFINITY; 3],
        }
    }

    pub fn grow(&mut self, p: [f64; 3]) {
        for (a, v) in p.into_iter().enumerate() {
            self.min[a] = self.min[a].min(v);
            self.max[a] = self.max[a].max(v);
        }
    }

    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }

    /// Rejects boxes with NaN or inverted corners (a flat box is fine: a scan of one wall).
    pub fn validate(&self) -> Result<(), Error> {
        let ok = (0..3).all(|a| self.min[a].is_finite() && self.max[a].is_finite() && self.min[a] <= self.max[a]);
        if ok {
            Ok(())
        } else {
            Err(Error::BadBounds {
                min: self.min,
                max: self.max,
            })
        }
    }
}

/// The octree's root cube and the integer grid: X = round((x - offset) / scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cube {
    /// Minimum corner of the cube; also the metadata offset (Potree uses the input minimum).
    pub min: [f64; 3],
    /// Edge length in metres.
    pub size: f64,
    /// Metres per integer step, the same on all axes.
    pub scale: f64,
}

impl Cube {
    /// The cube over `bounds`, its edge the largest extent (a point cloud of one point gets 1 m).
    pub fn around(bounds: &Bounds, min_scale: f64) -> Cube {
        let extent = (0..3).map(|a| bounds.max[a] - bounds.min[a]).fold(0.0, f64::max);
        let size = if extent > 0.0 { extent } else { 1.0 };
        // PotreeConverter: scale = max(requested precision, size / 2^30) so integers never overflow.
        let scale = min_scale.max(size / f64::from(1u32 << 30));
        Cube {
            min: bounds.min,
            size,
            scale,
        }
    }

    /// Edge length in grid steps.
    pub fn steps(&self) -> f64 {
        self.size / self.scale
    }

    /// Root spacing: Potree's rule, cube size / 128.
    pub fn spacing(&self) -> f64 {
        self.size / 128.0
    }

    pub fn quantize(&self, p: [f64; 3]) -> [i32; 3] {
        let limit = f64::from(i32::MAX);
        [0, 1, 2].map(|a| ((p[a] - self.min[a]) / self.scale).round().clamp(0.0, limit) as i32)
    }

    pub fn dequantize(&self, q: [i32; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| f64::from(q[a]) * self.scale + self.min[a])
    }

    /// Cell of a grid point at `level` (2^level cells per axis), clamped into the cube.
    pub fn cell(&self, q: [i32; 3], level: u32) -> [u32; 3] {
        let cells = f64::from(1u32 << level);
        let last = (1u32 << level) - 1;
        let steps = self.steps();
        q.map(|v| ((f64::from(v) / steps * cells) as u32).min(last))
    }

    /// Bounding box of a node, as the loaders compute it by halving the root cube.
    pub fn node_bounds(&self, key: &NodeKey) -> Bounds {
        let edge = self.size / f64::from(1u32 << key.level);
        let min = [0, 1, 2].map(|a| self.min[a] + f64::from(key.cell[a]) * edge);
        Bounds {
            min,
            max: min.map(|v| v + edge),
        }
    }
}

/// An octree node: its level and its cell on that level's grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeKey {
    pub level: u32,
    pub cell: [u32; 3],
}

impl NodeKey {
    pub const ROOT: NodeKey = NodeKey {
        level: 0,
        cell: [0, 0, 0],
    };

    /// Child `index`: bit 4 = upper x, bit 2 = upper y, bit 1 = upper z (Potree's naming).
    pub fn child(&self, index: u8) -> NodeKey {
        let bit = |b: u8| u32::from(index & b != 0);
        NodeKey {
            level: self.level + 1,
            cell: [
                self.cell[0] * 2 + bit(4),
                self.cell[1] * 2 + bit(2),
                self.cell[2] * 2 + bit(1),
            ],
        }
    }

    /// Which child of its parent at `level - 1` the cell of `deeper` (at `level`) falls into.
    pub fn child_index_of(&self, deeper: [u32; 3], deeper_level: u32) -> u8 {
        let shift = deeper_level - self.level - 1;
        let half = |a: usize| ((deeper[a] >> shift) & 1) as u8;
        (half(0) << 2) | (half(1) << 1) | half(2)
    }

    /// Potree's node name: "r" then one digit per level.
    pub fn name(&self) -> String {
        let mut name = String::with_capacity(1 + self.level as usize);
        name.push('r');
        for depth in 1..=self.level {
            let shift = self.level - depth;
            let bit = |a: usize| ((self.cell[a] >> shift) & 1) as u8;
            let digit = (bit(0) << 2) | (bit(1) << 1) | bit(2);
            name.push(char::from(b'0' + digit));
        }
        name
    }
}
