//! A building's interior as a scene to render stereo pairs of: on one level of a floor plan, every wall segment
//! is a vertical quad from the level's floor to its ceiling, and the floor and the ceiling cover the level's
//! outline (a camera outside sees the facade, not a ceiling over the street), each surface with its own seeded
//! noise texture. The same surfaces measure how far a reconstructed point lies from the truth.

use floorplan::validate::point_in_ring;
use floorplan::{FeatureKind, FloorPlan, Point2};

use crate::calib::Calibration;
use crate::cloud::Pose;
use crate::image::Image;
use crate::render::{render_pair, surface_texture};

/// Floor slab thickness: the ceiling is this far below the next floor (a level's height in the plan is floor to
/// floor). Without it the ceiling of one storey and the floor of the next are one surface, and a reconstruction
/// cannot tell them apart.
pub const SLAB: f64 = 0.3;

/// The surfaces of one level.
#[derive(Clone, Debug)]
pub struct Interior {
    /// Wall segments (x0, y0, x1, y1).
    walls: Vec<[f64; 4]>,
    /// The level's outlines; none: the floor and the ceiling are unbounded planes.
    outlines: Vec<Vec<Point2>>,
    floor: f64,
    ceiling: f64,
    seed: u64,
}

impl Interior {
    /// The walls of `level` of `plan` between its floor (the level's elevation) and its ceiling ([`SLAB`] below
    /// the next floor), the floor and the ceiling within the level's outline. `None` if the plan has no such level.
    pub fn new(plan: &FloorPlan, level: i32, seed: u64) -> Option<Interior> {
        let record = plan.level(level)?;
        let walls = plan
            .features_on(level)
            .filter_map(|f| match &f.kind {
                FeatureKind::Wall { line, .. } => Some(line),
                _ => None,
            })
            .flat_map(|line| line.windows(2).map(|w| [w[0][0], w[0][1], w[1][0], w[1][1]]))
            .filter(|s| (s[2] - s[0]).hypot(s[3] - s[1]) > 1e-9)
            .collect();
        let outlines = plan
            .features_on(level)
            .filter_map(|f| match &f.kind {
                FeatureKind::Outline { polygon } => Some(polygon.clone()),
                _ => None,
            })
            .collect();
        Some(Interior {
            walls,
            outlines,
            floor: record.elevation,
            ceiling: record.elevation + (record.height - SLAB).max(record.height / 2.0),
            seed,
        })
    }

    /// Number of wall segments.
    pub fn wall_count(&self) -> usize {
        self.walls.len()
    }

    /// Whether plan point (x, y) is inside the level (within an outline, or anywhere if it has none).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.outlines.is_empty() || self.outlines.iter().any(|o| point_in_ring([x, y], o))
    }

    /// The grey level of the first surface the ray meets.
    pub fn trace(&self, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
        let mut best: Option<(f64, f64)> = None;
        let mut offer = |t: f64, grey: &dyn Fn() -> f64| {
            if t > 1e-9 && best.is_none_or(|(b, _)| t < b) {
                best = Some((t, grey()));
            }
        };
        let horizontal = if d[2] < -1e-12 {
            Some(((self.floor - o[2]) / d[2], self.seed ^ 1))
        } else if d[2] > 1e-12 {
            Some(((self.ceiling - o[2]) / d[2], self.seed ^ 2))
        } else {
            None
        };
        if let Some((t, seed)) = horizontal {
            let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
            if self.contains(x, y) {
                offer(t, &|| surface_texture(x, y, seed));
            }
        }
        for (i, &[x0, y0, x1, y1]) in self.walls.iter().enumerate() {
            // o + t d = a + s (b - a) in the plan; 2 x 2 by Cramer's rule.
            let (ex, ey) = (x1 - x0, y1 - y0);
            let det = d[0] * (-ey) - d[1] * (-ex);
            if det.abs() < 1e-12 {
                continue;
            }
            let (rx, ry) = (x0 - o[0], y0 - o[1]);
            let t = (rx * (-ey) - ry * (-ex)) / det;
            let s = (d[0] * ry - d[1] * rx) / det;
            if !(0.0..=1.0).contains(&s) || t <= 1e-9 {
                continue;
            }
            let z = o[2] + t * d[2];
            if z < self.floor || z > self.ceiling {
                continue;
            }
            let along = s * ex.hypot(ey);
            offer(t, &|| surface_texture(along, z, self.seed ^ ((i as u64 + 3) << 8)));
        }
        best.map(|(_, g)| g)
    }

    /// Distance (metres) from `p` to the nearest wall, the floor or the ceiling.
    pub fn distance_to_surface(&self, p: [f64; 3]) -> f64 {
        let mut best = (p[2] - self.floor).abs().min((p[2] - self.ceiling).abs());
        for &[x0, y0, x1, y1] in &self.walls {
            let (ex, ey) = (x1 - x0, y1 - y0);
            let s = (((p[0] - x0) * ex + (p[1] - y0) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
            let horizontal = (p[0] - x0 - s * ex).hypot(p[1] - y0 - s * ey);
            let vertical = (self.floor - p[2]).max(p[2] - self.ceiling).max(0.0);
            best = best.min(horizontal.hypot(vertical));
        }
        best
    }

    /// The rectified pair seen by a camera with `calib` at `pose` (see [`render_pair`]).
    pub fn render_pair(&self, calib: &Calibration, pose: &Pose, noise: f64, noise_seed: u64) -> (Image, Image) {
        render_pair(&|o, d| self.trace(o, d), calib, pose, noise, noise_seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use floorplan::{Feature, Level};

    fn square_room() -> FloorPlan {
        FloorPlan {
            name: "room".into(),
            georef: None,
            levels: vec![Level {
                level: 0,
                name: "G".into(),
                elevation: 0.0,
                height: 3.0,
            }],
            features: vec![Feature {
                id: None,
                level: 0,
                kind: FeatureKind::Wall {
                    line: vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [0.0, 0.0]],
                    material: None,
                },
            }],
        }
    }

    #[test]
    fn rays_stop_at_the_nearest_surface() {
        let room = Interior::new(&square_room(), 0, 1).unwrap();
        assert_eq!(room.wall_count(), 4);
        assert!(Interior::new(&square_room(), 2, 1).is_none());
        assert!(room.trace([1.0, 2.0, 1.5], [1.0, 0.0, 0.0]).is_some());
        // 1 m short of the wall x = 4, 0.5 m above the floor
        assert!((room.distance_to_surface([3.0, 2.0, 0.5]) - 0.5).abs() < 1e-12);
        assert!((room.distance_to_surface([3.9, 2.0, 1.5]) - 0.1).abs() < 1e-12);
    }
}
