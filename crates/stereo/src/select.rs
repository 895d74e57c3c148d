//! From the summed path costs to disparities: the cheapest disparity of each left pixel refined to sub-pixel by a
//! parabola through its neighbours, and the left-right consistency check against the cheapest disparity of each
//! right pixel (taken from the same sums), which removes occluded and mismatched pixels.

use rayon::prelude::*;

use crate::disparity::DisparityMap;

/// Winner-takes-all with sub-pixel refinement, uniqueness and left-right check, row by row in parallel.
///
/// `uniqueness` (percent): the best sum must beat every disparity more than one away from it by this margin.
/// `lr_tolerance` (pixels): the largest disagreement of the left and the right disparity kept. A pixel whose match
/// falls left of the right image cannot be checked and is kept.
pub fn select(
    s: &[u16],
    width: usize,
    height: usize,
    ndisp: usize,
    uniqueness: u32,
    lr_tolerance: f32,
) -> DisparityMap {
    let n = ndisp;
    let mut map = DisparityMap::new(width, height);
    map.data.par_chunks_mut(width).enumerate().for_each(|(y, out)| {
        let s_row = &s[y * width * n..][..width * n];
        let mut right_best = vec![u16::MAX; width];
        let mut right_d = vec![0u16; width];
        for (x, sums) in s_row.chunks_exact(n).enumerate() {
            let (mut best, mut best_d) = (u16::MAX, 0usize);
            for (d, &v) in sums.iter().enumerate() {
                if v < best {
                    best = v;
                    best_d = d;
                }
                if d <= x && v < right_best[x - d] {
                    right_best[x - d] = v;
                    right_d[x - d] = d as u16;
                }
            }
            if uniqueness > 0 {
                let bound = best as u32 * (100 + uniqueness) / 100;
                let rival = sums
                    .iter()
                    .enumerate()
                    .any(|(d, &v)| d.abs_diff(best_d) > 1 && (v as u32) <= bound);
                if rival {
                    continue;
                }
            }
            let mut d = best_d as f32;
            if best_d > 0 && best_d + 1 < n {
                let (a, b, c) = (sums[best_d - 1] as f32, best as f32, sums[best_d + 1] as f32);
                let curvature = a - 2.0 * b + c;
                if curvature > 0.0 {
                    d += (a - c) / (2.0 * curvature);
                }
            }
            out[x] = d;
        }
        for (x, d) in out.iter_mut().enumerate() {
            if !d.is_finite() {
                continue;
            }
            let xr = x as isize - d.round() as isize;
            if xr >= 0 && (right_d[xr as usize] as f32 - *d).abs() > lr_tolerance {
                *d = f32::INFINITY;
            }
        }
    });
    map
}
