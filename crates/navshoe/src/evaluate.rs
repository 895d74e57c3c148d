//! Error figures against ground truth: align the start pose, then measure.

/// A rotation about the start point by `yaw` plus a translation, mapping estimate to truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    pub yaw: f64,
    /// Reflect the estimate's y axis first (for a ground truth in a left-handed frame).
    pub mirror: bool,
    pub estimate_start: [f64; 2],
    pub truth_start: [f64; 2],
}

impl Alignment {
    /// Aligns the start points, and the heading by least squares over the first `fit` points
    /// (the start of the walk only: the rest of the path is not used to hide drift).
    pub fn start_pose(estimate: &[[f64; 2]], truth: &[[f64; 2]], fit: usize, mirror: bool) -> Alignment {
        let (e0, t0) = (estimate[0], truth[0]);
        let sign = if mirror { -1.0 } else { 1.0 };
        let (mut dot, mut cross) = (0.0, 0.0);
        for (e, t) in estimate.iter().zip(truth).take(fit) {
            let a = [e[0] - e0[0], sign * (e[1] - e0[1])];
            let b = [t[0] - t0[0], t[1] - t0[1]];
            dot += a[0] * b[0] + a[1] * b[1];
            cross += a[0] * b[1] - a[1] * b[0];
        }
        Alignment {
            yaw: cross.atan2(dot),
            mirror,
            estimate_start: e0,
            truth_start: t0,
        }
    }

    /// The estimate point in the truth frame.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        let sign = if self.mirror { -1.0 } else { 1.0 };
        let d = [p[0] - self.estimate_start[0], sign * (p[1] - self.estimate_start[1])];
        [
            self.truth_start[0] + c * d[0] - s * d[1],
            self.truth_start[1] + s * d[0] + c * d[1],
        ]
    }
}

/// Horizontal distances between paired points after alignment.
pub fn horizontal_errors(estimate: &[[f64; 2]], truth: &[[f64; 2]], a: &Alignment) -> Vec<f64> {
    estimate
        .iter()
        .zip(truth)
        .map(|(e, t)| {
            let e = a.apply(*e);
            ((e[0] - t[0]).powi(2) + (e[1] - t[1]).powi(2)).sqrt()
        })
        .collect()
}

/// Root mean square of a set of errors.
pub fn rms(errors: &[f64]) -> f64 {
    (errors.iter().map(|e| e * e).sum::<f64>() / errors.len().max(1) as f64).sqrt()
}

/// Length of a path in the horizontal plane.
pub fn horizontal_length(path: &[[f64; 2]]) -> f64 {
    path.windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_rotation_and_offset() {
        let truth: Vec<[f64; 2]> = (0..50).map(|i| [1.0 + i as f64 * 0.1, 2.0]).collect();
        // The estimate walks along +y from the origin: 90 degrees off, elsewhere.
        let estimate: Vec<[f64; 2]> = (0..50).map(|i| [0.0, i as f64 * 0.1]).collect();
        let a = Alignment::start_pose(&estimate, &truth, 20, false);
        assert!((a.yaw + std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!(rms(&horizontal_errors(&estimate, &truth, &a)) < 1e-9);
    }

    #[test]
    fn mirrored_alignment_undoes_a_reflection() {
        let truth: Vec<[f64; 2]> = (0..50).map(|i| [i as f64 * 0.1, (i as f64 * 0.2).sin()]).collect();
        let estimate: Vec<[f64; 2]> = truth.iter().map(|p| [p[0], -p[1]]).collect();
        let plain = Alignment::start_pose(&estimate, &truth, 50, false);
        let mirrored = Alignment::start_pose(&estimate, &truth, 50, true);
        assert!(rms(&horizontal_errors(&estimate, &truth, &mirrored)) < 1e-9);
        assert!(rms(&horizontal_errors(&estimate, &truth, &plain)) > 0.3);
    }
}
