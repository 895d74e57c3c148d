//! The 15-state error-state Kalman filter: covariance of the errors of the strapdown solution.
//!
//! Error state `dx = [dp, dv, dtheta, dba, dbg]` (navigation frame; the attitude error is
//! left-multiplicative, `C = (I + [dtheta x]) C_hat`). Between samples
//! `dp' = dv`, `dv' = -[f x] dtheta - C dba`, `dtheta' = -C dbg`, biases are random walks.
//! `F = I + dt A` is sparse, so `F P F^T` is two block-row passes (about 1,100 flops, not
//! 2 x 3,375 for dense products). Every pseudo-measurement observes a single state, so each
//! update is a scalar one (no matrix inverse).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

pub type Covariance = SMatrix<f64, 15, 15>;
pub type ErrorState = SVector<f64, 15>;

/// Index of the first component of each error block.
pub const POS: usize = 0;
pub const VEL: usize = 3;
pub const ATT: usize = 6;
pub const ACC_BIAS: usize = 9;
pub const GYRO_BIAS: usize = 12;

/// The covariance and the error estimated since the last injection.
pub struct ErrorFilter {
    pub p: Covariance,
    pub dx: ErrorState,
}

/// Process noise per second for each block (variances per axis).
#[derive(Clone, Copy, Debug)]
pub struct ProcessNoise {
    pub vel: f64,
    pub att: f64,
    pub acc_bias: f64,
    pub gyro_bias: f64,
}

impl ErrorFilter {
    /// Diagonal initial covariance from per-state standard deviations.
    pub fn new(sigma: [f64; 15]) -> Self {
        let mut p = Covariance::zeros();
        for (i, s) in sigma.iter().enumerate() {
            p[(i, i)] = s * s;
        }
        ErrorFilter {
            p,
            dx: ErrorState::zeros(),
        }
    }

    /// `P <- F P F^T + Q dt` for one sample interval; `c` is body-to-navigation, `f` the
    /// specific force in the navigation frame.
    pub fn propagate(&mut self, c: &Matrix3<f64>, f: &Vector3<f64>, dt: f64, q: &ProcessNoise) {
        let blocks = Transition {
            dt,
            minus_f_cross_dt: -skew(f) * dt,
            minus_c_dt: -c * dt,
        };
        blocks.left_multiply(&mut self.p); // F P
        self.p.transpose_mut(); // (F P)^T = P F^T
        blocks.left_multiply(&mut self.p); // F P F^T
        let add = [q.vel, q.att, q.acc_bias, q.gyro_bias].map(|v| v * dt);
        for (b, v) in add.iter().enumerate() {
            for k in 0..3 {
                let i = VEL + 3 * b + k;
                self.p[(i, i)] += v;
            }
        }
    }

    /// Scalar update: state `i` observed as `z` with variance `r` (sequential: uses `dx`).
    pub fn observe(&mut self, i: usize, z: f64, r: f64) {
        let s = self.p[(i, i)] + r;
        let column: [f64; 15] = std::array::from_fn(|k| self.p[(k, i)]);
        let innovation = (z - self.dx[i]) / s;
        for (x, c) in self.dx.iter_mut().zip(&column) {
            *x += c * innovation;
        }
        // P - P e_i e_i^T P / s: symmetric by construction.
        for (j, cj) in column.iter().enumerate() {
            let scaled = cj / s;
            for (p, c) in self.p.column_mut(j).iter_mut().zip(&column) {
                *p -= c * scaled;
            }
        }
    }

    /// Hands the estimated error to the caller and restarts it at zero.
    pub fn take_error(&mut self) -> ErrorState {
        std::mem::replace(&mut self.dx, ErrorState::zeros())
    }
}

/// The non-identity blocks of `F`: rows of dp, dv and dtheta.
struct Transition {
    dt: f64,
    minus_f_cross_dt: Matrix3<f64>,
    minus_c_dt: Matrix3<f64>,
}

impl Transition {
    /// `M <- F M` in place, one column at a time (rows are updated p, v, theta, so each reads
    /// the rows below it before they change).
    fn left_multiply(&self, m: &mut Covariance) {
        for j in 0..15 {
            let mut col = m.column_mut(j);
            let v = Vector3::new(col[VEL], col[VEL + 1], col[VEL + 2]);
            let theta = Vector3::new(col[ATT], col[ATT + 1], col[ATT + 2]);
            let ba = Vector3::new(col[ACC_BIAS], col[ACC_BIAS + 1], col[ACC_BIAS + 2]);
            let bg = Vector3::new(col[GYRO_BIAS], col[GYRO_BIAS + 1], col[GYRO_BIAS + 2]);
            let dv = self.minus_f_cross_dt * theta + self.minus_c_dt * ba;
            let dtheta = self.minus_c_dt * bg;
            for k in 0..3 {
                col[POS + k] += self.dt * v[k];
                col[VEL + k] += dv[k];
                col[ATT + k] += dtheta[k];
            }
        }
    }
}

/// `[v x]`, the cross-product matrix.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sparse product must equal the dense F P F^T.
    #[test]
    fn sparse_propagation_equals_dense() {
        let mut filter = ErrorFilter::new(std::array::from_fn(|i| 0.1 + i as f64 * 0.05));
        for i in 0..15 {
            for j in 0..15 {
                if i != j {
                    filter.p[(i, j)] = 0.001 * ((i * 7 + j * 7) % 11) as f64;
                }
            }
        }
        let p0 = filter.p;
        let c = *nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1).matrix();
        let f = Vector3::new(0.5, -1.0, 9.8);
        let dt = 0.01;
        let zero = ProcessNoise {
            vel: 0.0,
            att: 0.0,
            acc_bias: 0.0,
            gyro_bias: 0.0,
        };
        filter.propagate(&c, &f, dt, &zero);
        let mut big_f = Covariance::identity();
        big_f
            .fixed_view_mut::<3, 3>(POS, VEL)
            .copy_from(&(Matrix3::identity() * dt));
        big_f.fixed_view_mut::<3, 3>(VEL, ATT).copy_from(&(-skew(&f) * dt));
        big_f.fixed_view_mut::<3, 3>(VEL, ACC_BIAS).copy_from(&(-c * dt));
        big_f.fixed_view_mut::<3, 3>(ATT, GYRO_BIAS).copy_from(&(-c * dt));
        let dense = big_f * p0 * big_f.transpose();
        assert!((filter.p - dense).abs().max() < 1e-12);
    }
}
