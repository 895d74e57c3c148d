//! The walking graph of a generated building: points a walker can stand on, joined by straight
//! stretches that cross no wall (inside one area, through a door or an opening, or up a flight of
//! stairs along its own polyline). The generator knows its own geometry, so it builds the graph
//! while it draws the plan; walks are shortest paths on it.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use floorplan::Point2;

use super::frame::Rect;
use crate::route::{Gait, P3};

/// One place to stand.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub at: P3,
    pub level: i32,
}

/// A stretch between two nodes: the points between them (not including either end) and the gait.
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    pub to: usize,
    pub via: Vec<P3>,
    pub gait: Gait,
    pub length: f64,
}

/// A convex walkable area (a corridor, a room, a hall): every pair of its nodes is joined unless
/// the straight line between them passes an obstacle (a pillar, a desk, a void, a stairwell box).
#[derive(Clone, Debug)]
pub struct Area {
    pub level: i32,
    pub rect: Rect,
    pub obstacles: Vec<Rect>,
    pub nodes: Vec<usize>,
    pub gait: Gait,
    /// Open areas (halls, open-plan floors, atria) are where walks go to cross wide spaces.
    pub open: bool,
}

/// Obstacles are passed with this clearance, metres.
const CLEARANCE: f64 = 0.35;

#[derive(Clone, Debug, Default)]
pub struct Graph {
    pub nodes: Vec<Node>,
    pub edges: Vec<Vec<Edge>>,
    pub areas: Vec<Area>,
}

impl Graph {
    pub fn node(&mut self, at: P3, level: i32) -> usize {
        self.nodes.push(Node { at, level });
        self.edges.push(Vec::new());
        self.nodes.len() - 1
    }

    /// A node in `area` at plan point `p` on the area's level, at floor height `z`.
    pub fn node_in(&mut self, area: usize, p: Point2, z: f64) -> usize {
        let level = self.areas[area].level;
        let n = self.node([p[0], p[1], z], level);
        self.areas[area].nodes.push(n);
        n
    }

    pub fn area(&mut self, area: Area) -> usize {
        self.areas.push(area);
        self.areas.len() - 1
    }

    /// Join `a` and `b` both ways through the points `via` (from a to b).
    pub fn join(&mut self, a: usize, b: usize, via: Vec<P3>, gait: Gait) {
        let mut pts = vec![self.nodes[a].at];
        pts.extend(&via);
        pts.push(self.nodes[b].at);
        let length = pts
            .windows(2)
            .map(|w| {
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
            .sum();
        let mut back = via.clone();
        back.reverse();
        self.edges[a].push(Edge {
            to: b,
            via,
            gait,
            length,
        });
        self.edges[b].push(Edge {
            to: a,
            via: back,
            gait,
            length,
        });
    }

    /// Join the nodes within every area wherever the line between them is clear.
    pub fn connect_areas(&mut self) {
        for k in 0..self.areas.len() {
            let area = self.areas[k].clone();
            let obstacles: Vec<Rect> = area.obstacles.iter().map(|o| o.inflated(CLEARANCE)).collect();
            for (i, &a) in area.nodes.iter().enumerate() {
                for &b in &area.nodes[i + 1..] {
                    let (pa, pb) = (self.nodes[a].at, self.nodes[b].at);
                    let (pa2, pb2) = ([pa[0], pa[1]], [pb[0], pb[1]]);
                    if (pa2[0] - pb2[0]).hypot(pa2[1] - pb2[1]) < 1e-6 {
                        continue;
                    }
                    if obstacles.iter().any(|o| o.hit_by(pa2, pb2)) {
                        continue;
                    }
                    self.join(a, b, Vec::new(), area.gait);
                }
            }
        }
    }

    /// The shortest path from `from` to `to`: the edges taken, in order (None when unreachable).
    pub fn path(&self, from: usize, to: usize) -> Option<Vec<(usize, &Edge)>> {
        let mut dist = vec![f64::INFINITY; self.nodes.len()];
        let mut prev: Vec<Option<(usize, usize)>> = vec![None; self.nodes.len()];
        let mut heap = BinaryHeap::new();
        dist[from] = 0.0;
        heap.push(Visit { cost: 0.0, node: from });
        while let Some(Visit { cost, node }) = heap.pop() {
            if node == to {
                break;
            }
            if cost > dist[node] {
                continue;
            }
            for (k, e) in self.edges[node].iter().enumerate() {
                let c = cost + e.length;
                if c < dist[e.to] {
                    dist[e.to] = c;
                    prev[e.to] = Some((node, k));
                    heap.push(Visit { cost: c, node: e.to });
                }
            }
        }
        if !dist[to].is_finite() {
            return None;
        }
        let mut out = Vec::new();
        let mut at = to;
        while let Some((p, k)) = prev[at] {
            out.push((p, &self.edges[p][k]));
            at = p;
        }
        out.reverse();
        Some(out)
    }

    /// Nodes reachable from `from`.
    pub fn reachable(&self, from: usize) -> Vec<bool> {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack = vec![from];
        seen[from] = true;
        while let Some(n) = stack.pop() {
            for e in &self.edges[n] {
                if !seen[e.to] {
                    seen[e.to] = true;
                    stack.push(e.to);
                }
            }
        }
        seen
    }
}

#[derive(PartialEq)]
struct Visit {
    cost: f64,
    node: usize,
}

impl Eq for Visit {}

impl Ord for Visit {
    fn cmp(&self, other: &Self) -> Ordering {
        // A min-heap on cost; ties broken by node for a deterministic order.
        other.cost.total_cmp(&self.cost).then(other.node.cmp(&self.node))
    }
}

impl PartialOrd for Visit {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
