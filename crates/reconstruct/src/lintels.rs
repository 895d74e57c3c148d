//! Doors marked by their lintel: a run of cells that hold points from door height up to the
//! ceiling and none below it. The gap search of [`crate::doors`] needs a wall piece on both
//! sides of the opening; beside a glass wall (not scanned), next to a corner with a stub too
//! short to be found, or for an opening wider than a door leaf (an entrance, a double door),
//! one side is missing, but the wall above the door is still there.
//!
//! A lintel door cuts the walls in line with it and fixes their ends as jambs; [`close_stubs`]
//! later draws the short wall from a jamb to a corner that the scan could not resolve.

use crate::Config;
use crate::doors::Door;
use crate::grid::{LevelGrid, height_share};
use crate::pca::{Moments, angle_between};
use crate::segment::{Segment, dot, sub};

/// Widest opening under a lintel, metres (a double door, an entrance).
pub const WIDEST_OPENING: f64 = 2.2;
/// A jamb this close to a segment end in line with the door is that end, metres.
const JAMB_SNAP: f64 = 0.35;

/// Cells with points of their own whose 3x3 profile has the top of the storey (door height to
/// 0.2 m under the ceiling) filled and the height from 0.2 m to door height empty.
fn lintel_cells(grid: &LevelGrid, wall: &[bool], cfg: &Config) -> Vec<bool> {
    let h = grid.span.ceiling - grid.span.floor;
    let top = (cfg.door_height + 0.1, h - 0.2);
    let mut out = vec![false; grid.cells.len()];
    if top.1 - top.0 < 0.2 {
        return out; // a storey too low to hold a lintel above door height
    }
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let k = j * grid.nx + i;
            if wall[k] || grid.cells[k].m.n < 1.0 {
                continue;
            }
            let (mut bits, mut n) = (0u64, 0.0);
            for nj in j.saturating_sub(1)..=(j + 1).min(grid.ny - 1) {
                for ni in i.saturating_sub(1)..=(i + 1).min(grid.nx - 1) {
                    bits |= grid.at(ni, nj).heights;
                    n += grid.at(ni, nj).m.n;
                }
            }
            out[k] = n >= 4.0
                && height_share(bits, top.0, top.1) >= 0.75
                && height_share(bits, 0.2, cfg.door_height - 0.1) <= 0.15;
        }
    }
    out
}

