//! Stairs: stepped surfaces in the cloud that connect a level with the next one, and polygons
//! given by the operator.
//!
//! Found on the plan grid alone, in blocks of 3 x 3 cells (0.3 m at the default cell):
//! 1. a block is a *tread* when its joint height profile is a narrow band (at most 0.4 m: a
//!    tread and the riser under it) rather than a wall's full height; its height is the middle
//!    of the band (a block often holds two treads);
//! 2. treads are joined with their 8 neighbours when their heights differ by less than a tall
//!    step; a group rising at least 1 m is a staircase (a desk or a cupboard top is flat);
//! 3. per tread the local slope (a plane through the group's treads within 0.75 m); sloped
//!    treads with a common uphill direction are a *flight*, flat ones landings;
//! 4. a plane through each flight; the bottom edge lies where the lowest flight's plane is half
//!    a riser above the floor, the top edge where the highest flight's plane is half a riser
//!    above the next floor (the plane runs through the tread heights: a step's middle);
//! 5. the polygon is the rectangle, aligned with the lowest flight, around the group's points
//!    and both edges; each edge lies on the side nearest to it (the prior links a stairs to its levels
//!    across those edges).

use crate::grid::LevelGrid;
use crate::operator::OperatorInput;
use floorplan::{Feature, FeatureKind, Point2};

/// Half a typical riser (15-19 cm), metres.
const HALF_RISER: f64 = 0.085;
/// Tallest step between neighbouring treads, metres.
const MAX_STEP: f64 = 0.35;
/// A staircase rises at least this much within one storey, metres.
const MIN_RISE: f64 = 1.0;
/// Slope (rise over run) of a flight: 14 to 56 degrees.
const SLOPE: (f64, f64) = (0.25, 1.5);

/// A staircase found on one level, plan coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct FoundStairs {
    /// Closed ring.
    pub polygon: Vec<Point2>,
    pub bottom_edge: [Point2; 2],
    pub top_edge: [Point2; 2],
}

/// One block of the tread raster: centre (grid-relative metres) and tread height above the floor.
#[derive(Clone, Copy, Debug)]
struct Tread {
    bi: usize,
    bj: usize,
    p: [f64; 2],
    h: f64,
    /// Bounds of its points, grid-relative: the corners of the block's points.
    corners: [[f64; 2]; 4],
}

/// The staircases rising from the grid's level to the floor `storey` metres above it.
pub fn detect(grid: &LevelGrid, storey: f64) -> Vec<FoundStairs> {
    let (treads, raster, nbx) = tread_raster(grid);
    let mut out = Vec::new();
    for group in connected(&treads, &raster, nbx, |a, b| (a.h - b.h).abs() <= MAX_STEP) {
        let (lo, hi) = group.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &k| {
            (lo.min(treads[k].h), hi.max(treads[k].h))
        });
        if hi - lo < MIN_RISE.min(0.4 * storey) || group.len() < 8 {
            continue;
        }
        if let Some(s) = staircase(grid, &treads, &raster, nbx, &group, storey) {
            out.push(s);
        }
    }
    out
}

