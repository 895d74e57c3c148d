//! From wall fragments to contours: fragments of one wall are merged (the two faces of a wall
//! scanned from both sides, or pieces split by a short occlusion), then segments whose ends are
//! close are intersected (the paper: "intersected if their endpoints are locally adjacent"),
//! so that corners close and the walls form contours.

use crate::Config;
use crate::grid::LevelGrid;
use crate::pca::angle_between;
use crate::segment::{Segment, sub};

/// Merges fragments of the same wall until none are left to merge.
pub fn merge_collinear(mut segs: Vec<Segment>, cfg: &Config) -> Vec<Segment> {
    let max_angle = 5f64.to_radians();
    loop {
        let mut merged = None;
        'search: for i in 0..segs.len() {
            for j in i + 1..segs.len() {
                if angle_between(segs[i].angle(), segs[j].angle()) <= max_angle && same_wall(&segs[i], &segs[j], cfg) {
                    merged = Some((i, j));
                    break 'search;
                }
            }
        }
        let Some((i, j)) = merged else { return segs };
        let m = segs[i].merged(&segs[j]);
        segs[i] = m;
        segs.swap_remove(j);
    }
}

/// Two parallel fragments are one wall when they overlap along it within a wall's thickness
/// (two faces), or when they are in line with a gap shorter than the narrowest door.
fn same_wall(a: &Segment, b: &Segment, cfg: &Config) -> bool {
    let (s0, s1) = (a.project(b.a()), a.project(b.b()));
    let (s0, s1) = (s0.min(s1), s0.max(s1));
    let overlap = a.t1.min(s1) - a.t0.max(s0);
    let off = a.offset(b.a()).max(a.offset(b.b()));
    if overlap > 0.0 {
        off <= cfg.wall_thickness
    } else {
        off <= cfg.collinear_tolerance && -overlap < cfg.door_width.0 - 0.05
    }
}

/// Moves each segment end to the nearest crossing with another segment's line that lies
/// within `snap` of the end and within the other segment (or `snap` past its ends).
pub fn intersect_ends(segs: &mut [Segment], snap: f64) {
    let min_angle = 30f64.to_radians();
    let mut moves = Vec::new();
    for (i, s) in segs.iter().enumerate() {
        for end in [0, 1] {
            if s.fixed[end] {
                continue;
            }
            let t_end = if end == 0 { s.t0 } else { s.t1 };
            let mid = 0.5 * (s.t0 + s.t1);
            let mut best: Option<(f64, f64)> = None;
            for (j, o) in segs.iter().enumerate() {
                if i == j || angle_between(s.angle(), o.angle()) < min_angle {
                    continue;
                }
                let Some(x) = s.intersect(o) else { continue };
                let t = s.project(x);
                let on_this_side = if end == 0 { t < mid } else { t > mid };
                let u = o.project(x);
                if on_this_side && (t - t_end).abs() <= snap && u >= o.t0 - snap && u <= o.t1 + snap {
                    let d = (t - t_end).abs();
                    if best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, t));
                    }
                }
            }
            if let Some((_, t)) = best {
                moves.push((i, end, t));
            }
        }
    }
    for (i, end, t) in moves {
        if end == 0 { segs[i].t0 = t } else { segs[i].t1 = t }
    }
}

/// A gap between the end `ei` of segment `i` and the end `ej` of segment `j` (0: `a`, 1: `b`).
pub struct Gap {
    pub i: usize,
    pub ei: usize,
    pub j: usize,
    pub ej: usize,
    pub width: f64,
}

/// Gaps `wmin..=wmax` wide between in-line segments (within `tolerance` of each other's
/// line), narrowest first.
pub fn gaps(segs: &[Segment], tolerance: f64, wmin: f64, wmax: f64) -> Vec<Gap> {
    let mut out = Vec::new();
    for i in 0..segs.len() {
        for j in 0..segs.len() {
            let (s, o) = (&segs[i], &segs[j]);
            if i == j
                || angle_between(s.angle(), o.angle()) > 5f64.to_radians()
                || s.offset(o.a()).max(s.offset(o.b())) > tolerance
            {
                continue;
            }
            // The gap beyond each end of s to o's nearer end.
            let (u0, u1) = (s.project(o.a()), s.project(o.b()));
            let beyond_t1 = if u0 < u1 { (u0 - s.t1, 0) } else { (u1 - s.t1, 1) };
            let before_t0 = if u0 > u1 { (s.t0 - u0, 0) } else { (s.t0 - u1, 1) };
            for (ei, (width, ej)) in [(1, beyond_t1), (0, before_t0)] {
                if width >= wmin && width <= wmax {
                    out.push(Gap { i, ei, j, ej, width });
                }
            }
        }
    }
    out.sort_by(|a, b| a.width.total_cmp(&b.width));
    out
}

