//! Synthetic indoor scans of the office building: what a hand-held scanner walked through the
//! corridors and some of the rooms would deliver, to test the reconstruction and the scan prior on.
//!
//! The building becomes a list of surfaces (wall pieces, floors, ceilings, stair treads and
//! risers, furniture boxes); each surface gets its share of the target point count by area and
//! is sampled lazily, so the iterator holds only the surface list, never the cloud. What the
//! scan leaves out, on purpose:
//! - glass walls (the paper's main reconstruction failure);
//! - rooms not scanned (closed rooms and a random share of the offices), except the faces of
//!   their walls seen from a scanned space;
//! - wall behind cupboards (occlusion) and floor under furniture;
//! - door openings from the floor to the door height (the lintel above is scanned).
//!
//! Noise: isotropic Gaussian, `noise_m` (1-3 cm).

use crate::building::{FLIGHT_FOOT, FLIGHT_HEAD};
use crate::route::inside;
use floorplan::{FeatureKind, FloorPlan, Point2};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

/// One scanned point: metres in the building frame, colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanPoint {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub r: u8,
    pub g: u8,
    pub b: u8,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ScanConfig {
    /// Target number of points (delivered exactly).
    pub points: u64,
    pub seed: u64,
    /// Standard deviation of the range noise, metres.
    pub noise_m: f64,
    /// Share of the open offices that are scanned (corridors, lobby and stairwells always are).
    pub room_coverage: f64,
    /// Desks and cupboards in scanned offices.
    pub clutter: bool,
}

impl Default for ScanConfig {
    fn default() -> Self {
        ScanConfig {
            points: 2_000_000,
            seed: 1,
            noise_m: 0.015,
            room_coverage: 0.7,
            clutter: true,
        }
    }
}

/// Floor slab thickness: the ceiling is this far below the next floor.
const SLAB: f64 = 0.3;
/// Doors are open from the floor to this height.
pub const DOOR_HEIGHT: f64 = 2.05;
/// Walls are cut into pieces this long to decide, piece by piece, which side was scanned.
const PIECE: f64 = 0.25;
/// Risers per flight.
const STEPS: usize = 10;

const WALL: [u8; 3] = [225, 215, 195];
const FLOOR: [u8; 3] = [150, 150, 145];
const CEILING: [u8; 3] = [245, 245, 245];
const STAIR: [u8; 3] = [170, 160, 150];
const WOOD: [u8; 3] = [140, 100, 60];
const CUPBOARD: [u8; 3] = [200, 200, 210];

/// A surface to sample: a vertical rectangle over a segment, or a horizontal polygon with holes.
#[derive(Clone, Debug)]
enum Surface {
    Vertical {
        a: Point2,
        b: Point2,
        z0: f64,
        z1: f64,
        color: [u8; 3],
    },
    Horizontal {
        ring: Vec<Point2>,
        holes: Vec<Vec<Point2>>,
        z: f64,
        color: [u8; 3],
    },
}

impl Surface {
    fn area(&self) -> f64 {
        match self {
            Surface::Vertical { a, b, z0, z1, .. } => (b[0] - a[0]).hypot(b[1] - a[1]) * (z1 - z0).max(0.0),
            Surface::Horizontal { ring, holes, .. } => {
                (ring_area(ring) - holes.iter().map(|h| ring_area(h)).sum::<f64>()).max(0.0)
            }
        }
    }

    /// One point uniformly on the surface (holes by rejection; they are small).
    fn sample(&self, rng: &mut StdRng) -> ([f64; 3], [u8; 3]) {
        match self {
            Surface::Vertical { a, b, z0, z1, color } => {
                let (u, v): (f64, f64) = (rng.random(), rng.random());
                (
                    [a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), z0 + v * (z1 - z0)],
                    *color,
                )
            }
            Surface::Horizontal { ring, holes, z, color } => {
                let (lo, hi) = bbox(ring);
                for _ in 0..1000 {
                    let p = [rng.random_range(lo[0]..=hi[0]), rng.random_range(lo[1]..=hi[1])];
                    if inside(ring, p) && !holes.iter().any(|h| inside(h, p)) {
                        return ([p[0], p[1], *z], *color);
                    }
                }
                // A surface that is nearly all hole: its centre, rather than looping forever.
                ([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), *z], *color)
            }
        }
    }
}

fn ring_area(ring: &[Point2]) -> f64 {
    0.5 * ring
        .windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum::<f64>()
        .abs()
}

fn bbox(ring: &[Point2]) -> (Point2, Point2) {
    let lo = ring.iter().fold([f64::MAX; 2], |m, p| [m[0].min(p[0]), m[1].min(p[1])]);
    let hi = ring.iter().fold([f64::MIN; 2], |m, p| [m[0].max(p[0]), m[1].max(p[1])]);
    (lo, hi)
}

