//! The SHOE stance detector: Skog et al.'s generalised likelihood ratio test over a sliding window.
//!
//! T = 1/W sum_k [ |a_k - g mean(a)/|mean(a)||^2 / sigma_a^2 + |w_k|^2 / sigma_w^2 ], which expands to
//! ( tr Var(a) + (|mean(a)| - g)^2 ) / sigma_a^2 + mean |w|^2 / sigma_w^2, so three running sums
//! give it in O(1) per sample. The foot is in stance while T < gamma.

use crate::config::DetectorConfig;
use crate::sample::ImuSample;

/// Sliding-window sums of the samples the test needs.
pub struct StanceDetector {
    window: usize,
    gravity: f64,
    inv_var_acc: f64,
    inv_var_gyro: f64,
    ring: Vec<([f64; 3], f64, f64)>,
    next: usize,
    filled: usize,
    sum_acc: [f64; 3],
    sum_acc_sq: f64,
    sum_gyro_sq: f64,
}

impl StanceDetector {
    /// `dt` is the median sample interval; `gravity` the rest-phase |a|.
    pub fn new(config: &DetectorConfig, dt: f64, gravity: f64) -> Self {
        let window = ((config.window_s / dt).round() as usize).max(3);
        StanceDetector {
            window,
            gravity,
            inv_var_acc: 1.0 / (config.sigma_acc * config.sigma_acc),
            inv_var_gyro: 1.0 / (config.sigma_gyro * config.sigma_gyro),
            ring: vec![([0.0; 3], 0.0, 0.0); window],
            next: 0,
            filled: 0,
            sum_acc: [0.0; 3],
            sum_acc_sq: 0.0,
            sum_gyro_sq: 0.0,
        }
    }

    /// Samples per window.
    pub fn window(&self) -> usize {
        self.window
    }

    /// Adds a sample; returns T for the window ending at it once the window is full.
    pub fn push(&mut self, s: &ImuSample) -> Option<f64> {
        let acc_sq = dot(s.acc, s.acc);
        let gyro_sq = dot(s.gyro, s.gyro);
        let (old_acc, old_acc_sq, old_gyro_sq) = self.ring[self.next];
        self.ring[self.next] = (s.acc, acc_sq, gyro_sq);
        self.next = (self.next + 1) % self.window;
        if self.filled == self.window {
            // Slide: drop the oldest sample from the sums.
            for (sum, old) in self.sum_acc.iter_mut().zip(old_acc) {
                *sum -= old;
            }
            self.sum_acc_sq -= old_acc_sq;
            self.sum_gyro_sq -= old_gyro_sq;
        } else {
            self.filled += 1;
        }
        for k in 0..3 {
            self.sum_acc[k] += s.acc[k];
        }
        self.sum_acc_sq += acc_sq;
        self.sum_gyro_sq += gyro_sq;
        if self.next == 0 {
            self.resum(); // once per window, so rounding cannot accumulate over hours
        }
        (self.filled == self.window).then(|| self.statistic())
    }

    fn statistic(&self) -> f64 {
        let w = self.window as f64;
        let mean = self.sum_acc.map(|s| s / w);
        let mean_norm = dot(mean, mean).sqrt();
        let variance = (self.sum_acc_sq / w - mean_norm * mean_norm).max(0.0);
        let gravity_misfit = (mean_norm - self.gravity).powi(2);
        (variance + gravity_misfit) * self.inv_var_acc + self.sum_gyro_sq / w * self.inv_var_gyro
    }

    fn resum(&mut self) {
        self.sum_acc = [0.0; 3];
        self.sum_acc_sq = 0.0;
        self.sum_gyro_sq = 0.0;
        for (acc, acc_sq, gyro_sq) in &self.ring[..self.filled] {
            for (sum, a) in self.sum_acc.iter_mut().zip(acc) {
                *sum += a;
            }
            self.sum_acc_sq += acc_sq;
            self.sum_gyro_sq += gyro_sq;
        }
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
