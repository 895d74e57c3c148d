//! Fusing the clouds of many pairs into one: points are averaged per voxel (position and colour), so overlapping
//! views add precision instead of duplicates, and voxels seen too rarely or standing alone are dropped as outliers
//! (a mismatch lands somewhere once; a surface is hit again and again, by neighbouring pixels and other pairs).

use std::collections::HashMap;

use crate::cloud::ColouredPoint;

/// Settings of the fusion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FuseParams {
    /// Edge of a voxel, metres.
    pub voxel: f64,
    /// A voxel needs at least this many points.
    pub min_points: u32,
    /// A voxel needs at least this many of its 26 neighbours occupied.
    pub min_neighbours: u32,
}

impl Default for FuseParams {
    fn default() -> Self {
        FuseParams {
            voxel: 0.02,
            min_points: 3,
            min_neighbours: 3,
        }
    }
}

#[derive(Clone, Copy, Default)]
struct Voxel {
    sum: [f64; 3],
    colour: [u64; 3],
    count: u32,
}

/// Accumulates points of any number of pairs; `finish` gives the fused cloud.
#[derive(Default)]
pub struct Fusion {
    params: FuseParams,
    voxels: HashMap<[i64; 3], Voxel>,
    points_in: u64,
}

impl Fusion {
    pub fn new(params: FuseParams) -> Fusion {
        Fusion {
            params,
            voxels: HashMap::new(),
            points_in: 0,
        }
    }

    /// Points added so far.
    pub fn points_in(&self) -> u64 {
        self.points_in
    }

    pub fn add(&mut self, points: &[ColouredPoint]) {
        let v = self.params.voxel;
        for p in points {
            if !p.position.iter().all(|c| c.is_finite()) {
                continue;
            }
            let key = p.position.map(|c| (c / v).floor() as i64);
            let cell = self.voxels.entry(key).or_default();
            for i in 0..3 {
                cell.sum[i] += p.position[i];
                cell.colour[i] += p.colour[i] as u64;
            }
            cell.count += 1;
            self.points_in += 1;
        }
    }

    /// One point per voxel that passes the outlier tests, in voxel order.
    pub fn finish(self) -> Vec<ColouredPoint> {
        let p = self.params;
        let dense: HashMap<[i64; 3], Voxel> = self
            .voxels
            .into_iter()
            .filter(|(_, v)| v.count >= p.min_points)
            .collect();
        let mut kept: Vec<([i64; 3], ColouredPoint)> = dense
            .iter()
            .filter(|(key, _)| {
                let mut neighbours = 0;
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            if (dx, dy, dz) != (0, 0, 0) && dense.contains_key(&[key[0] + dx, key[1] + dy, key[2] + dz])
                            {
                                neighbours += 1;
                            }
                        }
                    }
                }
                neighbours >= p.min_neighbours
            })
            .map(|(key, v)| {
                let n = v.count as f64;
                let point = ColouredPoint {
                    position: v.sum.map(|s| s / n),
                    colour: v.colour.map(|c| (c as f64 / n).round() as u8),
                };
                (*key, point)
            })
            .collect();
        kept.sort_by_key(|(key, _)| *key);
        kept.into_iter().map(|(_, p)| p).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averages_a_plane_and_drops_a_stray_point() {
        let mut fusion = Fusion::new(FuseParams {
            voxel: 0.1,
            min_points: 2,
            min_neighbours: 3,
        });
        let mut points = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                for k in 0..2 {
                    let z = 1.05 + if k == 0 { 0.01 } else { -0.01 };
                    points.push(ColouredPoint {
                        position: [i as f64 * 0.025, j as f64 * 0.025, z],
                        colour: [100, 0, 200],
                    });
                }
            }
        }
        points.push(ColouredPoint {
            position: [5.0, 5.0, 5.0],
            colour: [1, 1, 1],
        });
        points.push(ColouredPoint {
            position: [5.01, 5.0, 5.0],
            colour: [1, 1, 1],
        });
        fusion.add(&points);
        assert_eq!(fusion.points_in(), 3202);
        let out = fusion.finish();
        assert_eq!(out.len(), 100);
        assert!(
            out.iter()
                .all(|p| (p.position[2] - 1.05).abs() < 1e-9 && p.colour == [100, 0, 200])
        );
    }
}
