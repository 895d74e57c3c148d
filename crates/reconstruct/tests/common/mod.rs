//! A synthetic two-storey scan made here (until the simulator's scans are used): three rooms
//! a level, walls with door openings (lintels above 2.0 m), floors, ceilings, a table and a
//! cupboard, 2 cm Gaussian noise, a seeded RNG; and the reference plan it was sampled from.

#![allow(dead_code)]

use floorplan::{Feature, FeatureKind, FloorPlan, Level};
use pointcloud::Point;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

pub const FLOOR_TO_FLOOR: f64 = 3.0;
pub const CLEAR: f64 = 2.7;

/// A wall centre line from `a` to `b` with its door openings (along-wall intervals, metres).
pub type WallSpec = ([f64; 2], [f64; 2], Vec<(f64, f64)>);

/// The walls of one level.
pub fn layout() -> Vec<WallSpec> {
    vec![
        ([0.0, 0.0], [12.0, 0.0], vec![(2.0, 2.9)]),
        ([12.0, 0.0], [12.0, 8.0], vec![]),
        ([12.0, 8.0], [0.0, 8.0], vec![]),
        ([0.0, 8.0], [0.0, 0.0], vec![]),
        ([6.0, 0.0], [6.0, 8.0], vec![(3.0, 3.9)]),
        ([6.0, 4.0], [12.0, 4.0], vec![(2.0, 3.0)]),
    ]
}

/// Samples a level: `density` points per square metre, walls `thickness` thick (0 = one face).
pub fn scan_level(rng: &mut StdRng, z0: f64, density: f64, thickness: f64, out: &mut Vec<Point>) {
    let noise = Normal::new(0.0, 0.02).unwrap();
    let mut push = |rng: &mut StdRng, x: f64, y: f64, z: f64| {
        out.push(Point {
            x: x + noise.sample(rng),
            y: y + noise.sample(rng),
            z: z + noise.sample(rng),
            rgb: Some([200, 200, 200]),
        });
    };
    for (a, b, doors) in layout() {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        let (ux, uy) = (dx / len, dy / len);
        let n = (density * len * CLEAR) as usize;
        for _ in 0..n {
            let t = rng.random_range(0.0..len);
            let z = rng.random_range(0.0..CLEAR);
            // Door openings are empty up to 2.0 m; the lintel above them is scanned.
            if z < 2.0 && doors.iter().any(|d| t > d.0 && t < d.1) {
                continue;
            }
            let side = if thickness > 0.0 && rng.random_range(0.0..1.0) < 0.5 {
                0.5 * thickness
            } else {
                -0.5 * thickness
            };
            push(rng, a[0] + t * ux - side * uy, a[1] + t * uy + side * ux, z0 + z);
        }
    }
    // Floor and ceiling over the whole level.
    for z in [0.0, CLEAR] {
        for _ in 0..(density * 96.0) as usize {
            let (x, y) = (rng.random_range(0.0..12.0), rng.random_range(0.0..8.0));
            push(rng, x, y, z0 + z);
        }
    }
    // A table top at 0.75 m and a cupboard 1.9 m tall in front of the north wall.
    for _ in 0..(density * 1.2) as usize {
        let (x, y) = (rng.random_range(2.0..3.5), rng.random_range(5.0..5.8));
        push(rng, x, y, z0 + 0.75);
    }
    for _ in 0..(density * 2.0) as usize {
        let (x, z) = (rng.random_range(8.0..9.0), rng.random_range(0.0..1.9));
        push(rng, x, 7.4, z0 + z);
    }
}

pub fn scan(levels: usize, density: f64, thickness: f64, seed: u64) -> Vec<Point> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::new();
    for k in 0..levels {
        scan_level(&mut rng, k as f64 * FLOOR_TO_FLOOR, density, thickness, &mut out);
    }
    out
}

/// The reference plan: walls interrupted at doors, door lines across the openings.
pub fn reference(levels: usize) -> FloorPlan {
    let mut plan = FloorPlan::default();
    for k in 0..levels as i32 {
        plan.levels.push(Level {
            level: k,
            name: format!("L{k}"),
            elevation: k as f64 * FLOOR_TO_FLOOR,
            height: FLOOR_TO_FLOOR,
        });
        for (a, b, doors) in layout() {
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let at = |t: f64| [a[0] + t / len * (b[0] - a[0]), a[1] + t / len * (b[1] - a[1])];
            let mut cuts = vec![0.0];
            for d in &doors {
                cuts.extend([d.0, d.1]);
                plan.features.push(Feature {
                    id: None,
                    level: k,
                    kind: FeatureKind::Door {
                        line: vec![at(d.0), at(d.1)],
                    },
                });
            }
            cuts.push(len);
            for w in cuts.chunks(2) {
                plan.features.push(Feature {
                    id: None,
                    level: k,
                    kind: FeatureKind::Wall {
                        line: vec![at(w[0]), at(w[1])],
                        material: None,
                    },
                });
            }
        }
    }
    plan
}
