//! A posed sequence end to end: every pair of a poses file is matched, its points are carried into the building
//! frame by the pair's pose, and all of them are fused into one cloud.

use std::path::Path;

use crate::calib::Calibration;
use crate::cloud::{ColouredPoint, points_from_disparity};
use crate::error::Result;
use crate::fuse::{FuseParams, Fusion};
use crate::image::Image;
use crate::matcher::{SgmParams, match_pair};
use crate::poses::PosesFile;

/// Figures of a fused sequence.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SequenceStats {
    pub pairs: usize,
    /// Points from all disparity maps before fusion.
    pub points_in: u64,
    /// Points of the fused cloud.
    pub points_out: usize,
}

/// Matches and fuses every pair of `poses`; `progress(i)` is called after pair i (0-based).
pub fn fuse_sequence(
    poses: &PosesFile,
    calib_path: &Path,
    calib: &Calibration,
    params: &SgmParams,
    fuse: FuseParams,
    max_depth: f64,
    mut progress: impl FnMut(usize),
) -> Result<(Vec<ColouredPoint>, SequenceStats)> {
    let mut fusion = Fusion::new(fuse);
    for (i, pair) in poses.pairs.iter().enumerate() {
        let left = Image::read_png(&pair.left)?;
        let right = Image::read_png(&pair.right)?;
        calib.check_size(calib_path, left.width, left.height)?;
        let map = match_pair(&left, &right, params)?;
        let mut points = points_from_disparity(&map, calib, &left, max_depth);
        for p in &mut points {
            p.position = pair.pose.apply(p.position);
        }
        fusion.add(&points);
        progress(i);
    }
    let points_in = fusion.points_in();
    let cloud = fusion.finish();
    let stats = SequenceStats {
        pairs: poses.pairs.len(),
        points_in,
        points_out: cloud.len(),
    };
    Ok((cloud, stats))
}
