//! The angular PDF of a waypoint: along each direction, the distance from the waypoint to the
//! contour line of its gas, normalised over the directions. Gas runs far along a corridor and
//! stops at a wall, so walkable directions get the mass.
//!
//! A ray walks the lattice cell by cell (Amanatides-Woo traversal); crossing a cell side follows
//! the node's link that way, so a ray passes a door or climbs onto stairs exactly where gas can,
//! and ends at a wall.

use crate::diffusion::{Gas, Scratch};
use crate::lattice::{Lattice, NONE};

/// Distance to the contour along `directions` equally spaced angles, the k-th at
/// (k + 0.5) * 360 / directions degrees.
pub fn contour_distances(
    lattice: &Lattice,
    gas: &Gas,
    scratch: &Scratch,
    from: [f64; 2],
    threshold: f64,
    max: f64,
    directions: usize,
) -> Vec<f64> {
    (0..directions)
        .map(|k| {
            let a = (k as f64 + 0.5) * std::f64::consts::TAU / directions as f64;
            ray(lattice, gas, scratch, from, [a.cos(), a.sin()], threshold, max)
        })
        .collect()
}

/// Distance along unit direction `d` from `p` (in the cell of the waypoint, `gas.nodes[0]`) to
/// where the concentration falls below `threshold`, interpolated between cell midpoints; a wall
/// ends the ray at the cell side; at most `max`.
fn ray(lattice: &Lattice, gas: &Gas, scratch: &Scratch, p: [f64; 2], d: [f64; 2], threshold: f64, max: f64) -> f64 {
    let cell = lattice.cell;
    let mut node = gas.nodes[0];
    let start = lattice.nodes[node as usize];
    let rel = [
        (p[0] - lattice.origin[0]) / cell - f64::from(start.i),
        (p[1] - lattice.origin[1]) / cell - f64::from(start.j),
    ];
    // Per axis: distance along the ray between cell sides, and to the first side.
    let step = |k: usize| {
        if d[k].abs() < 1e-12 {
            f64::INFINITY
        } else {
            cell / d[k].abs()
        }
    };
    let first = |k: usize| {
        if d[k] > 0.0 {
            (1.0 - rel[k]) * step(k)
        } else if d[k] < 0.0 {
            rel[k] * step(k)
        } else {
            f64::INFINITY
        }
    };
    let (delta, mut next) = ([step(0), step(1)], [first(0), first(1)]);
    let mut t_in = 0.0;
    let mut c_here = gas.at(scratch, node);
    if c_here < threshold {
        return 0.0;
    }
    loop {
        let axis = if next[0] < next[1] { 0 } else { 1 };
        let t_out = next[axis];
        if t_out >= max {
            return max;
        }
        // Slots: east 0, north 1, west 2, south 3.
        let slot = match (axis, d[axis] > 0.0) {
            (0, true) => 0,
            (0, false) => 2,
            (_, true) => 1,
            (_, false) => 3,
        };
        let to = lattice.neighbours[node as usize][slot];
        if to == NONE {
            return t_out;
        }
        next[axis] += delta[axis];
        let (mid_here, mid_there) = ((t_in + t_out) / 2.0, (t_out + next[0].min(next[1])) / 2.0);
        let c_there = gas.at(scratch, to);
        if c_there < threshold {
            // The contour lies between this cell's midpoint and the next one's.
            let f = (c_here - threshold) / (c_here - c_there);
            return (mid_here + f * (mid_there - mid_here)).min(max);
        }
        (node, c_here, t_in) = (to, c_there, t_out);
    }
}

/// The six side weights of a hexagon from contour distances: side k gathers the directions
/// within 30 degrees of its normal (k * 60 degrees), each weighing distance^exponent; the weights
/// sum to 1.
pub fn side_weights(distances: &[f64], exponent: f64) -> [f64; 6] {
    let n = distances.len();
    let mut w = [0.0; 6];
    for (k, r) in distances.iter().enumerate() {
        let deg = (k as f64 + 0.5) * 360.0 / n as f64;
        let side = (((deg + 30.0) / 60.0).floor() as usize) % 6;
        w[side] += r.powf(exponent);
    }
    let total: f64 = w.iter().sum();
    if total > 0.0 {
        w.map(|x| x / total)
    } else {
        [1.0 / 6.0; 6]
    }
}
