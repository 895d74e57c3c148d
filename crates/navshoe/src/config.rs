//! The one configuration of the navigator: stance detector, noise model, height updates, messages.

use crate::units::DEG;

/// How the SHOE statistic is turned into a stance decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Threshold {
    /// Stance while the statistic is below this value (Skog et al.'s gamma).
    Fixed(f64),
    /// Gamma = `factor` x the statistic's median over the initial rest phase: adapts to the
    /// sensor's own noise floor, whatever its grade and rate.
    Adaptive { factor: f64 },
}

/// The SHOE / GLRT stance detector (Skog, Handel, Nilsson, Rantakokko 2010).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorConfig {
    /// Window length in seconds (at least 3 samples are used whatever the rate).
    pub window_s: f64,
    /// Accelerometer noise standard deviation assumed by the test, m/s^2.
    pub sigma_acc: f64,
    /// Gyroscope noise standard deviation assumed by the test, rad/s.
    pub sigma_gyro: f64,
    pub threshold: Threshold,
}

/// Noise of the strapdown model and of the pseudo-measurements.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseConfig {
    /// Accelerometer white noise density, m/s^2/sqrt(Hz) (inflated for foot impacts).
    pub acc_density: f64,
    /// Gyroscope white noise density, rad/s/sqrt(Hz).
    pub gyro_density: f64,
    /// Accelerometer bias random walk, m/s^2/sqrt(s).
    pub acc_bias_walk: f64,
    /// Gyroscope bias random walk, rad/s/sqrt(s).
    pub gyro_bias_walk: f64,
    /// Zero-velocity update: standard deviation of the foot's velocity in stance, m/s.
    pub zupt_sigma: f64,
    /// Zero angular rate update: standard deviation of the foot's rate in stance, rad/s.
    pub zaru_sigma: f64,
    /// Height update: standard deviation of a stance height about its floor, m.
    pub hupt_sigma: f64,
}

/// Everything the navigator needs besides the samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    pub detector: DetectorConfig,
    pub noise: NoiseConfig,
    /// Zero angular rate updates apply while the SHOE statistic is below this fraction of gamma.
    pub zaru_fraction: f64,
    /// Apply height updates on level floors.
    pub hupt: bool,
    /// A stride (stance to stance of the same foot) rising or falling more than this is stairs, m.
    pub stairs_rise: f64,
    /// Seconds between messages.
    pub message_interval: f64,
    /// Warn when no stance occurs for this long, s.
    pub no_stance_warning_s: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            detector: DetectorConfig {
                window_s: 0.02,
                sigma_acc: 0.01,
                sigma_gyro: 0.1 * DEG,
                threshold: Threshold::Fixed(3e4),
            },
            noise: NoiseConfig {
                acc_density: 0.02,
                gyro_density: 0.3 * DEG,
                acc_bias_walk: 1e-4,
                gyro_bias_walk: 1e-5,
                zupt_sigma: 0.01,
                zaru_sigma: 0.5 * DEG,
                hupt_sigma: 0.01,
            },
            zaru_fraction: 0.01,
            hupt: true,
            stairs_rise: 0.15,
            message_interval: 1.0,
            no_stance_warning_s: 5.0,
        }
    }
}