/// Groups of marked cells, a cell joining when it is within two cells of a member (a sparse
/// scan leaves holes in a lintel).
fn groups(grid: &LevelGrid, marked: &[bool]) -> Vec<Vec<usize>> {
    let mut seen = vec![false; marked.len()];
    let mut out = Vec::new();
    for start in 0..marked.len() {
        if !marked[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        let mut members = vec![start];
        let mut k = 0;
        while k < members.len() {
            let (i, j) = ((members[k] % grid.nx) as isize, (members[k] / grid.nx) as isize);
            k += 1;
            for (di, dj) in (-2..=2).flat_map(|dj| (-2..=2).map(move |di| (di, dj))) {
                let (a, b) = (i + di, j + dj);
                if a < 0 || b < 0 || a as usize >= grid.nx || b as usize >= grid.ny {
                    continue;
                }
                let n = b as usize * grid.nx + a as usize;
                if marked[n] && !seen[n] {
                    seen[n] = true;
                    members.push(n);
                }
            }
        }
        out.push(members);
    }
    out
}

/// Is `s` in line with the line through `c` along `dir`?
fn in_line(s: &Segment, c: [f64; 2], dir: [f64; 2], cfg: &Config) -> bool {
    let probe = Segment { c, dir, ..*s };
    angle_between(s.angle(), probe.angle()) <= 5f64.to_radians() && s.offset(c) <= cfg.collinear_tolerance
}

/// Finds the doors under lintels that no door in `known` (found or given) already explains,
/// cuts the walls in line with each, and returns them.
pub fn detect(segs: &mut Vec<Segment>, known: &[Door], grid: &LevelGrid, wall: &[bool], cfg: &Config) -> Vec<Door> {
    let marked = lintel_cells(grid, wall, cfg);
    let mut doors: Vec<Door> = Vec::new();
    for g in groups(grid, &marked) {
        let mut m = Moments::default();
        g.iter().for_each(|&k| m.merge(&grid.cells[k].m));
        let Some(line) = m.line() else { continue };
        if line.rho() > 0.25 {
            continue; // a patch (stair treads, a shelf), not a lintel
        }
        // A lintel belongs to a wall: one found in line with it gives the accurate line. (Stair
        // treads high over the floor are in line with none.)
        let Some(host) = segs.iter().find(|s| in_line(s, line.centroid, line.dir, cfg)).copied() else {
            continue;
        };
        let (c, dir) = (host.c, host.dir);
        let normal = [-dir[1], dir[0]];
        let (mut t0, mut t1, mut w) = (f64::INFINITY, f64::NEG_INFINITY, 0f64);
        for &k in &g {
            let b = grid.cells[k].bbox.map(f64::from);
            for p in [[b[0], b[1]], [b[2], b[3]], [b[0], b[3]], [b[2], b[1]]] {
                let t = dot(sub(p, c), dir);
                (t0, t1) = (t0.min(t), t1.max(t));
                w = w.max(dot(sub(p, c), normal).abs());
            }
        }
        if w > cfg.wall_thickness + grid.cell {
            continue;
        }
        // The cells next to a jamb see the wall below in their 3x3 profile: the opening is a cell
        // wider at each end, or reaches the end of a wall in line within `JAMB_SNAP`.
        let ends_in_line: Vec<f64> = segs
            .iter()
            .filter(|s| in_line(s, c, dir, cfg))
            .flat_map(|s| [s.a(), s.b()])
            .map(|p| dot(sub(p, c), dir))
            .collect();
        let snap = |t: f64, outward: f64| {
            ends_in_line
                .iter()
                .copied()
                .filter(|&e| (e - t) * outward >= -grid.cell && (e - t) * outward <= JAMB_SNAP)
                .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
                .unwrap_or(t + outward * grid.cell)
        };
        let (ta, tb) = (snap(t0, -1.0), snap(t1, 1.0));
        let width = tb - ta;
        if width < cfg.door_width.0 - 0.1 || width > WIDEST_OPENING {
            continue;
        }
        let at = |t: f64| [c[0] + t * dir[0], c[1] + t * dir[1]];
        // A door is walked through: a wall hidden behind a cupboard has the cupboard in front.
        let inner = ((width - 0.2) / grid.cell).floor().max(0.0) as usize;
        if !(0..=inner).all(|k| crate::doors::clear(grid, at(ta), dir, 0.1 + k as f64 * grid.cell, cfg)) {
            continue;
        }
        let door = Door {
            a: at(ta),
            b: at(tb),
            from_operator: false,
        };
        let centre = door.centre();
        let near = |d: &Door| (d.centre()[0] - centre[0]).hypot(d.centre()[1] - centre[1]) < 0.5;
        if known.iter().chain(&doors).any(near) {
            continue;
        }
        cut(segs, c, dir, ta, tb, cfg);
        doors.push(door);
    }
    doors
}

/// Removes `ta..tb` along the line through `c` from the segments in line with it; the
/// remaining pieces get fixed ends (jambs) there.
fn cut(segs: &mut Vec<Segment>, c: [f64; 2], dir: [f64; 2], ta: f64, tb: f64, cfg: &Config) {
    let mut out = Vec::with_capacity(segs.len() + 1);
    for s in segs.drain(..) {
        if !in_line(&s, c, dir, cfg) {
            out.push(s);
            continue;
        }
        // The door's ends in the segment's own parameter.
        let (u0, u1) = {
            let (p, q) = (
                s.project([c[0] + ta * dir[0], c[1] + ta * dir[1]]),
                s.project([c[0] + tb * dir[0], c[1] + tb * dir[1]]),
            );
            (p.min(q), p.max(q))
        };
        if u1 <= s.t0 + 0.05 || u0 >= s.t1 - 0.05 {
            // Untouched, or touching at a jamb: that end is the jamb.
            let mut s = s;
            if (s.t1 - u0).abs() <= 0.05 {
                s.fixed[1] = true;
            }
            if (u1 - s.t0).abs() <= 0.05 {
                s.fixed[0] = true;
            }
            out.push(s);
            continue;
        }
        if u0 - s.t0 >= 0.1 {
            out.push(Segment {
                t1: u0,
                fixed: [s.fixed[0], true],
                ..s
            });
        }
        if s.t1 - u1 >= 0.1 {
            out.push(Segment {
                t0: u1,
                fixed: [true, s.fixed[1]],
                ..s
            });
        }
    }
    *segs = out;
}

/// Gives every door jamb that is no wall end a wall to stand on: the stub to a wall crossing
/// the door's line within `reach` beyond it (seen only from a room not scanned, or too short to
/// be found); else the piece up to the end of a wall in line within `reach` (a glass pane
/// beside the door); else a door frame of 0.15 m (glass on that side as far as the scan shows).
/// Run after the corners are intersected.
pub fn close_stubs(segs: &mut Vec<Segment>, doors: &[Door], reach: f64, cfg: &Config) {
    let mut stubs = Vec::new();
    for d in doors.iter().filter(|d| !d.from_operator) {
        for (jamb, other) in [(d.a, d.b), (d.b, d.a)] {
            let touches = segs.iter().any(|s| {
                [s.a(), s.b()]
                    .iter()
                    .any(|e| (e[0] - jamb[0]).hypot(e[1] - jamb[1]) <= 0.15)
            });
            if touches {
                continue;
            }
            let len = (jamb[0] - other[0]).hypot(jamb[1] - other[1]).max(1e-9);
            let out_dir = [(jamb[0] - other[0]) / len, (jamb[1] - other[1]) / len];
            let probe = line_segment(jamb, [jamb[0] + out_dir[0], jamb[1] + out_dir[1]]);
            let crossing = segs
                .iter()
                .filter(|s| angle_between(s.angle(), probe.angle()) >= 30f64.to_radians())
                .filter_map(|s| {
                    let x = probe.intersect(s)?;
                    let (t, u) = (probe.project(x), s.project(x));
                    (t > 0.05 && t <= reach && u >= s.t0 - 0.15 && u <= s.t1 + 0.15).then_some(t)
                })
                .min_by(f64::total_cmp);
            let in_line_end = segs
                .iter()
                .filter(|s| in_line(s, jamb, out_dir, cfg))
                .flat_map(|s| [s.a(), s.b()])
                .map(|e| probe.project(e))
                .filter(|&t| t > 0.05 && t <= reach)
                .min_by(f64::total_cmp);
            let t = crossing.or(in_line_end).unwrap_or(0.15);
            let mut stub = line_segment(jamb, probe.at(t));
            stub.fixed[0] = true;
            stubs.push(stub);
        }
    }
    segs.extend(stubs);
}

/// A segment from `a` to `b` with the moments of points every 5 cm along it (so that it can
/// merge with others like a fitted one).
fn line_segment(a: [f64; 2], b: [f64; 2]) -> Segment {
    let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(1e-9);
    let dir = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
    let mut m = Moments::default();
    let n = (len / 0.05).ceil().max(1.0) as usize;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        m.add(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
    }
    Segment {
        m,
        c: a,
        dir,
        t0: 0.0,
        t1: len,
        fixed: [false; 2],
    }
}