fn rect(lo: Point2, hi: Point2) -> Vec<Point2> {
    vec![lo, [hi[0], lo[1]], hi, [lo[0], hi[1]], lo]
}

/// A scan of a plan: its surfaces and how many points each gets.
pub struct Scan {
    surfaces: Vec<Surface>,
    counts: Vec<u64>,
    config: ScanConfig,
    /// Ids of the rooms that were scanned, for the reconstruction's reference.
    pub scanned_rooms: Vec<String>,
}

mod surfaces;

impl Scan {
    /// Lay out the surfaces of `plan` and share `config.points` among them by area.
    pub fn new(plan: &FloorPlan, config: ScanConfig) -> Scan {
        let mut rng = StdRng::seed_from_u64(config.seed);
        let (surfaces, scanned_rooms) = surfaces::of_plan(plan, &config, &mut rng);
        let counts = share(&surfaces, config.points);
        Scan {
            surfaces,
            counts,
            config,
            scanned_rooms,
        }
    }

    /// Number of points the iterator yields.
    pub fn len(&self) -> u64 {
        self.counts.iter().sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sampled area, square metres.
    pub fn area(&self) -> f64 {
        self.surfaces.iter().map(Surface::area).sum()
    }

    /// The points, surface by surface, generated as they are read.
    pub fn points(&self) -> impl Iterator<Item = ScanPoint> + '_ {
        let mut rng = StdRng::seed_from_u64(self.config.seed ^ 0x5CA7_0000);
        let noise = self.config.noise_m;
        self.surfaces.iter().zip(&self.counts).flat_map(move |(s, &n)| {
            let mut rng = StdRng::seed_from_u64(rng.random());
            (0..n).map(move |_| {
                let (p, c) = s.sample(&mut rng);
                let mut jitter = || noise * rng.sample::<f64, _>(StandardNormal);
                let (x, y, z) = (p[0] + jitter(), p[1] + jitter(), p[2] + jitter());
                let shade = rng.random_range(-12i16..=12);
                let ch = |v: u8| (v as i16 + shade).clamp(0, 255) as u8;
                ScanPoint {
                    x,
                    y,
                    z,
                    r: ch(c[0]),
                    g: ch(c[1]),
                    b: ch(c[2]),
                }
            })
        })
    }

    /// All the points in memory as point-cloud points, colour kept (for a
    /// `pointcloud::VecSource`); `points()` streams them instead.
    pub fn cloud(&self) -> Vec<pointcloud::Point> {
        self.points().map(pointcloud::Point::from).collect()
    }
}

impl From<ScanPoint> for pointcloud::Point {
    fn from(p: ScanPoint) -> Self {
        pointcloud::Point {
            x: p.x,
            y: p.y,
            z: p.z,
            rgb: Some([p.r, p.g, p.b]),
        }
    }
}

/// Points per surface proportional to area, summing exactly to `total` (largest remainders).
fn share(surfaces: &[Surface], total: u64) -> Vec<u64> {
    let areas: Vec<f64> = surfaces.iter().map(Surface::area).collect();
    let sum: f64 = areas.iter().sum();
    if sum <= 0.0 {
        return vec![0; surfaces.len()];
    }
    let exact: Vec<f64> = areas.iter().map(|a| a / sum * total as f64).collect();
    let mut counts: Vec<u64> = exact.iter().map(|e| e.floor() as u64).collect();
    let mut rest = total - counts.iter().sum::<u64>();
    let mut order: Vec<usize> = (0..surfaces.len()).collect();
    order.sort_by(|&i, &j| (exact[j] - exact[j].floor()).total_cmp(&(exact[i] - exact[i].floor())));
    for i in order {
        if rest == 0 {
            break;
        }
        counts[i] += 1;
        rest -= 1;
    }
    counts
}

/// The header of a binary little-endian PLY file of `n` points (x y z float, red green blue uchar).
pub fn ply_header(n: u64) -> String {
    format!(
        "ply\nformat binary_little_endian 1.0\ncomment Lantern synthetic scan\nelement vertex {n}\n\
         property float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
}

impl ScanPoint {
    /// The point as one PLY vertex record (15 bytes).
    pub fn ply_record(&self) -> [u8; 15] {
        let mut out = [0u8; 15];
        out[0..4].copy_from_slice(&(self.x as f32).to_le_bytes());
        out[4..8].copy_from_slice(&(self.y as f32).to_le_bytes());
        out[8..12].copy_from_slice(&(self.z as f32).to_le_bytes());
        out[12..15].copy_from_slice(&[self.r, self.g, self.b]);
        out
    }
}

#[cfg(test)]
mod tests;
