//! Second moments of a 2D point set and the PCA line through it (the paper's section 2.3): the
//! eigenvector of the largest eigenvalue of the 2x2 covariance is the line direction, and
//! rho = sigma_min / sigma_max (square roots of the eigenvalues) says how line-like the set is.
//! Moments add, so a group's regression line comes from its cells' sums without the points.

/// Sums of a point set, relative to a fixed origin (the grid's) for precision.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    pub n: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
}

/// A fitted line: a point on it, its unit direction and its confidence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub centroid: [f64; 2],
    pub dir: [f64; 2],
    pub sigma_min: f64,
    pub sigma_max: f64,
}

impl Line {
    /// sigma_min / sigma_max: 0 for points on a line, 1 for an isotropic blob.
    pub fn rho(&self) -> f64 {
        if self.sigma_max > 0.0 {
            self.sigma_min / self.sigma_max
        } else {
            1.0
        }
    }

    /// Direction as an angle in [0, pi): a line has no sense of travel.
    pub fn angle(&self) -> f64 {
        self.dir[1].atan2(self.dir[0]).rem_euclid(std::f64::consts::PI)
    }
}

impl Moments {
    pub fn add(&mut self, x: f64, y: f64) {
        self.n += 1.0;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.sxy += x * y;
        self.syy += y * y;
    }

    pub fn merge(&mut self, o: &Moments) {
        self.n += o.n;
        self.sx += o.sx;
        self.sy += o.sy;
        self.sxx += o.sxx;
        self.sxy += o.sxy;
        self.syy += o.syy;
    }

    /// The PCA line, or `None` for fewer than three points.
    pub fn line(&self) -> Option<Line> {
        if self.n < 3.0 {
            return None;
        }
        let (mx, my) = (self.sx / self.n, self.sy / self.n);
        let cxx = (self.sxx / self.n - mx * mx).max(0.0);
        let cyy = (self.syy / self.n - my * my).max(0.0);
        let cxy = self.sxy / self.n - mx * my;
        // Eigenvalues of [[cxx, cxy], [cxy, cyy]] in closed form.
        let half_trace = 0.5 * (cxx + cyy);
        let disc = (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt();
        let (l_max, l_min) = (half_trace + disc, (half_trace - disc).max(0.0));
        let theta = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
        Some(Line {
            centroid: [mx, my],
            dir: [theta.cos(), theta.sin()],
            sigma_min: l_min.sqrt(),
            sigma_max: l_max.sqrt(),
        })
    }
}

/// Smallest angle between two undirected line angles, radians in [0, pi/2].
pub fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::PI);
    d.min(std::f64::consts::PI - d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_on_a_slanted_line_give_its_direction_and_rho_zero() {
        let mut m = Moments::default();
        for i in 0..50 {
            let t = i as f64 * 0.1;
            m.add(1.0 + t * 0.6, 2.0 + t * 0.8);
        }
        let l = m.line().unwrap();
        assert!((l.angle() - 0.8f64.atan2(0.6)).abs() < 1e-9);
        assert!(l.rho() < 1e-6);
        assert!((l.centroid[0] - (1.0 + 2.45 * 0.6)).abs() < 1e-9);
    }

    #[test]
    fn a_square_of_points_is_isotropic() {
        let mut m = Moments::default();
        for i in 0..10 {
            for j in 0..10 {
                m.add(i as f64, j as f64);
            }
        }
        assert!((m.line().unwrap().rho() - 1.0).abs() < 1e-9);
        assert!((angle_between(0.05, std::f64::consts::PI - 0.05) - 0.1).abs() < 1e-12);
    }
}
