//! Dense stereo for building models: semi-global matching (Hirschmueller 2008) turns a rectified image pair into
//! a disparity map, the calibration turns disparities into metric points in the left camera's frame, and a posed
//! sequence of pairs (an indoor walk, a drone survey) is fused into one cloud in the building frame.

pub mod aggregate;
pub mod calib;
pub mod census;
pub mod disparity;
pub mod error;
pub mod evaluate;
pub mod fill;
pub mod image;
pub mod matcher;
pub mod select;
pub mod speckle;

pub use aggregate::Penalties;
pub use calib::Calibration;
pub use disparity::DisparityMap;
pub use error::{Result, StereoError};
pub use image::Image;
pub use matcher::{SgmParams, match_pair};
