//! The plan grid of one level (the paper's regular grid on the x, y plane): per cell the
//! point moments (for the PCA line), the point bounds (for wall ends) and a height profile,
//! one bit per 10 cm above the floor (for "spans floor to ceiling" and "empty to door height").

use crate::levels::LevelSpan;
use crate::pca::Moments;
use pointcloud::Point;

/// Height of one bit of the height profile, metres.
pub const HEIGHT_BIN: f64 = 0.1;

#[derive(Clone, Copy, Debug)]
pub struct Cell {
    pub m: Moments,
    /// Bit k: a point between floor + k * 0.1 m and floor + (k + 1) * 0.1 m.
    pub heights: u64,
    /// Point bounds in the cell, metres relative to the grid origin: min x, min y, max x, max y.
    pub bbox: [f32; 4],
}

impl Default for Cell {
    fn default() -> Self {
        Cell {
            m: Moments::default(),
            heights: 0,
            bbox: [f32::MAX, f32::MAX, f32::MIN, f32::MIN],
        }
    }
}

impl Cell {
    /// Share of the height bits in `from..to` (metres above the floor) that hold points.
    pub fn height_share(&self, from: f64, to: f64) -> f64 {
        height_share(self.heights, from, to)
    }
}

/// Share of the bits of a height profile in `from..to` (metres above the floor) that are set.
pub fn height_share(bits: u64, from: f64, to: f64) -> f64 {
    let (a, b) = (
        (from / HEIGHT_BIN).round() as u32,
        ((to / HEIGHT_BIN).round() as u32).min(64),
    );
    if b <= a {
        return 0.0;
    }
    let mask = if b - a == 64 {
        u64::MAX
    } else {
        ((1u64 << (b - a)) - 1) << a
    };
    (bits & mask).count_ones() as f64 / (b - a) as f64
}

pub struct LevelGrid {
    pub span: LevelSpan,
    pub origin: [f64; 2],
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
    pub cells: Vec<Cell>,
}

impl LevelGrid {
    pub fn new(span: LevelSpan, min: [f64; 2], max: [f64; 2], cell: f64) -> Self {
        let nx = ((max[0] - min[0]) / cell).floor() as usize + 1;
        let ny = ((max[1] - min[1]) / cell).floor() as usize + 1;
        LevelGrid {
            span,
            origin: min,
            cell,
            nx,
            ny,
            cells: vec![Cell::default(); nx * ny],
        }
    }

    /// Cell indices of a plan position, if inside the grid.
    pub fn index(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let i = ((x - self.origin[0]) / self.cell).floor();
        let j = ((y - self.origin[1]) / self.cell).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny).then_some((i as usize, j as usize))
    }

    pub fn at(&self, i: usize, j: usize) -> &Cell {
        &self.cells[j * self.nx + i]
    }

    /// Adds a point of this level: its plan position to the cell, its height to the profile.
    pub fn add(&mut self, p: &Point) {
        let Some((i, j)) = self.index(p.x, p.y) else { return };
        let (x, y) = (p.x - self.origin[0], p.y - self.origin[1]);
        let k = ((p.z - self.span.floor) / HEIGHT_BIN).floor().clamp(0.0, 63.0) as u32;
        let c = &mut self.cells[j * self.nx + i];
        c.m.add(x, y);
        c.heights |= 1 << k;
        let (xf, yf) = (x as f32, y as f32);
        c.bbox = [
            c.bbox[0].min(xf),
            c.bbox[1].min(yf),
            c.bbox[2].max(xf),
            c.bbox[3].max(yf),
        ];
    }

    /// Grid-relative to plan coordinates.
    pub fn to_plan(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0] + self.origin[0], p[1] + self.origin[1]]
    }
}
