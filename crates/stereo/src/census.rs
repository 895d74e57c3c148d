//! The census transform and the matching cost it gives: each pixel becomes a bit string saying which neighbours
//! in a 9 x 7 window are darker than it; the cost of matching two pixels is the Hamming distance of their strings.
//! It is robust to the two cameras' different exposure and vignetting, which a difference of grey levels is not.

use rayon::prelude::*;

/// Half-width and half-height of the census window (9 x 7: 62 bits, one u64 per pixel).
const HALF_W: isize = 4;
const HALF_H: isize = 3;

/// The largest census cost (the number of neighbours compared).
pub const MAX_COST: u8 = ((2 * HALF_W + 1) * (2 * HALF_H + 1) - 1) as u8;

/// Census bit strings of a grey image, row-major. Pixels outside the image repeat the border.
pub fn census(gray: &[u16], width: usize, height: usize) -> Vec<u64> {
    let mut out = vec![0u64; width * height];
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let rows: Vec<&[u16]> = (-HALF_H..=HALF_H)
            .map(|dy| {
                let yy = (y as isize + dy).clamp(0, height as isize - 1) as usize;
                &gray[yy * width..][..width]
            })
            .collect();
        let centre_row = rows[HALF_H as usize];
        for (x, bits) in row.iter_mut().enumerate() {
            let centre = centre_row[x];
            let mut b = 0u64;
            for (dy, r) in rows.iter().enumerate() {
                for dx in -HALF_W..=HALF_W {
                    if dy == HALF_H as usize && dx == 0 {
                        continue;
                    }
                    let xx = (x as isize + dx).clamp(0, width as isize - 1) as usize;
                    b = (b << 1) | (r[xx] < centre) as u64;
                }
            }
            *bits = b;
        }
    });
    out
}

/// The matching costs of one row: `out[x * ndisp + d]` is the Hamming distance of left pixel x and right pixel
/// x - d. Where x - d falls left of the right image, the cost of the right image's first column is used, so that
/// those disparities are all alike and the smoothness of the neighbours decides among them.
pub fn cost_row(left: &[u64], right: &[u64], ndisp: usize, out: &mut [u8]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("popcnt") {
        // SAFETY: the CPU has POPCNT (checked just above), the only feature the function is compiled for.
        return unsafe { cost_row_popcnt(left, right, ndisp, out) };
    }
    cost_row_body(left, right, ndisp, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "popcnt")]
fn cost_row_popcnt(left: &[u64], right: &[u64], ndisp: usize, out: &mut [u8]) {
    cost_row_body(left, right, ndisp, out)
}

#[inline(always)]
fn cost_row_body(left: &[u64], right: &[u64], ndisp: usize, out: &mut [u8]) {
    for (x, (costs, &l)) in out.chunks_exact_mut(ndisp).zip(left).enumerate() {
        for (d, c) in costs.iter_mut().enumerate() {
            let r = right[x.saturating_sub(d)];
            *c = (l ^ r).count_ones() as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_pixels_cost_nothing_and_costs_are_bounded() {
        let (w, h) = (20, 9);
        let gray: Vec<u16> = (0..w * h).map(|i| ((i * 7919) % 251) as u16 * 257).collect();
        let c = census(&gray, w, h);
        let mut costs = vec![0u8; w * 4];
        cost_row(&c[4 * w..5 * w], &c[4 * w..5 * w], 4, &mut costs);
        for x in 0..w {
            assert_eq!(costs[x * 4], 0, "d = 0 against itself");
            assert!(costs[x * 4..x * 4 + 4].iter().all(|&v| v <= MAX_COST));
        }
        assert_eq!(MAX_COST, 62);
    }
}
