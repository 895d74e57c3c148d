//! The strapdown solution: integrates specific force and angular rate into attitude, velocity and
//! position in a local level frame (x, y horizontal, z up), and takes the filter's corrections.

use crate::ekf::{ACC_BIAS, ATT, ErrorState, GYRO_BIAS, POS, VEL};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// The nominal (whole) state the error filter corrects.
#[derive(Clone, Debug)]
pub struct Strapdown {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    /// Body to navigation frame.
    pub attitude: UnitQuaternion<f64>,
    /// The same as a matrix, kept in step with `attitude`.
    c: Matrix3<f64>,
    pub acc_bias: Vector3<f64>,
    pub gyro_bias: Vector3<f64>,
    gravity: Vector3<f64>,
    /// The previous sample's specific force and rate, for trapezoidal integration.
    last_acc: Vector3<f64>,
    last_gyro: Vector3<f64>,
}

/// What the covariance propagation needs from one integration step.
pub struct Step {
    pub c: Matrix3<f64>,
    pub f_nav: Vector3<f64>,
}

impl Strapdown {
    /// Levels the attitude from the mean rest acceleration (roll and pitch; yaw is zero by
    /// definition of the unit's frame) and takes the mean rest rate as the gyroscope bias.
    pub fn levelled(rest_acc: Vector3<f64>, rest_gyro: Vector3<f64>) -> Self {
        let roll = rest_acc.y.atan2(rest_acc.z);
        let pitch = (-rest_acc.x).atan2((rest_acc.y * rest_acc.y + rest_acc.z * rest_acc.z).sqrt());
        let attitude = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
        Strapdown {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            attitude,
            c: attitude.to_rotation_matrix().into_inner(),
            acc_bias: Vector3::zeros(),
            gyro_bias: rest_gyro,
            gravity: Vector3::new(0.0, 0.0, -rest_acc.norm()),
            last_acc: rest_acc,
            last_gyro: rest_gyro,
        }
    }

    /// One sample interval `dt` ending with measurements `acc`, `gyro` (trapezoidal rule).
    pub fn integrate(&mut self, acc: Vector3<f64>, gyro: Vector3<f64>, dt: f64) -> Step {
        let c_before = self.c;
        // Rotation vector for a rate varying linearly over the interval, with the coning term
        // (w0 x w1) dt^2 / 12: at 60 Hz a swinging foot turns 0.2 rad per sample.
        let (w0, w1) = (self.last_gyro - self.gyro_bias, gyro - self.gyro_bias);
        let rotation = 0.5 * (w0 + w1) * dt + w0.cross(&w1) * (dt * dt / 12.0);
        self.attitude *= UnitQuaternion::from_scaled_axis(rotation);
        let c = self.attitude.to_rotation_matrix().into_inner();
        self.c = c;
        // Mean specific force over the interval, each end rotated with its own attitude.
        let f_nav = 0.5 * (c_before * (self.last_acc - self.acc_bias) + c * (acc - self.acc_bias));
        let velocity = self.velocity + (f_nav + self.gravity) * dt;
        self.position += 0.5 * (self.velocity + velocity) * dt;
        self.velocity = velocity;
        self.last_acc = acc;
        self.last_gyro = gyro;
        Step { c, f_nav }
    }

    /// Adds the filter's error estimate to the nominal state.
    pub fn correct(&mut self, dx: &ErrorState) {
        self.position += dx.fixed_rows::<3>(POS);
        self.velocity += dx.fixed_rows::<3>(VEL);
        // Corrections are small angles: the first-order quaternion (1, dtheta / 2), normalised.
        let half: Vector3<f64> = dx.fixed_rows::<3>(ATT) * 0.5;
        let dq = nalgebra::Quaternion::new(1.0, half.x, half.y, half.z);
        self.attitude = UnitQuaternion::new_normalize(dq * self.attitude.into_inner());
        self.c = self.attitude.to_rotation_matrix().into_inner();
        self.acc_bias += dx.fixed_rows::<3>(ACC_BIAS);
        self.gyro_bias += dx.fixed_rows::<3>(GYRO_BIAS);
    }

    /// The angular rate with the bias removed (the residual a ZARU observes).
    pub fn last_gyro(&self) -> Vector3<f64> {
        self.last_gyro
    }
}
