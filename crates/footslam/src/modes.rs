//! The modes of a particle cloud: where the weight gathers in separate places (two corridors, two
//! rooms, two floors), so that the estimate can report one of them instead of the weighted mean
//! of all, which for two modes lies between them, often in a wall.
//!
//! A mode is a connected set of occupied cells of a grid laid over the cloud: square cells of
//! half a metre (a hexagon's size) in plan, bands of 1.5 m in height (half a floor), neighbours
//! across sides, corners and one band up or down. A cell is occupied when it holds at least a
//! fifth of an average particle's weight: a trail of nearly weightless particles does not join two
//! modes. Linear in the number of particles: one pass to fill the cells, one flood over the
//! occupied cells; the grid grows coarser for a cloud too wide for [`MAX_CELLS`].

use crate::particle::Particle;

/// Side of a cell in plan, metres (for a cloud narrow enough; see [`MAX_CELLS`]).
const CELL: f64 = 0.5;
/// Height of a band, metres: particles half a floor apart are in different modes.
const BAND: f64 = 1.5;
/// The grid never has more cells than this (memory and time per search are bounded).
const MAX_CELLS: usize = 1 << 16;
/// A cell holding less than this share of an average particle's weight is empty.
const OCCUPIED: f64 = 0.2;
/// A mode holding less than this share of the weight is not counted in [`Modes::count`].
pub const COUNTED_SHARE: f64 = 0.05;

/// What [`find`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Modes {
    /// Modes holding at least [`COUNTED_SHARE`] of the weight (at least 1).
    pub count: u32,
    /// The heaviest mode's share of the weight.
    pub weight: f64,
    /// The heaviest mode's weighted mean position.
    pub centre: [f64; 3],
    grid: Grid,
    heaviest: u32,
}

/// The grid laid over one cloud.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Grid {
    origin: [f64; 3],
    cell: f64,
    size: [usize; 3],
}

impl Grid {
    fn over(particles: &[Particle]) -> Grid {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in particles {
            for ((lo, hi), v) in lo.iter_mut().zip(hi.iter_mut()).zip(p.pos) {
                *lo = lo.min(v);
                *hi = hi.max(v);
            }
        }
        let bands = ((hi[2] - lo[2]) / BAND) as usize + 1;
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        // The plan cell grows until the grid fits (a cloud hundreds of metres wide after a long gap).
        let fit = (w * h * bands as f64 / MAX_CELLS as f64).sqrt();
        let mut cell = CELL.max(fit);
        let size = |cell: f64| [(w / cell) as usize + 1, (h / cell) as usize + 1, bands];
        while size(cell).iter().product::<usize>() > MAX_CELLS {
            cell *= 1.25;
        }
        let size = size(cell);
        Grid { origin: lo, cell, size }
    }

    fn index(&self, pos: [f64; 3]) -> usize {
        let i = (((pos[0] - self.origin[0]) / self.cell) as usize).min(self.size[0] - 1);
        let j = (((pos[1] - self.origin[1]) / self.cell) as usize).min(self.size[1] - 1);
        let k = (((pos[2] - self.origin[2]) / BAND) as usize).min(self.size[2] - 1);
        (k * self.size[1] + j) * self.size[0] + i
    }

    /// The cells around `index` (sides, corners, a band up and down), in the grid.
    fn neighbours(&self, index: usize, out: &mut Vec<usize>) {
        out.clear();
        let [nx, ny, nz] = self.size;
        let (i, j, k) = (index % nx, (index / nx) % ny, index / (nx * ny));
        for dk in -1i64..=1 {
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let (a, b, c) = (i as i64 + di, j as i64 + dj, k as i64 + dk);
                    if (di, dj, dk) != (0, 0, 0)
                        && (0..nx as i64).contains(&a)
                        && (0..ny as i64).contains(&b)
                        && (0..nz as i64).contains(&c)
                    {
                        out.push(((c as usize * ny) + b as usize) * nx + a as usize);
                    }
                }
            }
        }
    }
}

/// Reusable buffers of the mode search: the component of every cell of the last search.
#[derive(Clone, Default)]
pub struct ModeFinder {
    component: Vec<u32>,
    queue: Vec<usize>,
    around: Vec<usize>,
}

/// No component (an empty cell).
const NONE: u32 = 0;

