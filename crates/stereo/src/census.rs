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
    // A copy with the border repeated, so the window never needs a bounds test.
    let (hw, hh) = (HALF_W as usize, HALF_H as usize);
    let pw = width + 2 * hw;
    let mut padded: Vec<u16> = Vec::with_capacity(pw * (height + 2 * hh));
    for py in 0..height + 2 * hh {
        let y = py.saturating_sub(hh).min(height - 1);
        let row = &gray[y * width..][..width];
        padded.extend(std::iter::repeat_n(row[0], hw));
        padded.extend_from_slice(row);
        padded.extend(std::iter::repeat_n(row[width - 1], hw));
    }
    let mut out = vec![0u64; width * height];
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let window: [&[u16]; 7] = std::array::from_fn(|dy| &padded[(y + dy) * pw..][..pw]);
        census_row(&window, width, row);
    });
    out
}

fn census_row(window: &[&[u16]; 7], width: usize, row: &mut [u64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above), the only feature the function is compiled for.
        return unsafe { census_row_avx2(window, width, row) };
    }
    census_row_body(window, width, row)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn census_row_avx2(window: &[&[u16]; 7], width: usize, row: &mut [u64]) {
    census_row_body(window, width, row)
}

/// One row of bit strings from the seven padded rows around it.
#[inline(always)]
fn census_row_body(window: &[&[u16]; 7], width: usize, row: &mut [u64]) {
    let (hw, hh) = (HALF_W as usize, HALF_H as usize);
    let centre = &window[hh][hw..][..width];
    // One neighbour offset at a time over the whole row, so the loop over x vectorises.
    for (dy, r) in window.iter().enumerate() {
        for dx in 0..2 * hw + 1 {
            if dy == hh && dx == hw {
                continue;
            }
            let neighbour = &r[dx..][..width];
            for ((bits, &v), &c) in row.iter_mut().zip(neighbour).zip(centre) {
                *bits = (*bits << 1) | (v < c) as u64;
            }
        }
    }
}

/// The matching costs of pixels x0, x0 + 1, .. of one row: `left` is the left census row, `right_reversed` the
/// right census row from its last pixel to its first (so that right pixel x - d, d = 0, 1, .., is a forward
/// slice, which vectorises); `out[(x - x0) * ndisp + d]` is the Hamming distance of left pixel x and right pixel
/// x - d.
pub fn cost_row(left: &[u64], right_reversed: &[u64], x0: usize, ndisp: usize, out: &mut [u8]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if has!("avx512f") && has!("avx512vpopcntdq") && has!("avx512bw") {
            // SAFETY: the CPU has these features (checked just above), the only ones the function is compiled for.
            return unsafe { cost_row_avx512(left, right_reversed, x0, ndisp, out) };
        }
        if has!("avx2") && has!("popcnt") {
            // SAFETY: as above.
            return unsafe { cost_row_avx2(left, right_reversed, x0, ndisp, out) };
        }
    }
    cost_row_body(left, right_reversed, x0, ndisp, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vpopcntdq")]
fn cost_row_avx512(left: &[u64], right_reversed: &[u64], x0: usize, ndisp: usize, out: &mut [u8]) {
    cost_row_body(left, right_reversed, x0, ndisp, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn cost_row_avx2(left: &[u64], right_reversed: &[u64], x0: usize, ndisp: usize, out: &mut [u8]) {
    cost_row_body(left, right_reversed, x0, ndisp, out)
}

#[inline(always)]
fn cost_row_body(left: &[u64], right_reversed: &[u64], x0: usize, ndisp: usize, out: &mut [u8]) {
    let n = ndisp;
    let last = right_reversed.len() - 1;
    for (i, costs) in out.chunks_exact_mut(n).enumerate() {
        let x = x0 + i;
        let l = left[x];
        if x + 1 >= n {
            // right pixel x - d is right_reversed[last - x + d]
            let r = &right_reversed[last - x..][..n];
            for (c, &rv) in costs.iter_mut().zip(r) {
                *c = (l ^ rv).count_ones() as u8;
            }
        } else {
            for (d, c) in costs.iter_mut().enumerate() {
                *c = (l ^ right_reversed[(last - x + d).min(last)]).count_ones() as u8;
            }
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
        let row = &c[4 * w..5 * w];
        let reversed: Vec<u64> = row.iter().rev().copied().collect();
        cost_row(row, &reversed, 0, 4, &mut costs);
        for x in 0..w {
            for d in 0..4 {
                let expected = (row[x] ^ row[x.saturating_sub(d)]).count_ones() as u8;
                assert_eq!(costs[x * 4 + d], expected, "x {x} d {d}");
            }
        }
        for x in 0..w {
            assert_eq!(costs[x * 4], 0, "d = 0 against itself");
            assert!(costs[x * 4..x * 4 + 4].iter().all(|&v| v <= MAX_COST));
        }
        assert_eq!(MAX_COST, 62);
    }
}
