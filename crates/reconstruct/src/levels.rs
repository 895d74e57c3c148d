//! Levels from the height histogram of near-horizontal surfaces. A floor or a ceiling covers a
//! whole storey's area at one height, a wall only its own thin line at every height; so for each
//! 5 cm height bin we count the plan cells (0.5 m) that hold points there, and the bins whose
//! coverage is at least twice the walls' background just below and above them are the horizontal surfaces. Walking them
//! upwards, a floor is followed (at least a storey's clear height above it) by its ceiling, and
//! the next surface above a ceiling is the next floor.

use pointcloud::{Bounds3, Point};

/// Plan cell for the coverage count, metres.
const COVER_CELL: f64 = 0.5;

/// Floor and ceiling elevation of one storey, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelSpan {
    pub floor: f64,
    pub ceiling: f64,
    /// False when no ceiling was found and `ceiling` was taken from the cloud's top.
    pub ceiling_found: bool,
}

/// A horizontal surface: its height and how many plan cells it covers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    pub z: f64,
    pub coverage: usize,
}

/// Per height bin: which plan cells hold points (a bitset), and a z sum for the mean height.
pub struct HeightHistogram {
    z0: f64,
    bin: f64,
    nbins: usize,
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    words: usize,
    occupied: Vec<u64>,
    count: Vec<u64>,
    zsum: Vec<f64>,
    top: f64,
}

impl HeightHistogram {
    pub fn new(b: &Bounds3, bin: f64) -> Self {
        let nbins = (((b.max[2] - b.min[2]) / bin).floor() as usize + 1).min(20_000);
        // Coarsen the plan cell for very large clouds so the bitsets stay under ~64 MB.
        let mut cell = COVER_CELL;
        while (b.size()[0] / cell + 1.0) * (b.size()[1] / cell + 1.0) * nbins as f64 > 5e8 {
            cell *= 2.0;
        }
        let nx = (b.size()[0] / cell).floor() as usize + 1;
        let ny = (b.size()[1] / cell).floor() as usize + 1;
        let words = (nx * ny).div_ceil(64);
        HeightHistogram {
            z0: b.min[2],
            bin,
            nbins,
            origin: [b.min[0], b.min[1]],
            cell,
            nx,
            ny,
            words,
            occupied: vec![0; words * nbins],
            count: vec![0; nbins],
            zsum: vec![0.0; nbins],
            top: b.max[2],
        }
    }

    pub fn add(&mut self, p: &Point) {
        let k = (((p.z - self.z0) / self.bin).floor().max(0.0) as usize).min(self.nbins - 1);
        let i = (((p.x - self.origin[0]) / self.cell).floor().max(0.0) as usize).min(self.nx - 1);
        let j = (((p.y - self.origin[1]) / self.cell).floor().max(0.0) as usize).min(self.ny - 1);
        let c = j * self.nx + i;
        self.occupied[k * self.words + c / 64] |= 1 << (c % 64);
        self.count[k] += 1;
        self.zsum[k] += p.z;
    }

    fn coverage(&self, k: usize) -> usize {
        self.occupied[k * self.words..(k + 1) * self.words]
            .iter()
            .map(|w| w.count_ones() as usize)
            .sum()
    }

    /// Horizontal surfaces: runs of bins whose coverage is at least twice the local background
    /// (the larger of the median coverages 0.3-0.5 m below and above: walls, at any height) and
    /// at least `min_share` of the largest coverage.
    pub fn surfaces(&self, min_share: f64) -> Vec<Surface> {
        let cover: Vec<usize> = (0..self.nbins).map(|k| self.coverage(k)).collect();
        let Some(&max) = cover.iter().max() else {
            return Vec::new();
        };
        let (near, far) = ((0.3 / self.bin).round() as usize, (0.5 / self.bin).round() as usize);
        let median = |lo: usize, hi: usize| {
            let mut v: Vec<usize> = cover[lo.min(self.nbins)..hi.min(self.nbins)].to_vec();
            v.sort_unstable();
            v.get(v.len() / 2).copied().unwrap_or(0)
        };
        let is_peak = |k: usize| {
            let below = if k >= near {
                median(k.saturating_sub(far), k + 1 - near)
            } else {
                0
            };
            let above = median(k + near, k + far + 1);
            let c = cover[k] as f64;
            c >= 2.0 * below.max(above) as f64 && c >= min_share * max as f64 && c >= 4.0
        };
        let peaks: Vec<bool> = (0..self.nbins).map(is_peak).collect();
        let mut out = Vec::new();
        let mut k = 0;
        while k < self.nbins {
            if !peaks[k] {
                k += 1;
                continue;
            }
            // One surface spans a run of bins (noise spreads it over a few centimetres).
            let (mut n, mut zs, mut best) = (0u64, 0.0, 0usize);
            while k < self.nbins && peaks[k] {
                n += self.count[k];
                zs += self.zsum[k];
                best = best.max(cover[k]);
                k += 1;
            }
            out.push(Surface {
                z: zs / n.max(1) as f64,
                coverage: best,
            });
        }
        out
    }

    /// Top of the cloud, metres.
    pub fn top(&self) -> f64 {
        self.top
    }
}

/// Pairs surfaces into storeys, bottom to top. `min_height` and `max_height` bound a storey's
/// clear height (floor to ceiling); surfaces in between (tables, landings) are passed over.
pub fn find_levels(surfaces: &[Surface], top: f64, min_height: f64, max_height: f64) -> Vec<LevelSpan> {
    let mut levels = Vec::new();
    let mut i = 0;
    while i < surfaces.len() {
        let floor = surfaces[i].z;
        let ceiling = (i + 1..surfaces.len()).find(|&j| {
            let h = surfaces[j].z - floor;
            h >= min_height && h <= max_height
        });
        match ceiling {
            Some(j) => {
                levels.push(LevelSpan {
                    floor,
                    ceiling: surfaces[j].z,
                    ceiling_found: true,
                });
                i = j + 1;
            }
            None => {
                // A floor without a ceiling: an open top, or the last storey scanned only low.
                if top - floor >= 0.5 * min_height {
                    levels.push(LevelSpan {
                        floor,
                        ceiling: top.min(floor + max_height),
                        ceiling_found: false,
                    });
                }
                break;
            }
        }
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(z: f64) -> Surface {
        Surface { z, coverage: 100 }
    }

    #[test]
    fn floors_and_ceilings_pair_up_and_tables_are_passed_over() {
        let surf = [s(0.0), s(0.75), s(2.7), s(3.0), s(5.7), s(6.0)];
        let levels = find_levels(&surf, 6.5, 2.0, 6.0);
        let spans: Vec<(f64, f64, bool)> = levels.iter().map(|l| (l.floor, l.ceiling, l.ceiling_found)).collect();
        assert_eq!(
            spans,
            vec![(0.0, 2.7, true), (3.0, 5.7, true)],
            "6.0 is a floor with 0.5 m above it: no storey"
        );
    }

    #[test]
    fn a_floor_without_ceiling_takes_the_top_of_the_cloud() {
        let levels = find_levels(&[s(1.0)], 3.6, 2.0, 6.0);
        assert_eq!(
            levels,
            vec![LevelSpan {
                floor: 1.0,
                ceiling: 3.6,
                ceiling_found: false
            }]
        );
        assert!(find_levels(&[], 3.0, 2.0, 6.0).is_empty());
    }
}