/// Tread blocks, a raster of block -> tread index, and the raster's width.
fn tread_raster(grid: &LevelGrid) -> (Vec<Tread>, Vec<usize>, usize) {
    let (nbx, nby) = (grid.nx / 3, grid.ny / 3);
    let mut treads = Vec::new();
    let mut raster = vec![usize::MAX; nbx * nby];
    for bj in 0..nby {
        for bi in 0..nbx {
            let (mut bits, mut n, mut b) = (0u64, 0.0, [f32::MAX, f32::MAX, f32::MIN, f32::MIN]);
            for j in 3 * bj..3 * bj + 3 {
                for i in 3 * bi..3 * bi + 3 {
                    let c = grid.at(i, j);
                    bits |= c.heights;
                    n += c.m.n;
                    b = [
                        b[0].min(c.bbox[0]),
                        b[1].min(c.bbox[1]),
                        b[2].max(c.bbox[2]),
                        b[3].max(c.bbox[3]),
                    ];
                }
            }
            if n < 3.0 || bits == 0 {
                continue;
            }
            let (low, top) = (bits.trailing_zeros(), 63 - bits.leading_zeros());
            if top - low > 4 || bits.count_ones() > 4 {
                continue; // a wall's height, or clutter over several heights
            }
            raster[bj * nbx + bi] = treads.len();
            treads.push(Tread {
                bi,
                bj,
                p: [
                    (3 * bi) as f64 * grid.cell + 1.5 * grid.cell,
                    (3 * bj) as f64 * grid.cell + 1.5 * grid.cell,
                ],
                h: (low + top + 1) as f64 / 2.0 * crate::grid::HEIGHT_BIN,
                corners: {
                    let b = b.map(f64::from);
                    [[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]]
                },
            });
        }
    }
    (treads, raster, nbx)
}

/// Groups of treads (indices) connected over the 8-neighbourhood where `joins` holds.
fn connected(
    treads: &[Tread],
    raster: &[usize],
    nbx: usize,
    joins: impl Fn(&Tread, &Tread) -> bool,
) -> Vec<Vec<usize>> {
    let nby = raster.len() / nbx.max(1);
    let mut seen = vec![false; treads.len()];
    let mut groups = Vec::new();
    for start in 0..treads.len() {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let mut members = vec![start];
        let mut k = 0;
        while k < members.len() {
            let t = treads[members[k]];
            k += 1;
            for (a, b) in neighbours(t.bi, t.bj, 1, nbx, nby) {
                let n = raster[b * nbx + a];
                if n != usize::MAX && !seen[n] && joins(&t, &treads[n]) {
                    seen[n] = true;
                    members.push(n);
                }
            }
        }
        groups.push(members);
    }
    groups
}

fn neighbours(i: usize, j: usize, r: usize, nx: usize, ny: usize) -> impl Iterator<Item = (usize, usize)> {
    let (i0, j0) = (i.saturating_sub(r), j.saturating_sub(r));
    let (i1, j1) = ((i + r).min(nx.saturating_sub(1)), (j + r).min(ny.saturating_sub(1)));
    (j0..=j1)
        .flat_map(move |b| (i0..=i1).map(move |a| (a, b)))
        .filter(move |&(a, b)| (a, b) != (i, j))
}

/// Least-squares plane h = c + g . (p - p0) through the treads; None when degenerate.
fn plane(treads: &[Tread], members: impl Iterator<Item = usize> + Clone) -> Option<([f64; 2], [f64; 2], f64)> {
    let n = members.clone().count() as f64;
    if n < 3.0 {
        return None;
    }
    let p0 = members
        .clone()
        .fold([0.0; 2], |s, k| [s[0] + treads[k].p[0] / n, s[1] + treads[k].p[1] / n]);
    let h0 = members.clone().map(|k| treads[k].h).sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy, mut sxh, mut syh) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in members {
        let (x, y, h) = (treads[k].p[0] - p0[0], treads[k].p[1] - p0[1], treads[k].h - h0);
        (sxx, sxy, syy, sxh, syh) = (sxx + x * x, sxy + x * y, syy + y * y, sxh + x * h, syh + y * h);
    }
    let det = sxx * syy - sxy * sxy;
    if det.abs() < 1e-9 {
        return None;
    }
    let g = [(syy * sxh - sxy * syh) / det, (sxx * syh - sxy * sxh) / det];
    Some((p0, g, h0))
}

/// One flight: its treads' plane (through p0 at height h0, uphill gradient g).
struct Flight {
    p0: [f64; 2],
    g: [f64; 2],
    h0: f64,
    members: Vec<usize>,
}

impl Flight {
    fn slope(&self) -> f64 {
        self.g[0].hypot(self.g[1])
    }

    fn uphill(&self) -> [f64; 2] {
        [self.g[0] / self.slope(), self.g[1] / self.slope()]
    }