impl ModeFinder {
    /// The modes of `particles` (normalised weights, at least one particle).
    pub fn find(&mut self, particles: &[Particle]) -> Modes {
        let grid = Grid::over(particles);
        let cells = grid.size.iter().product::<usize>();
        // Zeroed allocations come as untouched pages: only the cells the cloud reaches cost.
        let mut weight = vec![0.0f64; cells];
        let mut sum = vec![[0.0f64; 3]; cells];
        let mut touched = Vec::new();
        for p in particles {
            let c = grid.index(p.pos);
            if weight[c] == 0.0 && p.weight > 0.0 {
                touched.push(c);
            }
            weight[c] += p.weight;
            for (s, v) in sum[c].iter_mut().zip(p.pos) {
                *s += p.weight * v;
            }
        }
        let occupied = OCCUPIED / particles.len() as f64;
        self.component.clear();
        self.component.resize(cells, NONE);
        // Flood every occupied cell not yet in a component.
        let (mut components, mut count) = (0u32, 0u32);
        let (mut best, mut best_weight, mut best_sum) = (NONE, -1.0, [0.0; 3]);
        for &seed in &touched {
            if self.component[seed] != NONE || weight[seed] < occupied {
                continue;
            }
            components += 1;
            let (mut w, mut s) = (0.0, [0.0; 3]);
            self.queue.clear();
            self.queue.push(seed);
            self.component[seed] = components;
            while let Some(c) = self.queue.pop() {
                w += weight[c];
                for (a, b) in s.iter_mut().zip(sum[c]) {
                    *a += b;
                }
                grid.neighbours(c, &mut self.around);
                for &n in &self.around {
                    if self.component[n] == NONE && weight[n] >= occupied {
                        self.component[n] = components;
                        self.queue.push(n);
                    }
                }
            }
            count += u32::from(w >= COUNTED_SHARE);
            if w > best_weight {
                (best, best_weight, best_sum) = (components, w, s);
            }
        }
        if best == NONE {
            // Every cell below the threshold (weights spread thinner than a fifth of a particle
            // per cell): one mode, the whole cloud.
            let total: f64 = weight.iter().sum();
            let s = sum
                .iter()
                .fold([0.0; 3], |a, c| [a[0] + c[0], a[1] + c[1], a[2] + c[2]]);
            self.component.clear();
            return Modes {
                count: 1,
                weight: 1.0,
                centre: s.map(|v| v / total),
                grid,
                heaviest: NONE,
            };
        }
        Modes {
            count: count.max(1),
            weight: best_weight,
            centre: best_sum.map(|v| v / best_weight),
            grid,
            heaviest: best,
        }
    }

    /// Whether a particle at `pos` belongs to the heaviest mode of `modes` (the last search).
    pub fn in_heaviest(&self, modes: &Modes, pos: [f64; 3]) -> bool {
        modes.heaviest == NONE || self.component[modes.grid.index(pos)] == modes.heaviest
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::counts::MapStore;
    use crate::hexgrid::PrismId;

    fn cloud(spots: &[([f64; 3], f64, usize)], store: &mut MapStore) -> Vec<Particle> {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut out = Vec::new();
        for &(centre, weight, n) in spots {
            for _ in 0..n {
                out.push(Particle {
                    pos: [centre[0] + uniform(), centre[1] + uniform(), centre[2]],
                    offset: 0.0,
                    scale: 0.0,
                    gyro_scale: 0.0,
                    prism: PrismId { q: 0, r: 0, layer: 0 },
                    entered_by: None,
                    weight: weight / n as f64,
                    log_likelihood: 0.0,
                    counts: store.new_map(),
                    history: Default::default(),
                    floor: Default::default(),
                });
            }
        }
        out
    }

    #[test]
    fn two_rooms_are_two_modes_and_the_heavier_is_reported() {
        let mut store = MapStore::new();
        // 60 % of the weight around (10, 2), 40 % around (10, 6): 4 m apart.
        let particles = cloud(
            &[([10.0, 2.0, 0.0], 0.6, 600), ([10.0, 6.0, 0.0], 0.4, 400)],
            &mut store,
        );
        let mut finder = ModeFinder::default();
        let modes = finder.find(&particles);
        assert_eq!(modes.count, 2);
        assert!((modes.weight - 0.6).abs() < 1e-9, "{modes:?}");
        assert!(
            (modes.centre[0] - 10.0).abs() < 0.1 && (modes.centre[1] - 2.0).abs() < 0.1,
            "{modes:?}"
        );
        let members = particles.iter().filter(|p| finder.in_heaviest(&modes, p.pos)).count();
        assert_eq!(members, 600);
    }

    #[test]
    fn the_same_place_on_two_floors_is_two_modes_and_a_thin_trail_joins_nothing() {
        let mut store = MapStore::new();
        let mut particles = cloud(&[([5.0, 5.0, 0.0], 0.3, 300), ([5.0, 5.0, 3.0], 0.69, 600)], &mut store);
        // A trail of nearly weightless particles between two spots of one floor.
        particles.extend(cloud(&[([7.0, 5.0, 3.0], 0.01, 1000)], &mut store));
        let modes = ModeFinder::default().find(&particles);
        assert_eq!(modes.count, 2, "{modes:?}");
        assert!((modes.centre[2] - 3.0).abs() < 1e-9, "{modes:?}");
    }

    #[test]
    fn a_cloud_kilometres_wide_stays_within_the_cell_budget() {
        let mut store = MapStore::new();
        let particles = cloud(
            &[([0.0, 0.0, 0.0], 0.5, 10), ([3000.0, -2000.0, 30.0], 0.5, 10)],
            &mut store,
        );
        let modes = ModeFinder::default().find(&particles);
        assert!(modes.grid.size.iter().product::<usize>() <= MAX_CELLS);
        assert_eq!(modes.count, 2);
    }
}
