//! Semi-global matching of a rectified pair, end to end: census costs, eight-direction aggregation, sub-pixel
//! winner-takes-all with the left-right check, speckle removal and (optionally) hole filling.

use crate::aggregate::{Penalties, aggregate_rows};
use crate::census::{census, cost_row};
use crate::disparity::DisparityMap;
use crate::error::{Result, StereoError};
use crate::fill::fill_holes;
use crate::image::Image;
use crate::select::select_row;
use crate::speckle::remove_speckles;
use rayon::prelude::*;

/// Settings of the matcher.
#[derive(Clone, Debug, PartialEq)]
pub struct SgmParams {
    /// Disparities searched: 0..ndisp pixels (rounded up to a multiple of 16, below the image width).
    pub ndisp: usize,
    pub penalties: Penalties,
    /// Percent by which the best sum must beat disparities more than one pixel away (0: off).
    pub uniqueness: u32,
    /// Largest left-right disagreement kept, pixels.
    pub lr_tolerance: f32,
    /// Regions smaller than this many pixels are removed (0: off).
    pub speckle_size: usize,
    /// Neighbours within this many pixels of disparity belong to one region.
    pub speckle_step: f32,
    /// Fill the pixels left without a disparity.
    pub fill: bool,
}

impl SgmParams {
    /// Defaults for `ndisp` disparities (P1, P2 and the left-right tolerance were chosen on the Motorcycle pair,
    /// docs/stereo.md).
    pub fn new(ndisp: usize) -> SgmParams {
        SgmParams {
            ndisp,
            penalties: Penalties {
                p1: 14,
                p2: 160,
                p2_gradient: 16,
            },
            uniqueness: 0,
            lr_tolerance: 1.5,
            speckle_size: 100,
            speckle_step: 1.0,
            fill: false,
        }
    }
}

/// The largest number of disparities accepted.
pub const MAX_NDISP: usize = 1024;

/// The most memory the matcher's two volumes may take.
pub const MAX_VOLUME_BYTES: u128 = 6 << 30;

/// The left image's disparity map.
pub fn match_pair(left: &Image, right: &Image, params: &SgmParams) -> Result<DisparityMap> {
    check(left, right, params)?;
    // The range searched is rounded up to whole vectors of 16 disparities (as OpenCV's matcher requires), so the
    // loops over d have no scalar remainder; it never reaches the image's width.
    let (w, h) = (left.width, left.height);
    let n = params.ndisp.next_multiple_of(16).min(w - 1);
    let census_left = census(&left.gray, w, h);
    // Each row of the right census backwards: the costs then read it forwards.
    let mut census_right = census(&right.gray, w, h);
    census_right.par_chunks_mut(w).for_each(|row| row.reverse());
    let mut cost = vec![0u8; w * h * n];
    cost.par_chunks_mut(w * n).enumerate().for_each(|(y, row)| {
        cost_row(&census_left[y * w..][..w], &census_right[y * w..][..w], 0, n, row);
    });
    let gray8: Vec<u8> = left.gray.iter().map(|&g| (g >> 8) as u8).collect();
    let mut map = DisparityMap::new(w, h);
    let rows = &mut map.data;
    aggregate_rows(&cost, &gray8, w, h, n, params.penalties, |y, sums| {
        select_row(sums, n, params.uniqueness, params.lr_tolerance, &mut rows[y * w..][..w]);
    });
    remove_speckles(&mut map, params.speckle_size, params.speckle_step);
    if params.fill {
        fill_holes(&mut map);
    }
    Ok(map)
}

fn check(left: &Image, right: &Image, params: &SgmParams) -> Result<()> {
    if (left.width, left.height) != (right.width, right.height) {
        return Err(StereoError::Params(format!(
            "the images differ in size: left {}x{}, right {}x{}",
            left.width, left.height, right.width, right.height
        )));
    }
    let n = params.ndisp;
    if !(2..=MAX_NDISP).contains(&n) {
        return Err(StereoError::Params(format!(
            "the disparity range {n} is outside 2..={MAX_NDISP}"
        )));
    }
    if n >= left.width {
        return Err(StereoError::Params(format!(
            "the disparity range {n} does not fit images {} pixels wide",
            left.width
        )));
    }
    let pen = params.penalties;
    if pen.p1 == 0 || pen.p2 <= pen.p1 || pen.p2 > 4000 {
        return Err(StereoError::Params(format!(
            "penalties must satisfy 0 < P1 < P2 <= 4000, got P1 = {}, P2 = {}",
            pen.p1, pen.p2
        )));
    }
    // The cost volume (1 byte) and the summed costs (2 bytes) per pixel and disparity.
    let bytes = left.width as u128 * left.height as u128 * n.next_multiple_of(16) as u128 * 3;
    if bytes > MAX_VOLUME_BYTES {
        return Err(StereoError::Params(format!(
            "{}x{} pixels with {n} disparities need {} GiB; use fewer disparities or smaller images",
            left.width,
            left.height,
            bytes >> 30
        )));
    }
    Ok(())
}
