//! The grid of hexagonal prisms: hexagons of circumradius `radius` in the horizontal plane, times
//! layers of height `layer_height` in z.
//!
//! The prior pipeline, the prior file and the viewer's hexagon layer rely on this geometry
//! (docs/formats.md), so it is only ever extended:
//! - hexagons are pointy-top; axial coordinates (q, r); side face k (0..6) has its outward normal at
//!   angle k * 60 degrees counter-clockwise from +x, so the neighbour across side k lies at distance
//!   sqrt(3) * radius in that direction;
//! - face 6 is the top, face 7 the bottom;
//! - layer k spans z in [z_origin + k * layer_height, z_origin + (k + 1) * layer_height).
//!
//! Axial coordinates: the centre of hexagon (q, r) is at
//! `x = sqrt(3) * radius * (q + r / 2)`, `y = 1.5 * radius * r`.
//!
//! Tie rules (documented in docs/footslam.md): a point exactly on a side belongs to the hexagon that
//! cube rounding picks (deterministic, half away from zero); a segment that leaves a prism through
//! an edge or a vertex, where several faces are reached at the same `t` (within 1e-9 m), leaves
//! through the face whose outward normal is best aligned with the segment, then the lowest face
//! index; the remaining faces are crossed from the next prism at the same `t`.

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

    /// The same physical face seen from the prism on the other side.
    pub fn opposite(self) -> Face {
        match self.0 {
            6 => Face::BOTTOM,
            7 => Face::TOP,
            k => Face((k + 3) % 6),
        }
    }

    /// Index 0..8, for arrays of per-face counters.
    pub fn index(self) -> usize {
        self.0 as usize
    }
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

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// Outward unit normals of the six sides, at k * 60 degrees.
const SIDE_NORMALS: [[f64; 2]; 6] = [
    [1.0, 0.0],
    [0.5, SQRT3 / 2.0],
    [-0.5, SQRT3 / 2.0],
    [-1.0, 0.0],
    [-0.5, -SQRT3 / 2.0],
    [0.5, -SQRT3 / 2.0],
];

/// Axial offsets (dq, dr) of the neighbour across each side.
const SIDE_OFFSETS: [(i32, i32); 6] = [(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)];

/// Two exits closer than this (metres along the segment) are the same event: an edge or a vertex.
const TIE_METRES: f64 = 1e-9;

impl HexGrid {
    pub fn new(radius: f64, layer_height: f64, z_origin: f64) -> HexGrid {
        HexGrid {
            radius,
            layer_height,
            z_origin,
        }
    }

    /// Layer index holding height `z`.
    pub fn layer_of(&self, z: f64) -> i32 {
        floor_to_int((z - self.z_origin) / self.layer_height)
    }

    /// The hexagon (q, r) holding the horizontal point (x, y), by cube rounding.
    pub fn hexagon_of(&self, x: f64, y: f64) -> (i32, i32) {
        let fq = (SQRT3 / 3.0 * x - y / 3.0) / self.radius;
        let fr = (2.0 / 3.0 * y) / self.radius;
        let fs = -fq - fr;
        let (mut q, mut r, s) = (round_half_away(fq), round_half_away(fr), round_half_away(fs));
        let (dq, dr, ds) = ((q - fq).abs(), (r - fr).abs(), (s - fs).abs());
        // The coordinate that rounded furthest is the one to recompute from the other two.
        if dq > dr && dq > ds {
            q = -r - s;
        } else if dr > ds {
            r = -q - s;
        }
        (q as i32, r as i32)
    }

    /// The prism holding the point (x, y, z).
    pub fn prism_of(&self, p: [f64; 3]) -> PrismId {
        let (q, r) = self.hexagon_of(p[0], p[1]);
        PrismId {
            q,
            r,
            layer: self.layer_of(p[2]),
        }
    }

    /// Horizontal centre of the hexagon of `id`.
    pub fn centre_xy(&self, id: PrismId) -> [f64; 2] {
        let (q, r) = (id.q as f64, id.r as f64);
        [SQRT3 * self.radius * (q + r / 2.0), 1.5 * self.radius * r]
    }

    /// Centre of the prism `id` (middle of its layer).
    pub fn centre(&self, id: PrismId) -> [f64; 3] {
        let [x, y] = self.centre_xy(id);
        [x, y, self.z_origin + (id.layer as f64 + 0.5) * self.layer_height]
    }

    /// The prism across `face` of `id`.
    pub fn neighbour(&self, id: PrismId, face: Face) -> PrismId {
        match face.0 {
            6 => PrismId {
                layer: id.layer + 1,
                ..id
            },
            7 => PrismId {
                layer: id.layer - 1,
                ..id
            },
            k => {
                let (dq, dr) = SIDE_OFFSETS[k as usize];
                PrismId {
                    q: id.q + dq,
                    r: id.r + dr,
                    layer: id.layer,
                }
            }
        }
    }

    /// True when `p` lies in the closed prism `id` (boundary included, within `tolerance` metres).
    pub fn contains_closed(&self, id: PrismId, p: [f64; 3], tolerance: f64) -> bool {
        let [cx, cy] = self.centre_xy(id);
        let apothem = SQRT3 / 2.0 * self.radius;
        let inside_sides = SIDE_NORMALS
            .iter()
            .all(|n| (p[0] - cx) * n[0] + (p[1] - cy) * n[1] <= apothem + tolerance);
        let bottom = self.z_origin + id.layer as f64 * self.layer_height;
        inside_sides && p[2] >= bottom - tolerance && p[2] <= bottom + self.layer_height + tolerance
    }

