//! Plane geometry shared by the checks and by the prior pipeline's rasteriser.

use crate::Point2;

pub(super) fn sub(a: Point2, b: Point2) -> Point2 {
    [a[0] - b[0], a[1] - b[1]]
}

pub(super) fn cross(a: Point2, b: Point2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

pub(super) fn norm(a: Point2) -> f64 {
    a[0].hypot(a[1])
}

pub(super) fn dist(a: Point2, b: Point2) -> f64 {
    norm(sub(a, b))
}

/// The point where segments p0-p1 and q0-q1 cross (endpoints included), if they do and are not
/// parallel.
pub fn segment_intersection(p0: Point2, p1: Point2, q0: Point2, q1: Point2) -> Option<Point2> {
    let (d, e) = (sub(p1, p0), sub(q1, q0));
    let den = cross(d, e);
    if den.abs() < 1e-12 {
        return None;
    }
    let w = sub(q0, p0);
    let (t, u) = (cross(w, e) / den, cross(w, d) / den);
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)).then(|| [p0[0] + t * d[0], p0[1] + t * d[1]])
}

/// Distance from p to segment a-b.
pub fn distance_to_segment(p: Point2, a: Point2, b: Point2) -> f64 {
    let d = sub(b, a);
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2
    } else {
        0.0
    };
    let t = t.clamp(0.0, 1.0);
    dist(p, [a[0] + t * d[0], a[1] + t * d[1]])
}

/// Distance from p to a polyline (infinite for fewer than 2 points).
pub fn distance_to_polyline(p: Point2, line: &[Point2]) -> f64 {
    line.windows(2)
        .map(|s| distance_to_segment(p, s[0], s[1]))
        .fold(f64::INFINITY, f64::min)
}

/// Even-odd point-in-polygon test on a ring (closed or not).
pub fn point_in_ring(p: Point2, ring: &[Point2]) -> bool {
    let mut inside = false;
    let n = ring.len();
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
            inside = !inside;
        }
    }
    inside
}
