//! A wall segment: the regression line of its points (moments kept so segments can merge)
//! and its extent along the line, in grid-relative metres.

use crate::pca::{Line, Moments};

#[derive(Clone, Copy, Debug)]
pub struct Segment {
    pub m: Moments,
    pub c: [f64; 2],
    pub dir: [f64; 2],
    pub t0: f64,
    pub t1: f64,
    /// Ends that are door jambs: corners must not move them.
    pub fixed: [bool; 2],
}

pub fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

pub fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// Distance from `p` to the segment `s` (to its nearer end beyond the ends).
pub fn distance_to_segment(p: [f64; 2], s: &[[f64; 2]; 2]) -> f64 {
    let (d, q) = ([s[1][0] - s[0][0], s[1][1] - s[0][1]], [p[0] - s[0][0], p[1] - s[0][1]]);
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        ((q[0] * d[0] + q[1] * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (q[0] - t * d[0]).hypot(q[1] - t * d[1])
}

impl Segment {
    /// The segment on `line` spanning the projections of `points`.
    pub fn fit(m: Moments, line: Line, points: impl IntoIterator<Item = [f64; 2]>) -> Segment {
        let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in points {
            let t = dot(sub(p, line.centroid), line.dir);
            t0 = t0.min(t);
            t1 = t1.max(t);
        }
        if t0 > t1 {
            (t0, t1) = (0.0, 0.0);
        }
        Segment {
            m,
            c: line.centroid,
            dir: line.dir,
            t0,
            t1,
            fixed: [false; 2],
        }
    }

    pub fn at(&self, t: f64) -> [f64; 2] {
        [self.c[0] + t * self.dir[0], self.c[1] + t * self.dir[1]]
    }

    pub fn a(&self) -> [f64; 2] {
        self.at(self.t0)
    }

    pub fn b(&self) -> [f64; 2] {
        self.at(self.t1)
    }

    /// End 0 (`a`) or 1 (`b`).
    pub fn end(&self, e: usize) -> [f64; 2] {
        if e == 0 { self.a() } else { self.b() }
    }

    pub fn length(&self) -> f64 {
        self.t1 - self.t0
    }

    pub fn angle(&self) -> f64 {
        self.dir[1].atan2(self.dir[0]).rem_euclid(std::f64::consts::PI)
    }

    /// Position of `p` along the line.
    pub fn project(&self, p: [f64; 2]) -> f64 {
        dot(sub(p, self.c), self.dir)
    }

    /// Distance of `p` from the (infinite) line.
    pub fn offset(&self, p: [f64; 2]) -> f64 {
        let d = sub(p, self.c);
        (d[0] * self.dir[1] - d[1] * self.dir[0]).abs()
    }

    /// Where the two (infinite) lines cross, if they are not parallel.
    pub fn intersect(&self, o: &Segment) -> Option<[f64; 2]> {
        let den = self.dir[0] * o.dir[1] - self.dir[1] * o.dir[0];
        if den.abs() < 1e-9 {
            return None;
        }
        let d = sub(o.c, self.c);
        let t = (d[0] * o.dir[1] - d[1] * o.dir[0]) / den;
        Some(self.at(t))
    }

    /// The two segments as one: the regression line of all their points over both extents.
    /// Each new end keeps the door-jamb flag of the old end it comes from.
    pub fn merged(&self, o: &Segment) -> Segment {
        let mut m = self.m;
        m.merge(&o.m);
        let Some(line) = m.line() else { return *self };
        let ends = [
            (self.a(), self.fixed[0]),
            (self.b(), self.fixed[1]),
            (o.a(), o.fixed[0]),
            (o.b(), o.fixed[1]),
        ];
        let mut s = Segment::fit(m, line, ends.map(|e| e.0));
        for (k, t) in [s.t0, s.t1].into_iter().enumerate() {
            let p = s.at(t);
            let nearest = ends.iter().min_by(|a, b| dist2(a.0, p).total_cmp(&dist2(b.0, p)));
            s.fixed[k] = nearest.is_some_and(|e| e.1);
        }
        s
    }
}
