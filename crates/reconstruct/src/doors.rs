//! Doors: openings of door width (0.7-1.4 m) in the gaps between two segments of one wall,
//! where the cloud is empty from the floor to door height; and doors given by the operator as points, which cut
//! the nearest wall. Door ends become fixed segment ends, so corners do not close them.

use crate::Config;
use crate::contour::gaps;
use crate::grid::LevelGrid;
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

/// How far either side of the wall line a door opening must be clear, metres (a cupboard is
/// about half a metre deep).
const CLEARANCE: f64 = 0.8;

/// Is the spot `t` metres along `p`-`q` clear from 0.2 m to door height, on the wall line and
/// up to `CLEARANCE` either side (checked every grid cell)? A door is walked through; a wall hidden behind a cupboard has the
/// cupboard in front of it.
pub(crate) fn clear(grid: &LevelGrid, p: [f64; 2], dir: [f64; 2], t: f64, cfg: &Config) -> bool {
    let normal = [-dir[1], dir[0]];
    let n = (CLEARANCE / grid.cell).round() as i32;
    (-n..=n).all(|k| {
        let off = k as f64 * grid.cell;
        let x = p[0] + t * dir[0] + off * normal[0] + grid.origin[0];
        let y = p[1] + t * dir[1] + off * normal[1] + grid.origin[1];
        grid.index(x, y)
            .is_none_or(|(i, j)| grid.at(i, j).height_share(0.2, cfg.door_height - 0.1) <= 0.25)
    })
}

/// The widest clear run of door width along the gap `p`-`q`, as distances from `p`. A run
/// within 0.25 m of a gap end reaches that end (the jamb is the wall's end).
fn opening(grid: &LevelGrid, p: [f64; 2], q: [f64; 2], cfg: &Config) -> Option<(f64, f64)> {
    let d = sub(q, p);
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let dir = [d[0] / len, d[1] / len];
    let step = 0.5 * grid.cell;
    let n = (len / step).floor() as usize;
    let mut best: Option<(f64, f64)> = None;
    let mut run_start = None;
    for k in 0..=n + 1 {
        let t = k as f64 * step;
        let open = k <= n && clear(grid, p, dir, t, cfg);
        match (open, run_start) {
            (true, None) => run_start = Some(t),
            (false, Some(t0)) => {
                run_start = None;
                let (mut a, mut b) = (t0 - 0.5 * step, t - 0.5 * step);
                if a < 0.25 {
                    a = 0.0;
                }
                if len - b < 0.25 {
                    b = len;
                }
                let w = b - a;
                if w >= cfg.door_width.0 - 0.1 && w <= cfg.door_width.1 + 0.1 && best.is_none_or(|(x, y)| w > y - x) {
                    best = Some((a, b));
                }
            }
            _ => {}
        }
    }
    best
}

/// Finds the doors in the gaps (up to 3 m) of the level's walls. The walls on either side
/// are brought up to the jambs (a stub between a door and a junction is wall too), and the
/// jamb ends are fixed.
pub fn detect(segs: &mut [Segment], grid: &LevelGrid, cfg: &Config) -> Vec<Door> {
    let mut doors = Vec::new();
    for g in gaps(segs, cfg.collinear_tolerance, cfg.door_width.0 - 0.1, 3.0) {
        if segs[g.i].fixed[g.ei] || segs[g.j].fixed[g.ej] {
            continue;
        }
        let (p, q) = (segs[g.i].end(g.ei), segs[g.j].end(g.ej));
        let Some((a, b)) = opening(grid, p, q, cfg) else {
            continue;
        };
        let d = sub(q, p);
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let (ja, jb) = (
            [p[0] + a / len * d[0], p[1] + a / len * d[1]],
            [p[0] + b / len * d[0], p[1] + b / len * d[1]],
        );
        for (k, e, jamb) in [(g.i, g.ei, ja), (g.j, g.ej, jb)] {
            let t = segs[k].project(jamb);
            if e == 0 {
                segs[k].t0 = t
            } else {
                segs[k].t1 = t
            }
            segs[k].fixed[e] = true;
        }
        doors.push(Door {
            a: ja,
            b: jb,
            from_operator: false,
        });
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
        .map(|(k, s)| {
            (
                k,
                s.offset(p).hypot((s.project(p) - s.project(p).clamp(s.t0, s.t1)).abs()),
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let Some((k, d)) = nearest else { return false };
    if d > 0.6 {
        return false;
    }
    let s = segs[k];
    let t = s.project(p).clamp(s.t0, s.t1);
    let (ta, tb) = (t - 0.5 * width, t + 0.5 * width);
    doors.push(Door {
        a: s.at(ta),
        b: s.at(tb),
        from_operator: true,
    });
    segs.swap_remove(k);
    if ta - s.t0 >= 0.1 {
        segs.push(Segment {
            t1: ta,
            fixed: [s.fixed[0], true],
            ..s
        });
    }
    if s.t1 - tb >= 0.1 {
        segs.push(Segment {
            t0: tb,
            fixed: [true, s.fixed[1]],
            ..s
        });
    }
    true
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
