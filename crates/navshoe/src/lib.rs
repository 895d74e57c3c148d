//! NavShoe: foot-mounted inertial navigation from raw IMU samples (pure: no I/O, no clocks).
//!
//! Layout, one file per concept:
//! - [`sample`]: an IMU sample in SI units, a recording, the warnings a run may raise.
//! - [`readers`]: text -> recording, one file per layout (`xio`, `zupt_fgo`, `openshoe`,
//!   `generic`), with shared row parsing and time-axis repair.
//! - [`units`]: unit checks against the rest phase (g vs m/s^2, deg/s vs rad/s).
//! - [`config`]: detector thresholds, noise model, height updates, message rate.
//! - [`detector`]: the SHOE / GLRT stance detector in O(1) per sample.
//! - [`strapdown`]: the nominal attitude / velocity / position integration.
//! - [`ekf`]: the 15-state error-state Kalman filter (sparse propagation, scalar updates).
//! - [`floor`]: level floors, stairs and the height update target.
//! - [`navigator`]: the streaming loop tying them together, footfalls and messages.
//! - [`navigate`]: a whole recording through the navigator.
//! - [`evaluate`]: alignment and error figures against ground truth.
//! - [`render`]: PNG pictures of a path and of its error over time.

pub mod config;
pub mod detector;
pub mod ekf;
pub mod evaluate;
pub mod floor;
pub mod navigate;
pub mod navigator;
pub mod readers;
pub mod render;
pub mod sample;
pub mod strapdown;
pub mod units;

pub use config::{Config, DetectorConfig, NoiseConfig, Threshold};
pub use navigate::{NavError, navigate};
pub use navigator::{Footfall, Navigation, Navigator, PathPoint};
pub use readers::{Format, ReadError, read};
pub use sample::{ImuSample, Recording, Warning};
