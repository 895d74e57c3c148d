//! Placing a wing's local drawing in the building: a wing is drawn along its own x axis (its
//! length) with y across it, and a frame turns it by a multiple of 90 degrees (optionally mirrored,
//! for the band on the far side of the corridor) and moves it into place.

use floorplan::Point2;

/// An axis-aligned rectangle, world metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub min: Point2,
    pub max: Point2,
}

impl Rect {
    /// The rectangle spanned by two corners in any order.
    pub fn spanning(a: Point2, b: Point2) -> Rect {
        Rect {
            min: [a[0].min(b[0]), a[1].min(b[1])],
            max: [a[0].max(b[0]), a[1].max(b[1])],
        }
    }

    /// A closed ring, counter-clockwise.
    pub fn ring(&self) -> Vec<Point2> {
        crate::building::rect(self.min[0], self.min[1], self.max[0], self.max[1])
    }

    pub fn centre(&self) -> Point2 {
        [0.5 * (self.min[0] + self.max[0]), 0.5 * (self.min[1] + self.max[1])]
    }

    /// Grown by `by` on every side.
    pub fn inflated(&self, by: f64) -> Rect {
        Rect {
            min: [self.min[0] - by, self.min[1] - by],
            max: [self.max[0] + by, self.max[1] + by],
        }
    }

    pub fn contains(&self, p: Point2) -> bool {
        p[0] >= self.min[0] && p[0] <= self.max[0] && p[1] >= self.min[1] && p[1] <= self.max[1]
    }

    /// Does the segment a-b pass through the rectangle's interior (Liang-Barsky clipping)?
    pub fn hit_by(&self, a: Point2, b: Point2) -> bool {
        let d = [b[0] - a[0], b[1] - a[1]];
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for k in 0..2 {
            for (p, q) in [(-d[k], a[k] - self.min[k]), (d[k], self.max[k] - a[k])] {
                if p.abs() < 1e-12 {
                    if q < 0.0 {
                        return false;
                    }
                } else {
                    let r = q / p;
                    if p < 0.0 {
                        t0 = t0.max(r);
                    } else {
                        t1 = t1.min(r);
                    }
                }
            }
        }
        t0 < t1
    }
}

/// World = origin + x u + y v, with u and v unit axis vectors (v is u turned left, or right when
/// mirrored).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub origin: Point2,
    pub u: Point2,
    pub v: Point2,
}

impl Frame {
    /// A frame whose x axis points along `u` (a unit axis vector) and y axis to its left.
    pub fn along(origin: Point2, u: Point2) -> Frame {
        Frame {
            origin,
            u,
            v: [-u[1], u[0]],
        }
    }

    pub fn at(&self, p: Point2) -> Point2 {
        [
            self.origin[0] + p[0] * self.u[0] + p[1] * self.v[0],
            self.origin[1] + p[0] * self.u[1] + p[1] * self.v[1],
        ]
    }

    /// A local rectangle [x0, x1] x [y0, y1] in the world.
    pub fn rect(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> Rect {
        Rect::spanning(self.at([x0, y0]), self.at([x1, y1]))
    }

    /// The frame of a sub-drawing whose own x runs along this frame's x from `x0`, and whose own y
    /// runs away from the line y = `y0`, towards +y (`outward` = 1) or -y (`outward` = -1).
    pub fn band(&self, x0: f64, y0: f64, outward: f64) -> Frame {
        Frame {
            origin: self.at([x0, y0]),
            u: self.u,
            v: [self.v[0] * outward, self.v[1] * outward],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_turn_and_mirror() {
        let f = Frame::along([10.0, 0.0], [0.0, 1.0]);
        assert_eq!(f.at([2.0, 1.0]), [9.0, 2.0]);
        let b = f.band(1.0, 3.0, -1.0);
        assert_eq!(b.at([0.0, 1.0]), [8.0, 1.0]);
        let r = Rect::spanning([0.0, 0.0], [2.0, 1.0]);
        assert!(r.hit_by([-1.0, 0.5], [3.0, 0.5]));
        assert!(!r.hit_by([-1.0, 1.5], [3.0, 1.5]));
        assert!(!r.hit_by([-1.0, 0.5], [-0.1, 0.5]));
        assert!(r.hit_by([1.0, 0.5], [1.5, 0.6]), "inside");
    }
}
