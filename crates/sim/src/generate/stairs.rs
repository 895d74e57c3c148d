//! The three stairwells of the generator, drawn in the well's own frame: x along the wing from
//! the well's first side wall, y from the corridor wall into the band (the door is on y = 0, the
//! building's outside wall at y = band depth). Each gives its floor landing (where the walker
//! stands on every level), the stairs feature between two levels and the walker's 3-D path up.
//!
//! - dog-leg: up the first half of the well to a half landing, turn round, up the second half;
//! - straight: one flight along the well, alternating direction from floor to floor, with a
//!   landing at each end and a passage along the corridor wall (stepped on in the far half of its
//!   width, off in the near half);
//! - spiral: one full turn round a centre column per floor, on and off at the same place.

use floorplan::Point2;

use super::StairKind;

/// Riser over tread of a straight flight: 0.17 / 0.28 m.
const STRAIGHT_RUN_PER_RISE: f64 = 0.28 / 0.17;
/// Radius of the spiral's walking line, metres.
const SPIRAL_RADIUS: f64 = 1.2;

/// The well's length along the wing for the tallest floor it climbs.
pub fn well_width(kind: StairKind, max_rise: f64) -> f64 {
    match kind {
        StairKind::DogLeg => 6.0,
        StairKind::Straight => straight_flight(max_rise) + 2.4,
        StairKind::Spiral => 4.6,
    }
}

fn straight_flight(max_rise: f64) -> f64 {
    (STRAIGHT_RUN_PER_RISE * max_rise).max(4.0)
}

/// Where the walker stands on each level: node 0 is just inside the door; `links` are the
/// straight stretches between the nodes that stay on the landing.
pub struct Landing {
    pub door: (f64, f64),
    pub nodes: Vec<Point2>,
    pub links: Vec<(usize, usize)>,
    /// Walls inside the well besides its box (the wall between a dog-leg's flights).
    pub walls: Vec<Vec<Point2>>,
}

pub fn landing(kind: StairKind, width: f64, band: f64) -> Landing {
    match kind {
        StairKind::DogLeg => Landing {
            door: (2.5, 3.5),
            nodes: vec![[3.0, 0.6], [1.6, 0.6], [4.4, 0.6]],
            links: vec![(0, 1), (0, 2), (1, 2)],
            walls: vec![vec![[3.0, 1.2], [3.0, band - 1.4]]],
        },
        StairKind::Straight => {
            let mid = 0.5 * width;
            Landing {
                door: (mid - 0.5, mid + 0.5),
                nodes: vec![
                    [mid, 0.8],
                    [0.6, 0.8],
                    [width - 0.6, 0.8],
                    [0.6, 2.0],
                    [0.6, 2.8],
                    [width - 0.6, 2.0],
                    [width - 0.6, 2.8],
                ],
                links: vec![(0, 1), (0, 2), (1, 2), (1, 3), (3, 4), (2, 5), (5, 6)],
                walls: vec![],
            }
        }
        StairKind::Spiral => Landing {
            door: (0.5, 1.5),
            nodes: vec![[1.0, 0.65], [1.6, 0.65], [3.0, 0.65]],
            links: vec![(0, 1), (0, 2), (1, 2)],
            walls: vec![],
        },
    }
}

/// The stairs between two levels: polygon, bottom edge, top edge. `flight` counts the well's
/// flights from the lowest level (straight flights alternate direction).
pub fn footprint(kind: StairKind, width: f64, band: f64, flight: usize) -> (Vec<Point2>, [Point2; 2], [Point2; 2]) {
    let ring = |x0: f64, y0: f64, x1: f64, y1: f64| crate::building::rect(x0, y0, x1, y1);
    match kind {
        StairKind::DogLeg => (
            ring(0.3, 1.2, width - 0.3, band - 0.1),
            [[0.3, 1.2], [2.9, 1.2]],
            [[3.1, 1.2], [width - 0.3, 1.2]],
        ),
        // One steps on in the far half of the flight's width and off in the near half, so that
        // where one flight ends and the next begins the two edges do not coincide.
        StairKind::Straight => {
            let (a, b) = (1.2, width - 1.2);
            let (on, off) = if flight.is_multiple_of(2) { (a, b) } else { (b, a) };
            (ring(a, 1.6, b, 3.2), [[on, 2.4], [on, 3.2]], [[off, 1.6], [off, 2.4]])
        }
        // On at the left of the landing side, off at its right after the full turn (the prior
        // links each end to its own level, so the two edges must not coincide).
        StairKind::Spiral => (
            ring(0.5, 1.3, 4.1, 4.9),
            [[0.7, 1.3], [2.2, 1.3]],
            [[2.4, 1.3], [3.9, 1.3]],
        ),
    }
}

/// The walk up one flight: from landing node `from` (on the lower level) to landing node `to`
/// (on the upper level), through points (x, y, fraction of the rise).
pub fn flight(kind: StairKind, width: f64, band: f64, flight: usize) -> (usize, usize, Vec<[f64; 3]>) {
    match kind {
        StairKind::DogLeg => {
            let (h, l) = (band - 1.4, band - 0.7);
            let via = vec![
                [1.6, 1.2, 0.0],
                [1.6, h, 0.5],
                [1.6, l, 0.5],
                [4.4, l, 0.5],
                [4.4, h, 0.5],
                [4.4, 1.2, 1.0],
            ];
            (1, 2, via)
        }
        StairKind::Straight => {
            let (a, b) = (1.2, width - 1.2);
            if flight.is_multiple_of(2) {
                (4, 5, vec![[a, 2.8, 0.0], [b, 2.0, 1.0]])
            } else {
                (6, 3, vec![[b, 2.8, 0.0], [a, 2.0, 1.0]])
            }
        }
        StairKind::Spiral => {
            let c = [2.3, 1.3 + 1.8];
            let steps = 24;
            let mut via = vec![[1.6, 1.3, 0.0]];
            // The turn, counter-clockwise from the point nearest the landing; the rise is spread
            // evenly over the turn.
            for k in 0..=steps {
                let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::TAU * k as f64 / steps as f64;
                let f = 0.04 + 0.92 * k as f64 / steps as f64;
                via.push([c[0] + SPIRAL_RADIUS * a.cos(), c[1] + SPIRAL_RADIUS * a.sin(), f]);
            }
            via.push([3.0, 1.3, 1.0]);
            (1, 2, via)
        }
    }
}