    /// The ordered faces crossed by the segment from `a` to `b`, starting in `prism_of(a)`.
    pub fn traverse(&self, a: [f64; 3], b: [f64; 3]) -> Vec<Crossing> {
        let mut out = Vec::new();
        self.traverse_from(self.prism_of(a), a, b, &mut out);
        out
    }

    /// Like [`HexGrid::traverse`], starting in the given prism (which should hold `a`), appending
    /// to `out`; returns the prism the segment ends in. Allocation-free when `out` has capacity.
    pub fn traverse_from(&self, start: PrismId, a: [f64; 3], b: [f64; 3], out: &mut Vec<Crossing>) -> PrismId {
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let length = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if length == 0.0 {
            return start;
        }
        let ray = Ray::new(a, d, length);
        // Enough for any straight segment; only a bug could need more, and it must not hang.
        let max_crossings = 2 * self.expected_crossings(d) + 8;
        let mut current = start;
        let mut t = 0.0;
        // The segment ends in the prism it does not leave before t = 1 (no test of which prism
        // holds `b` first: that costs a cube rounding, more than the one exit too many).
        for _ in 0..max_crossings {
            let Some((t_exit, face)) = self.first_exit(current, &ray) else {
                break;
            };
            if t_exit > 1.0 {
                break;
            }
            // Rounding may put an exit a hair before the last one; time never runs backwards.
            t = t_exit.max(t);
            let to = self.neighbour(current, face);
            out.push(Crossing {
                from: current,
                face,
                to,
                t,
            });
            current = to;
        }
        current
    }

    /// Upper estimate of the faces a segment with displacement `d` crosses.
    fn expected_crossings(&self, d: [f64; 3]) -> usize {
        let horizontal = (d[0].abs() + d[1].abs()) / (SQRT3 * self.radius / 2.0);
        let vertical = d[2].abs() / self.layer_height;
        // Truncated, plus one more than needed (a bound: no rounding call).
        (horizontal + vertical) as usize + 3
    }

    /// The face through which `ray` leaves prism `id`, and its `t`, with the tie rule.
    fn first_exit(&self, id: PrismId, ray: &Ray) -> Option<(f64, Face)> {
        let Ray {
            a, d, length, tie_t, ..
        } = *ray;
        let [cx, cy] = self.centre_xy(id);
        let apothem = SQRT3 / 2.0 * self.radius;
        let (ax, ay) = (a[0] - cx, a[1] - cy);
        // (t, alignment with the outward normal, face)
        let mut best: Option<(f64, f64, u8)> = None;
        let mut consider = |t: f64, alignment: f64, face: u8| {
            best = match best {
                None => Some((t, alignment, face)),
                Some((bt, ba, bf)) => {
                    let tied = (t - bt).abs() <= tie_t;
                    if (tied && alignment > ba) || (!tied && t < bt) {
                        Some((t, alignment, face))
                    } else {
                        Some((bt, ba, bf))
                    }
                }
            };
        };
        for (k, (n, &dn)) in SIDE_NORMALS.iter().zip(&ray.along_normals).enumerate() {
            if dn > 0.0 {
                let t = (apothem - (ax * n[0] + ay * n[1])) / dn;
                consider(t, dn / length, k as u8);
            }
        }
        let bottom = self.z_origin + id.layer as f64 * self.layer_height;
        if d[2] > 0.0 {
            consider((bottom + self.layer_height - a[2]) / d[2], d[2] / length, Face::TOP.0);
        } else if d[2] < 0.0 {
            consider((bottom - a[2]) / d[2], -d[2] / length, Face::BOTTOM.0);
        }
        best.map(|(t, _, face)| (t, Face(face)))
    }
}

/// A segment `a + t * d`, t in [0, 1], with what every prism it crosses asks of it.
struct Ray {
    a: [f64; 3],
    d: [f64; 3],
    length: f64,
    /// [`TIE_METRES`] as a fraction of the segment.
    tie_t: f64,
    /// `d` along the outward normal of each side: the same in every prism.
    along_normals: [f64; 6],
}

impl Ray {
    fn new(a: [f64; 3], d: [f64; 3], length: f64) -> Ray {
        Ray {
            a,
            d,
            length,
            tie_t: TIE_METRES / length,
            along_normals: SIDE_NORMALS.map(|n| d[0] * n[0] + d[1] * n[1]),
        }
    }
}

/// `x.round()` (half away from zero) without the library call that the baseline x86-64 target
/// makes of it; exact, since `x - trunc(x)` is.
fn round_half_away(x: f64) -> f64 {
    // From 2^52 on every float is whole (and NaN stays NaN).
    if x.is_nan() || x.abs() >= 4_503_599_627_370_496.0 {
        return x;
    }
    let whole = (x as i64 as f64).copysign(x);
    let rest = x - whole;
    // Selections, not jumps: the fractions are as good as random. The result has the sign of
    // `x`, zero included.
    (whole + f64::from(u8::from(rest >= 0.5)) - f64::from(u8::from(rest <= -0.5))).copysign(x)
}

/// `x.floor() as i32`, without the library call (see [`round_half_away`]).
fn floor_to_int(x: f64) -> i32 {
    let whole = x as i64;
    whole
        .saturating_sub(i64::from((whole as f64) > x))
        .clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

#[cfg(test)]
mod tests;