    /// The edge across the flight, as wide as its treads' points, where its plane is at height `h`.
    fn edge_at(&self, treads: &[Tread], h: f64) -> [[f64; 2]; 2] {
        let u = self.uphill();
        let v = [-u[1], u[0]];
        let t = (h - self.h0) / self.slope();
        let (vmin, vmax) =
            self.members
                .iter()
                .flat_map(|&k| treads[k].corners)
                .fold((f64::MAX, f64::MIN), |(a, b), p| {
                    let s = (p[0] - self.p0[0]) * v[0] + (p[1] - self.p0[1]) * v[1];
                    (a.min(s), b.max(s))
                });
        let at = |s: f64| [self.p0[0] + t * u[0] + s * v[0], self.p0[1] + t * u[1] + s * v[1]];
        [at(vmin), at(vmax)]
    }
}

fn staircase(
    grid: &LevelGrid,
    treads: &[Tread],
    raster: &[usize],
    nbx: usize,
    group: &[usize],
    storey: f64,
) -> Option<FoundStairs> {
    let nby = raster.len() / nbx;
    let in_group = {
        let mut m = vec![false; treads.len()];
        group.iter().for_each(|&k| m[k] = true);
        m
    };
    // Local slope of every tread from its group neighbours within 0.75 m.
    let reach = ((0.75 / (3.0 * grid.cell)).round() as usize).max(1);
    let mut gradient = vec![None; treads.len()];
    for &k in group {
        let t = treads[k];
        let near: Vec<usize> = neighbours(t.bi, t.bj, reach, nbx, nby)
            .map(|(a, b)| raster[b * nbx + a])
            .filter(|&n| n != usize::MAX && in_group[n])
            .chain([k])
            .collect();
        if let Some((_, g, _)) = plane(treads, near.iter().copied()) {
            let s = g[0].hypot(g[1]);
            if (SLOPE.0..=SLOPE.1).contains(&s) {
                gradient[k] = Some([g[0] / s, g[1] / s]);
            }
        }
    }
    // Flights: sloped treads whose uphill directions agree within 45 degrees.
    let same_way = |a: &Tread, b: &Tread| {
        let (ka, kb) = (raster[a.bj * nbx + a.bi], raster[b.bj * nbx + b.bi]);
        match (gradient[ka], gradient[kb]) {
            (Some(x), Some(y)) => in_group[kb] && x[0] * y[0] + x[1] * y[1] >= 45f64.to_radians().cos(),
            _ => false,
        }
    };
    let flights: Vec<Flight> = connected(treads, raster, nbx, same_way)
        .into_iter()
        .filter(|f| f.len() >= 4 && in_group[f[0]] && gradient[f[0]].is_some())
        .filter_map(|members| {
            let (p0, g, h0) = plane(treads, members.iter().copied())?;
            let s = g[0].hypot(g[1]);
            (SLOPE.0..=SLOPE.1)
                .contains(&s)
                .then_some(Flight { p0, g, h0, members })
        })
        .collect();
    let lowest = |f: &&Flight| f.members.iter().map(|&k| treads[k].h).fold(f64::MAX, f64::min);
    let highest = |f: &&Flight| f.members.iter().map(|&k| treads[k].h).fold(f64::MIN, f64::max);
    let bottom = flights.iter().min_by(|a, b| lowest(a).total_cmp(&lowest(b)))?;
    let top = flights.iter().max_by(|a, b| highest(a).total_cmp(&highest(b)))?;
    let mut bottom_edge = bottom.edge_at(treads, HALF_RISER);
    let mut top_edge = top.edge_at(treads, storey + HALF_RISER);

    // The rectangle in the bottom flight's frame around the group's blocks and both edges.
    let u = bottom.uphill();
    let v = [-u[1], u[0]];
    let frame = |p: [f64; 2]| [p[0] * u[0] + p[1] * u[1], p[0] * v[0] + p[1] * v[1]];
    let unframe = |q: [f64; 2]| [q[0] * u[0] + q[1] * v[0], q[0] * u[1] + q[1] * v[1]];
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    let mut grow = |q: [f64; 2]| {
        (lo, hi) = ([lo[0].min(q[0]), lo[1].min(q[1])], [hi[0].max(q[0]), hi[1].max(q[1])]);
    };
    group
        .iter()
        .flat_map(|&k| treads[k].corners)
        .for_each(|p| grow(frame(p)));
    bottom_edge.iter().chain(&top_edge).for_each(|&p| grow(frame(p)));
    // Each edge onto its nearest side of the rectangle.
    for edge in [&mut bottom_edge, &mut top_edge] {
        let (a, b) = (frame(edge[0]), frame(edge[1]));
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let sides = [
            (mid[0] - lo[0]).abs(),
            (hi[0] - mid[0]).abs(),
            (mid[1] - lo[1]).abs(),
            (hi[1] - mid[1]).abs(),
        ];
        let side = (0..4).min_by(|&x, &y| sides[x].total_cmp(&sides[y])).unwrap_or(0);
        let put = |q: [f64; 2]| match side {
            0 => [lo[0], q[1]],
            1 => [hi[0], q[1]],
            2 => [q[0], lo[1]],
            _ => [q[0], hi[1]],
        };
        *edge = [unframe(put(a)), unframe(put(b))];
    }
    let to_plan = |p: [f64; 2]| grid.to_plan(p);
    let ring = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]], lo].map(|q| to_plan(unframe(q)));
    Some(FoundStairs {
        polygon: ring.to_vec(),
        bottom_edge: bottom_edge.map(to_plan),
        top_edge: top_edge.map(to_plan),
    })
}

