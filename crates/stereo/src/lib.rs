//! Dense stereo for building models: semi-global matching (Hirschmueller 2008) turns a rectified image pair into
//! a disparity map, the calibration turns disparities into metric points in the left camera's frame, and a posed
//! sequence of pairs (an indoor walk, a drone survey) is fused into one cloud in the building frame.

pub mod aggregate;
pub mod calib;
pub mod census;
pub mod cloud;
pub mod cloud_file;
pub mod disparity;
pub mod error;
pub mod evaluate;
pub mod fill;
pub mod fuse;
pub mod image;
pub mod interior;
pub mod matcher;
pub mod poses;
pub mod render;
pub mod select;
pub mod sequence;
pub mod speckle;

pub use aggregate::Penalties;
pub use calib::Calibration;
pub use cloud::{ColouredPoint, Pose, points_from_disparity};
pub use cloud_file::write_cloud;
pub use disparity::DisparityMap;
pub use error::{Result, StereoError};
pub use fuse::{FuseParams, Fusion};
pub use image::Image;
pub use matcher::{SgmParams, match_pair};
pub use poses::{GeoReference, PosedPair, PosesFile};
pub use sequence::{SequenceStats, fuse_sequence};
