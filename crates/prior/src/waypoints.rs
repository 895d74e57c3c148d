//! Waypoints: one per hexagon centre (the waypoint grid matched to the hexagon grid), on every
//! level and every stairs, with what the prism step needs to know about each.

use floorplan::validate::{distance_to_segment, point_in_ring};
use floorplan::{FeatureKind, FloorPlan, Point2};
use footslam::HexGrid;

use crate::lattice::{Lattice, Region};

/// Where a waypoint is and which prisms its angular PDF fills.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    pub q: i32,
    pub r: i32,
    pub center: Point2,
    /// The lattice node holding the centre.
    pub node: u32,
    pub place: Place,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Place {
    /// On a level floor: the floor layer only.
    Floor { layer: i32 },
    /// On stairs, at fraction `rise` (0 at the bottom edge, 1 at the top edge) of the way up;
    /// `slope` is height per horizontal metre.
    Stairs {
        from_elevation: f64,
        to_elevation: f64,
        rise: f64,
        slope: f64,
    },
}

/// A hexagon inside a `not_allowed` area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Repel {
    pub q: i32,
    pub r: i32,
    pub layer: i32,
}

/// All hexagon centres in the lattice frame.
pub fn hexagons(grid: &HexGrid, lattice: &Lattice) -> Vec<(i32, i32, Point2)> {
    let (x0, y0) = (lattice.origin[0], lattice.origin[1]);
    let (x1, y1) = (
        x0 + lattice.nx as f64 * lattice.cell,
        y0 + lattice.ny as f64 * lattice.cell,
    );
    let (q_lo, r_lo) = grid.hexagon_of(x0, y0);
    let (q_hi, r_hi) = grid.hexagon_of(x1, y1);
    let mut out = Vec::new();
    let width = 3f64.sqrt() * grid.radius;
    for r in r_lo - 1..=r_hi + 1 {
        // Row r is shifted by r/2 hexagon widths: cover the frame's x span.
        let shift = f64::from(r) / 2.0;
        let (qa, qb) = (
            (x0 / width - shift).floor() as i32 - 1,
            (x1 / width - shift).ceil() as i32 + 1,
        );
        for q in qa.min(q_lo - 1)..=qb.max(q_hi + 1) {
            let id = footslam::PrismId { q, r, layer: 0 };
            let c = grid.centre_xy(id);
            if c[0] >= x0 && c[0] <= x1 && c[1] >= y0 && c[1] <= y1 {
                out.push((q, r, c));
            }
        }
    }
    out
}

/// Waypoints and repelling hexagons of the plan. Hexagons whose centre is on no walkable cell
/// (walls' far side, closed rooms, outside) or within `wall_clearance` of a wall get nothing.
pub fn collect(
    plan: &FloorPlan,
    grid: &HexGrid,
    lattice: &Lattice,
    wall_clearance: f64,
) -> (Vec<Waypoint>, Vec<Repel>) {
    let hexes = hexagons(grid, lattice);
    let (mut waypoints, mut repel) = (Vec::new(), Vec::new());
    for (region, kind) in lattice.regions.iter().enumerate() {
        match *kind {
            Region::Level { level, elevation, .. } => {
                // The layer the filter holds a walker on this level in (one definition for both).
                let layer = footslam::walking_layer(grid, elevation);
                let walls = level_segments(plan, level);
                let forbidden = not_allowed(plan, level);
                for &(q, r, c) in &hexes {
                    if forbidden.iter().any(|p| point_in_ring(c, p)) {
                        repel.push(Repel { q, r, layer });
                        continue;
                    }
                    let Some(node) = lattice.node_at(region, c) else {
                        continue;
                    };
                    if walls
                        .iter()
                        .any(|w| distance_to_segment(c, w[0], w[1]) < wall_clearance)
                    {
                        continue;
                    }
                    waypoints.push(Waypoint {
                        q,
                        r,
                        center: c,
                        node,
                        place: Place::Floor { layer },
                    });
                }
            }
            Region::Stairs { from, to, .. } => {
                let (d_bottom, d_top) = (
                    edge_distances(lattice, region, from),
                    edge_distances(lattice, region, to),
                );
                let (e0, e1) = (plan.levels[from].elevation, plan.levels[to].elevation);
                for &(q, r, c) in &hexes {
                    let Some(node) = lattice.node_at(region, c) else {
                        continue;
                    };
                    let (db, dt) = (d_bottom[&node], d_top[&node]);
                    if !(db.is_finite() && dt.is_finite()) {
                        continue; // cut off from an end of the stairs by an inner wall
                    }
                    let length = (db + dt).max(lattice.cell);
                    let place = Place::Stairs {
                        from_elevation: e0,
                        to_elevation: e1,
                        rise: db / length,
                        slope: (e1 - e0).abs() / length,
                    };
                    waypoints.push(Waypoint {
                        q,
                        r,
                        center: c,
                        node,
                        place,
                    });
                }
            }
        }
    }
    (waypoints, repel)
}

/// Wall segments of a level.
fn level_segments(plan: &FloorPlan, level: i32) -> Vec<[Point2; 2]> {
    plan.features
        .iter()
        .filter(|f| f.level == level)
        .filter_map(|f| match &f.kind {
            FeatureKind::Wall { line, .. } => Some(line.windows(2).map(|s| [s[0], s[1]]).collect::<Vec<_>>()),
            _ => None,
        })
        .flatten()
        .collect()
}

fn not_allowed(plan: &FloorPlan, level: i32) -> Vec<&Vec<Point2>> {
    plan.features
        .iter()
        .filter(|f| f.level == level)
        .filter_map(|f| match &f.kind {
            FeatureKind::NotAllowed { polygon } => Some(polygon),
            _ => None,
        })
        .collect()
}

/// Walking distance (metres, over the stairs' own cells) from each stairs node to the stairs'
/// link with level region `level`: its bottom edge for `from`, its top edge for `to`.
fn edge_distances(lattice: &Lattice, region: usize, level: usize) -> std::collections::HashMap<u32, f64> {
    let mut dist = std::collections::HashMap::new();
    let mut frontier: Vec<u32> = lattice
        .region_nodes(region)
        .filter(|&s| {
            lattice.neighbours[s as usize]
                .iter()
                .any(|&n| n != crate::lattice::NONE && lattice.nodes[n as usize].region as usize == level)
        })
        .collect();
    for &s in &frontier {
        dist.insert(s, lattice.cell / 2.0);
    }
    let mut d = lattice.cell / 2.0;
    while !frontier.is_empty() {
        d += lattice.cell;
        let mut next = Vec::new();
        for s in frontier {
            for &n in &lattice.neighbours[s as usize] {
                if n != crate::lattice::NONE
                    && lattice.nodes[n as usize].region as usize == region
                    && !dist.contains_key(&n)
                {
                    dist.insert(n, d);
                    next.push(n);
                }
            }
        }
        frontier = next;
    }
    // Cells cut off from the edge (behind an inner wall) count as far away.
    for s in lattice.region_nodes(region) {
        dist.entry(s).or_insert(f64::INFINITY);
    }
    dist
}