/// `per_level[k]`: the stairs found rising from the k-th level. A stairs overlapping one of the
/// level below (centres within 1 m) takes that one's polygon, its edges moved onto the nearest
/// sides of it.
pub fn align_stacked(per_level: &mut [&mut Vec<FoundStairs>]) {
    for k in 1..per_level.len() {
        let below: Vec<Vec<Point2>> = per_level[k - 1].iter().map(|s| s.polygon.clone()).collect();
        for s in per_level[k].iter_mut() {
            let c = ring_centre(&s.polygon);
            let Some(footprint) = below.iter().find(|p| {
                let d = ring_centre(p);
                (d[0] - c[0]).hypot(d[1] - c[1]) < 1.0
            }) else {
                continue;
            };
            s.polygon = footprint.clone();
            s.bottom_edge = onto_nearest_side(footprint, s.bottom_edge);
            s.top_edge = onto_nearest_side(footprint, s.top_edge);
        }
    }
}

fn ring_centre(ring: &[Point2]) -> Point2 {
    let pts = &ring[..ring.len().saturating_sub(1).max(1)];
    let n = pts.len() as f64;
    let s = pts.iter().fold([0.0; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
    [s[0] / n, s[1] / n]
}

/// The edge projected onto the ring's side nearest to its midpoint (clamped to that side).
fn onto_nearest_side(ring: &[Point2], edge: [Point2; 2]) -> [Point2; 2] {
    let mid = [0.5 * (edge[0][0] + edge[1][0]), 0.5 * (edge[0][1] + edge[1][1])];
    let project = |p: Point2, a: Point2, b: Point2| {
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = (d[0] * d[0] + d[1] * d[1]).max(1e-12);
        let t = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0);
        [a[0] + t * d[0], a[1] + t * d[1]]
    };
    let side = ring.windows(2).min_by(|x, y| {
        let (px, py) = (project(mid, x[0], x[1]), project(mid, y[0], y[1]));
        (px[0] - mid[0])
            .hypot(px[1] - mid[1])
            .total_cmp(&(py[0] - mid[0]).hypot(py[1] - mid[1]))
    });
    match side {
        Some(w) => [project(edge[0], w[0], w[1]), project(edge[1], w[0], w[1])],
        None => edge,
    }
}

/// The operator's stairs as plan features; stairs naming a level the cloud lacks are warned.
pub fn operator_stairs(operator: &OperatorInput, levels: &[i32], warnings: &mut Vec<String>) -> Vec<Feature> {
    let mut out = Vec::new();
    for (k, s) in operator.stairs.iter().enumerate() {
        if !levels.contains(&s.from_level) || !levels.contains(&s.to_level) {
            warnings.push(format!(
                "operator stairs {k}: levels {} -> {} are not both in the cloud (found {levels:?})",
                s.from_level, s.to_level
            ));
            continue;
        }
        let mut polygon = s.polygon.clone();
        // Polygons are closed rings in the plan format.
        if polygon.first() != polygon.last() {
            polygon.push(polygon[0]);
        }
        let kind = FeatureKind::Stairs {
            polygon,
            from_level: s.from_level,
            to_level: s.to_level,
            bottom_edge: s.bottom_edge,
            top_edge: s.top_edge,
        };
        out.push(Feature {
            id: Some(format!("stairs-{k}")),
            level: s.from_level,
            kind,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::levels::LevelSpan;
    use pointcloud::Point;

    /// A straight flight of 15 risers of 0.2 m and treads of 0.28 m from y = 2 (floor 0) to the
    /// next floor at 3 m, 1.2 m wide, sampled every 2 cm with the points a level's grid gets (those
    /// more than 0.15 m inside floor and ceiling), beside a desk top that is flat.
    #[test]
    fn a_straight_flight_gives_its_edges_and_a_desk_is_no_stairs() {
        let span = LevelSpan {
            floor: 0.0,
            ceiling: 2.7,
            ceiling_found: true,
        };
        let mut grid = LevelGrid::new(span, [0.0, 0.0], [8.0, 8.0], 0.1);
        let mut add = |x: f64, y: f64, z: f64| {
            if z > 0.15 && z < 2.55 {
                grid.add(&Point::new(x, y, z));
            }
        };
        let (rise, run, foot) = (0.2, 0.28, 2.0);
        for k in 0..15 {
            let (y0, z) = (foot + k as f64 * run, rise * (k + 1) as f64);
            for xi in 0..=60 {
                let x = 1.0 + xi as f64 * 0.02;
                for yi in 0..14 {
                    add(x, y0 + yi as f64 * 0.02, z); // tread
                }
                for zi in 0..10 {
                    add(x, y0, z - rise + zi as f64 * 0.02); // riser
                }
            }
        }
        for xi in 0..80 {
            for yi in 0..40 {
                add(5.0 + xi as f64 * 0.02, 3.0 + yi as f64 * 0.02, 0.75); // desk top
            }
        }
        let found = detect(&grid, 3.0);
        assert_eq!(found.len(), 1, "{found:?}");
        let s = &found[0];
        let mid = |e: &[Point2; 2]| [0.5 * (e[0][0] + e[1][0]), 0.5 * (e[0][1] + e[1][1])];
        let (b, t) = (mid(&s.bottom_edge), mid(&s.top_edge));
        // Bottom edge at the first riser, top edge where the top tread (at the next floor) ends,
        // each within a tread's run (the office scan: within 0.13 m and 0.25 m).
        assert!(
            (b[1] - foot).abs() < 0.25 && (b[0] - 1.6).abs() < 0.15,
            "bottom edge {:?}",
            s.bottom_edge
        );
        let top = foot + 15.0 * run;
        assert!(
            (t[1] - top).abs() < 0.25 && (t[0] - 1.6).abs() < 0.15,
            "top edge {:?}",
            s.top_edge
        );
        let xs: Vec<f64> = s.polygon.iter().map(|p| p[0]).collect();
        let (x0, x1) = (
            xs.iter().cloned().fold(f64::MAX, f64::min),
            xs.iter().cloned().fold(f64::MIN, f64::max),
        );
        assert!((x0 - 1.0).abs() < 0.1 && (x1 - 2.2).abs() < 0.1, "polygon x {x0}..{x1}");
    }
}
