//! Walls of one level as the paper's section 2.3: wall cells from density and height profile,
//! a PCA line per cell (over its block of neighbouring wall cells) with rho = sigma_min/sigma_max,
//! region growing over the 8-neighbourhood with an angular threshold, and one regression line
//! per grown group, cut to the extent of the group's points.

use crate::Config;
use crate::grid::{LevelGrid, height_share};
use crate::pca::{Line, Moments, angle_between};
use crate::segment::Segment;

/// Cells that look like a piece of wall: enough points, spread over the storey's height and
/// reaching up under the ceiling (furniture and cupboards do not). The height profile is that
/// of the cell and its 8 neighbours together, so that a sparse scan still fills it.
pub fn wall_cells(grid: &LevelGrid, cfg: &Config) -> Vec<bool> {
    let h = grid.span.ceiling - grid.span.floor;
    let (lo, hi) = (0.3, (h - 0.3).max(0.6));
    let top = (hi - 0.9).max(lo);
    let mut out = vec![false; grid.cells.len()];
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            if grid.at(i, j).m.n < 2.0 {
                continue;
            }
            let (mut bits, mut n) = (0u64, 0.0);
            for (ni, nj) in block(grid, i, j, 1) {
                bits |= grid.at(ni, nj).heights;
                n += grid.at(ni, nj).m.n;
            }
            out[j * grid.nx + i] = n >= cfg.min_cell_points as f64
                && height_share(bits, lo, hi) >= cfg.wall_height_share
                && height_share(bits, top, hi) >= 0.5;
        }
    }
    out
}

/// The PCA line of each wall cell, from the moments of the wall cells in its block; `None`
/// where the block is not line-like (rho above the limit: corners, clutter).
pub fn cell_lines(grid: &LevelGrid, wall: &[bool], cfg: &Config) -> Vec<Option<Line>> {
    let r = cfg.pca_block as isize;
    let mut out = vec![None; grid.cells.len()];
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            if !wall[j * grid.nx + i] {
                continue;
            }
            let mut m = Moments::default();
            for (ni, nj) in block(grid, i, j, r) {
                if wall[nj * grid.nx + ni] {
                    m.merge(&grid.at(ni, nj).m);
                }
            }
            out[j * grid.nx + i] = m.line().filter(|l| l.rho() <= cfg.rho_max);
        }
    }
    out
}

/// Cells of the (2r+1) x (2r+1) block around (i, j) that lie in the grid.
fn block(grid: &LevelGrid, i: usize, j: usize, r: isize) -> impl Iterator<Item = (usize, usize)> + '_ {
    (-r..=r)
        .flat_map(move |dj| (-r..=r).map(move |di| (i as isize + di, j as isize + dj)))
        .filter_map(move |(a, b)| {
            (a >= 0 && b >= 0 && (a as usize) < grid.nx && (b as usize) < grid.ny).then_some((a as usize, b as usize))
        })
}

/// Region growing: from the most line-like unassigned cell, take in every 8-neighbour whose
/// line direction is within the angular threshold of the cell it is reached from (and within
/// twice the threshold of the seed, so that a group cannot bend round a corner).
pub fn grow_regions(grid: &LevelGrid, lines: &[Option<Line>], cfg: &Config) -> Vec<Vec<usize>> {
    let threshold = cfg.angle_threshold_deg.to_radians();
    let mut seeds: Vec<usize> = (0..lines.len()).filter(|&k| lines[k].is_some()).collect();
    seeds.sort_by(|&a, &b| {
        lines[a]
            .map(|l| l.rho())
            .partial_cmp(&lines[b].map(|l| l.rho()))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut group = vec![usize::MAX; lines.len()];
    let mut groups = Vec::new();
    for seed in seeds {
        if group[seed] != usize::MAX {
            continue;
        }
        let id = groups.len();
        let seed_angle = lines[seed].map(|l| l.angle()).unwrap_or(0.0);
        let mut members = vec![seed];
        group[seed] = id;
        let mut k = 0;
        while k < members.len() {
            let c = members[k];
            k += 1;
            let angle = lines[c].map(|l| l.angle()).unwrap_or(seed_angle);
            for (ni, nj) in block(grid, c % grid.nx, c / grid.nx, 1) {
                let n = nj * grid.nx + ni;
                let Some(l) = lines[n] else { continue };
                if group[n] == usize::MAX
                    && angle_between(l.angle(), angle) <= threshold
                    && angle_between(l.angle(), seed_angle) <= 2.0 * threshold
                {
                    group[n] = id;
                    members.push(n);
                }
            }
        }
        groups.push(members);
    }
    groups
}

/// One regression line per group through all its points, cut to the extent of its cells'
/// point bounds; groups too small or too short to be a wall are dropped.
pub fn fragments(grid: &LevelGrid, groups: &[Vec<usize>], cfg: &Config) -> Vec<Segment> {
    let mut out = Vec::new();
    for g in groups.iter().filter(|g| g.len() >= cfg.min_group_cells) {
        let mut m = Moments::default();
        g.iter().for_each(|&k| m.merge(&grid.cells[k].m));
        let Some(line) = m.line() else { continue };
        let corners = g.iter().flat_map(|&k| {
            let b = grid.cells[k].bbox.map(f64::from);
            [[b[0], b[1]], [b[2], b[3]], [b[0], b[3]], [b[2], b[1]]]
        });
        let seg = Segment::fit(m, line, corners);
        if seg.length() >= cfg.min_wall_length {
            out.push(seg);
        }
    }
    out
}
