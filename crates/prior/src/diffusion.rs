//! Gas from one waypoint, diffused through the walkable lattice for a fixed time.
//!
//! The bounded formulation: the gas of a waypoint only ever matters out to its contour, a few
//! spread lengths away, so each waypoint diffuses on its own window of the lattice: the nodes
//! reachable from it (through doors and stairs, never through walls) within `window` metres.
//! The window edge reflects, like a wall. Cost per waypoint is constant, so the whole build is
//! linear in the number of waypoints instead of quadratic.

use crate::lattice::{Lattice, NONE};

/// How far and how long the gas spreads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// Standard deviation of the free-space gas cloud at the end, metres.
    pub sigma: f64,
    /// Radius of the window around the waypoint, metres.
    pub window: f64,
}

/// Explicit-scheme rate per step (below 0.25, the stability limit of the 4-neighbour stencil,
/// and away from it so that odd and even cells do not decouple).
const RATE: f64 = 0.2;

/// The gas of one waypoint: concentration (fraction of the released mass per cell) on the
/// window's nodes.
pub struct Gas {
    /// Lattice nodes of the window, the waypoint first.
    pub nodes: Vec<u32>,
    pub concentration: Vec<f64>,
}

/// Reusable buffers: the window index of every lattice node (`NONE` outside the window).
pub struct Scratch {
    local: Vec<u32>,
}

impl Scratch {
    pub fn new(lattice: &Lattice) -> Scratch {
        Scratch {
            local: vec![NONE; lattice.nodes.len()],
        }
    }
}

impl Gas {
    /// Concentration at a lattice node (0 outside the window).
    pub fn at(&self, scratch: &Scratch, node: u32) -> f64 {
        match scratch.local[node as usize] {
            NONE => 0.0,
            k => self.concentration[k as usize],
        }
    }

    /// Release the window's index so that `scratch` can serve the next waypoint.
    pub fn release(self, scratch: &mut Scratch) {
        for n in self.nodes {
            scratch.local[n as usize] = NONE;
        }
    }
}

/// Number of steps after which free-space gas has standard deviation `sigma` per axis: each step
/// adds 2 * RATE * cell^2 of variance.
pub fn steps(sigma: f64, cell: f64) -> usize {
    (sigma * sigma / (2.0 * RATE * cell * cell)).round().max(1.0) as usize
}

/// Diffuse unit mass from `source`. The window's index stays in `scratch` until
/// [`Gas::release`].
pub fn diffuse(lattice: &Lattice, source: u32, spread: Spread, scratch: &mut Scratch) -> Gas {
    let (nodes, ring_end) = window(lattice, source, spread.window, scratch);
    // Window-local neighbour lists: links leaving the window are dropped (reflecting edge).
    let links: Vec<[u32; 4]> = nodes
        .iter()
        .map(|&n| lattice.neighbours[n as usize].map(|m| if m == NONE { NONE } else { scratch.local[m as usize] }))
        .collect();
    let mut c = vec![0.0; nodes.len()];
    let mut next = vec![0.0; nodes.len()];
    c[0] = 1.0;
    for step in 0..steps(spread.sigma, lattice.cell) {
        // Gas moves at most one cell per step: only the BFS rings up to `step + 1` can change.
        let active = ring_end[(step + 1).min(ring_end.len() - 1)];
        for k in 0..active {
            let mut flow = 0.0;
            for &m in &links[k] {
                if m != NONE {
                    flow += c[m as usize] - c[k];
                }
            }
            next[k] = c[k] + RATE * flow;
        }
        std::mem::swap(&mut c, &mut next);
    }
    Gas {
        nodes,
        concentration: c,
    }
}

/// Breadth-first search from `source` over the nodes within `radius` metres of it; fills
/// `scratch.local` with their window indices. Also returns, per hop count h, the end of ring h
/// in the (breadth-first, so hop-ordered) node list.
fn window(lattice: &Lattice, source: u32, radius: f64, scratch: &mut Scratch) -> (Vec<u32>, Vec<usize>) {
    let center = lattice.node_center(source);
    let r2 = radius * radius;
    let mut nodes = vec![source];
    scratch.local[source as usize] = 0;
    let mut ring_end = vec![1];
    let mut head = 0;
    while head < nodes.len() {
        if head == *ring_end.last().unwrap_or(&0) {
            ring_end.push(nodes.len());
        }
        let n = nodes[head];
        head += 1;
        for &m in &lattice.neighbours[n as usize] {
            if m == NONE || scratch.local[m as usize] != NONE {
                continue;
            }
            let p = lattice.node_center(m);
            if (p[0] - center[0]).powi(2) + (p[1] - center[1]).powi(2) <= r2 {
                scratch.local[m as usize] = nodes.len() as u32;
                nodes.push(m);
            }
        }
    }
    ring_end.push(nodes.len());
    (nodes, ring_end)
}