/// Closes gaps (`min_width` to 3 m) where the wall was hidden below but is seen above: every cell on
/// the wall line holds points in the top of the storey (a cupboard stood in front of it).
/// Door jambs (fixed ends) stay open.
pub fn bridge_occluded(mut segs: Vec<Segment>, grid: &LevelGrid, cfg: &Config, min_width: f64) -> Vec<Segment> {
    let h = grid.span.ceiling - grid.span.floor;
    let top = ((h - 0.9).max(0.3), (h - 0.3).max(0.6));
    loop {
        let found = gaps(&segs, cfg.collinear_tolerance, min_width, 3.0)
            .into_iter()
            .find(|g| {
                let (p, q) = (segs[g.i].end(g.ei), segs[g.j].end(g.ej));
                !segs[g.i].fixed[g.ei] && !segs[g.j].fixed[g.ej] && seen_above(grid, p, q, top)
            });
        let Some(g) = found else { return segs };
        let m = segs[g.i].merged(&segs[g.j]);
        let (i, j) = (g.i.min(g.j), g.i.max(g.j));
        segs[i] = m;
        segs.swap_remove(j);
    }
}

/// Every cell along `p`-`q` on the wall line holds points in the height band `top`.
fn seen_above(grid: &LevelGrid, p: [f64; 2], q: [f64; 2], top: (f64, f64)) -> bool {
    let d = sub(q, p);
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let steps = (len / (0.5 * grid.cell)).ceil() as usize;
    (0..=steps).all(|k| {
        let t = k as f64 / steps.max(1) as f64;
        let (x, y) = (p[0] + t * d[0] + grid.origin[0], p[1] + t * d[1] + grid.origin[1]);
        grid.index(x, y)
            .is_some_and(|(i, j)| grid.at(i, j).height_share(top.0, top.1) >= 0.3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pca::Moments;

    fn seg(a: [f64; 2], b: [f64; 2]) -> Segment {
        let mut m = Moments::default();
        for k in 0..=20 {
            let t = k as f64 / 20.0;
            m.add(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
        }
        Segment::fit(m, m.line().unwrap(), [a, b])
    }

    #[test]
    fn an_l_corner_closes_and_a_t_stem_reaches_the_wall() {
        let mut s = vec![
            seg([0.0, 0.0], [3.7, 0.0]),
            seg([4.0, 0.3], [4.0, 5.0]),
            seg([2.0, 0.4], [2.0, 3.0]),
        ];
        intersect_ends(&mut s, 0.6);
        let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).abs() < 1e-6 && (p[1] - q[1]).abs() < 1e-6;
        assert!(close(s[0].b(), [4.0, 0.0]) || close(s[0].a(), [4.0, 0.0]));
        assert!(close(s[1].a(), [4.0, 0.0]) || close(s[1].b(), [4.0, 0.0]));
        assert!(
            close(s[2].a(), [2.0, 0.0]) || close(s[2].b(), [2.0, 0.0]),
            "T stem extended: {:?} {:?}",
            s[2].a(),
            s[2].b()
        );
        assert!((s[0].length() - 4.0).abs() < 1e-6, "the through wall keeps its start");
    }

    #[test]
    fn two_faces_merge_to_the_centre_and_door_gaps_stay_open() {
        let cfg = Config::default();
        let faces = merge_collinear(vec![seg([0.0, 0.1], [5.0, 0.1]), seg([0.0, -0.1], [5.0, -0.1])], &cfg);
        assert_eq!(faces.len(), 1);
        assert!(faces[0].offset([2.0, 0.0]) < 1e-9);
        let occluded = merge_collinear(vec![seg([0.0, 0.0], [2.0, 0.0]), seg([2.4, 0.0], [5.0, 0.0])], &cfg);
        assert_eq!(occluded.len(), 1);
        let door = merge_collinear(vec![seg([0.0, 0.0], [2.0, 0.0]), seg([2.9, 0.0], [5.0, 0.0])], &cfg);
        assert_eq!(door.len(), 2);
    }
}
