//! Doors: gaps of door width (0.7-1.4 m) between two segments of one wall, where the cloud is
//! empty from the floor to door height; and doors given by the operator as points, which cut
//! the nearest wall. Door ends become fixed segment ends, so corners do not close them.

use crate::Config;
use crate::grid::LevelGrid;
use crate::contour::gaps;
use crate::segment::{Segment, sub};

/// A door line from jamb to jamb, grid-relative metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Door {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub from_operator: bool,
}

impl Door {
    pub fn centre(&self) -> [f64; 2] {
        [0.5 * (self.a[0] + self.b[0]), 0.5 * (self.a[1] + self.b[1])]
    }
}

/// True when the opening between `p` and `q` holds (almost) no points from the floor up to
/// door height, on the wall line and up to `CLEARANCE` on either side of it: a door is walked
/// through, while a wall hidden behind a cupboard has the cupboard in front of it.
fn open_to_door_height(grid: &LevelGrid, p: [f64; 2], q: [f64; 2], cfg: &Config) -> bool {
    let d = sub(q, p);
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let normal = [-d[1] / len, d[0] / len];
    // Stay a cell clear of the jambs (and of a wall meeting the door's end).
    let margin = 0.1 + grid.cell;
    let steps = ((len - 2.0 * margin) / (0.5 * grid.cell)).floor().max(0.0) as usize;
    (0..=steps).all(|k| {
        let t = (margin + k as f64 * 0.5 * grid.cell) / len;
        CLEARANCE.iter().all(|off| {
            let x = p[0] + t * d[0] + off * normal[0] + grid.origin[0];
            let y = p[1] + t * d[1] + off * normal[1] + grid.origin[1];
            grid.index(x, y).is_none_or(|(i, j)| grid.at(i, j).height_share(0.2, cfg.door_height - 0.1) <= 0.25)
        })
    })
}

/// Offsets from the wall line, metres, at which a door opening must be clear.
const CLEARANCE: [f64; 7] = [0.0, -0.2, 0.2, -0.4, 0.4, -0.6, 0.6];

/// Finds the doors in the gaps of the level's walls and fixes their jamb ends.
pub fn detect(segs: &mut [Segment], grid: &LevelGrid, cfg: &Config) -> Vec<Door> {
    let mut doors = Vec::new();
    for g in gaps(segs, cfg.collinear_tolerance, cfg.door_width.0 - 0.05, cfg.door_width.1 + 0.05) {
        if segs[g.i].fixed[g.ei] || segs[g.j].fixed[g.ej] {
            continue;
        }
        let p = if g.ei == 0 { segs[g.i].a() } else { segs[g.i].b() };
        let q = if g.ej == 0 { segs[g.j].a() } else { segs[g.j].b() };
        if open_to_door_height(grid, p, q, cfg) {
            segs[g.i].fixed[g.ei] = true;
            segs[g.j].fixed[g.ej] = true;
            doors.push(Door { a: p, b: q, from_operator: false });
        }
    }
    doors
}

/// An operator's door at `p` (grid-relative) of width `width`: cuts the nearest wall within
/// 0.6 m, unless a door was already found there. Returns false when no wall is near.
pub fn add_operator_door(segs: &mut Vec<Segment>, doors: &mut Vec<Door>, p: [f64; 2], width: f64) -> bool {
    if doors.iter().any(|d| dist(d.centre(), p) < 0.6) {
        return true;
    }
    let nearest = segs
        .iter()
        .enumerate()
        .map(|(k, s)| (k, s.offset(p).hypot((s.project(p) - s.project(p).clamp(s.t0, s.t1)).abs())))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let Some((k, d)) = nearest else { return false };
    if d > 0.6 {
        return false;
    }
    let s = segs[k];
    let t = s.project(p).clamp(s.t0, s.t1);
    let (ta, tb) = (t - 0.5 * width, t + 0.5 * width);
    doors.push(Door { a: s.at(ta), b: s.at(tb), from_operator: true });
    segs.swap_remove(k);
    if ta - s.t0 >= 0.1 {
        segs.push(Segment { t1: ta, fixed: [s.fixed[0], true], ..s });
    }
    if s.t1 - tb >= 0.1 {
        segs.push(Segment { t0: tb, fixed: [true, s.fixed[1]], ..s });
    }
    true
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
