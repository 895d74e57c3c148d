//! Rooms: the closed contours of walls and doors. The level's walls and door lines are drawn on
//! the plan grid, thickened by 0.15 m so that corners a few centimetres apart still close; the
//! free cells are flood-filled, and every region that does not reach the grid's border is a
//! room. Only rectangular rooms are written (a region filling >= 85 % of its rectangle in the
//! frame of the level's walls), as that rectangle grown back to the wall lines: tracing the
//! outline of other shapes is left undone (docs/reconstruction.md).

use crate::segment::distance_to_segment;
use floorplan::Point2;

/// Walls are thickened by this much either side, metres.
const THICKEN: f64 = 0.15;
/// Smallest room kept, square metres.
const MIN_AREA: f64 = 1.5;
/// A region filling this share of its rectangle is that rectangle.
const MIN_FILL: f64 = 0.85;

/// The rectangular rooms bounded by `walls` and `doors` (plan coordinates), as closed rings.
pub fn rectangular_rooms(
    walls: &[[Point2; 2]],
    doors: &[[Point2; 2]],
    origin: Point2,
    size: [f64; 2],
    cell: f64,
) -> Vec<Vec<Point2>> {
    let (nx, ny) = (
        (size[0] / cell).ceil() as usize + 1,
        (size[1] / cell).ceil() as usize + 1,
    );
    if walls.is_empty() || nx * ny > 50_000_000 {
        return Vec::new();
    }
    let centre = |i: usize, j: usize| [origin[0] + (i as f64 + 0.5) * cell, origin[1] + (j as f64 + 0.5) * cell];
    let mut blocked = vec![false; nx * ny];
    let reach = THICKEN + 0.75 * cell;
    for s in walls.iter().chain(doors) {
        let lo = [s[0][0].min(s[1][0]) - reach, s[0][1].min(s[1][1]) - reach];
        let hi = [s[0][0].max(s[1][0]) + reach, s[0][1].max(s[1][1]) + reach];
        let (i0, j0) = (
            ((lo[0] - origin[0]) / cell).floor().max(0.0) as usize,
            ((lo[1] - origin[1]) / cell).floor().max(0.0) as usize,
        );
        let (i1, j1) = (
            (((hi[0] - origin[0]) / cell).ceil().max(0.0) as usize).min(nx - 1),
            (((hi[1] - origin[1]) / cell).ceil().max(0.0) as usize).min(ny - 1),
        );
        for j in j0..=j1 {
            for i in i0..=i1 {
                if distance_to_segment(centre(i, j), s) <= reach {
                    blocked[j * nx + i] = true;
                }
            }
        }
    }
    let (u, v) = frame(walls);
    let mut seen = blocked.clone();
    let mut rooms = Vec::new();
    for start in 0..nx * ny {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let mut region = vec![start];
        let (mut k, mut border) = (0, false);
        while k < region.len() {
            let (i, j) = (region[k] % nx, region[k] / nx);
            k += 1;
            border |= i == 0 || j == 0 || i == nx - 1 || j == ny - 1;
            let next = [(i.wrapping_sub(1), j), (i + 1, j), (i, j.wrapping_sub(1)), (i, j + 1)];
            for (a, b) in next {
                if a < nx && b < ny && !seen[b * nx + a] {
                    seen[b * nx + a] = true;
                    region.push(b * nx + a);
                }
            }
        }
        if border {
            continue; // outside the building
        }
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for &c in &region {
            let p = centre(c % nx, c / nx);
            let q = [p[0] * u[0] + p[1] * u[1], p[0] * v[0] + p[1] * v[1]];
            (lo, hi) = ([lo[0].min(q[0]), lo[1].min(q[1])], [hi[0].max(q[0]), hi[1].max(q[1])]);
        }
        let area = region.len() as f64 * cell * cell;
        let rect = (hi[0] - lo[0] + cell) * (hi[1] - lo[1] + cell);
        if area < MIN_AREA || area < MIN_FILL * rect {
            continue;
        }
        // Back out to the wall lines: the thickening and half a cell.
        let grow = THICKEN + 0.5 * cell;
        let (lo, hi) = ([lo[0] - grow, lo[1] - grow], [hi[0] + grow, hi[1] + grow]);
        let unframe = |q: [f64; 2]| [q[0] * u[0] + q[1] * v[0], q[0] * u[1] + q[1] * v[1]];
        rooms.push([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]], lo].map(unframe).to_vec());
    }
    rooms
}

/// The level's main directions: the length-weighted mean wall angle modulo 90 degrees.
fn frame(walls: &[[Point2; 2]]) -> ([f64; 2], [f64; 2]) {
    let (mut c, mut s) = (0.0, 0.0);
    for w in walls {
        let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
        let (len, a) = (dx.hypot(dy), dy.atan2(dx));
        c += len * (4.0 * a).cos();
        s += len * (4.0 * a).sin();
    }
    let a = s.atan2(c) / 4.0;
    ([a.cos(), a.sin()], [-a.sin(), a.cos()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_rooms_and_a_door_between_them() {
        // A 6 x 4 box split at x = 3 by a wall with a door from y = 1 to 2.
        let walls = [
            [[0.0, 0.0], [6.0, 0.0]],
            [[6.0, 0.0], [6.0, 4.0]],
            [[6.0, 4.0], [0.0, 4.0]],
            [[0.0, 4.0], [0.0, 0.0]],
            [[3.0, 0.0], [3.0, 1.0]],
            [[3.0, 2.0], [3.0, 4.0]],
        ];
        let doors = [[[3.0, 1.0], [3.0, 2.0]]];
        let mut rooms = rectangular_rooms(&walls, &doors, [-1.0, -1.0], [8.0, 6.0], 0.1);
        rooms.sort_by(|a, b| a[0][0].total_cmp(&b[0][0]));
        assert_eq!(rooms.len(), 2, "{rooms:?}");
        for (room, x0) in rooms.iter().zip([0.0, 3.0]) {
            let xs: Vec<f64> = room.iter().map(|p| p[0]).collect();
            let ys: Vec<f64> = room.iter().map(|p| p[1]).collect();
            let (lo, hi) = (
                xs.iter().cloned().fold(f64::MAX, f64::min),
                xs.iter().cloned().fold(f64::MIN, f64::max),
            );
            assert!((lo - x0).abs() < 0.1 && (hi - x0 - 3.0).abs() < 0.1, "x {lo}..{hi}");
            let (lo, hi) = (
                ys.iter().cloned().fold(f64::MAX, f64::min),
                ys.iter().cloned().fold(f64::MIN, f64::max),
            );
            assert!(lo.abs() < 0.1 && (hi - 4.0).abs() < 0.1, "y {lo}..{hi}");
        }
        // Without the door line the two are one region, which still fills 95 % of the box.
        let one = rectangular_rooms(&walls, &[], [-1.0, -1.0], [8.0, 6.0], 0.1);
        assert_eq!(one.len(), 1);
    }
}
