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
        select_row(s_row, n, uniqueness, lr_tolerance, out);
    });
    map
}

/// One row of [`select`]: `s_row` holds the row's summed costs, `out` gets its disparities.
pub fn select_row(s_row: &[u16], n: usize, uniqueness: u32, lr_tolerance: f32, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above), the only feature the function is compiled for.
        return unsafe { select_row_avx2(s_row, n, uniqueness, lr_tolerance, out) };
    }
    select_row_body(s_row, n, uniqueness, lr_tolerance, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn select_row_avx2(s_row: &[u16], n: usize, uniqueness: u32, lr_tolerance: f32, out: &mut [f32]) {
    select_row_body(s_row, n, uniqueness, lr_tolerance, out)
}

/// One row: `out` gets the left disparities (unknown where rejected).
#[inline(always)]
fn select_row_body(s_row: &[u16], n: usize, uniqueness: u32, lr_tolerance: f32, out: &mut [f32]) {
    let width = out.len();
    // Sums packed as (sum << 16 | d): one integer minimum gives the cheapest disparity (the smaller on ties)
    // and vectorises. The right image's candidates are kept from its last pixel to its first, so that right pixel
    // x - d, d = 0, 1, .., is a forward slice: right pixel xr is right_best[width - 1 - xr].
    let mut right_best = vec![u32::MAX; width];
    for (x, sums) in s_row.chunks_exact(n).enumerate() {
        let mut packed = u32::MAX;
        for (d, &v) in sums.iter().enumerate() {
            packed = packed.min((v as u32) << 16 | d as u32);
        }
        let (best, best_d) = ((packed >> 16) as u16, (packed & 0xFFFF) as usize);
        let reach = n.min(x + 1);
        for (d, (r, &v)) in right_best[width - 1 - x..][..reach]
            .iter_mut()
            .zip(&sums[..reach])
            .enumerate()
        {
            *r = (*r).min((v as u32) << 16 | d as u32);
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
        if xr >= 0 && ((right_best[width - 1 - xr as usize] & 0xFFFF) as f32 - *d).abs() > lr_tolerance {
            *d = f32::INFINITY;
        }
    }
}
