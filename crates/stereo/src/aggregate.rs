//! Semi-global aggregation (Hirschmueller 2008): the matching cost of every pixel and disparity is summed with the
//! cheapest smooth path to it along eight directions,
//!
//! L_r(p, d) = C(p, d) + min(L_r(p-r, d), L_r(p-r, d+-1) + P1, min_k L_r(p-r, k) + P2) - min_k L_r(p-r, k),
//!
//! where P2 shrinks where the grey level changes between p-r and p (a depth edge is likely there). The two
//! horizontal directions depend on nothing across rows and run first, every row in parallel; the six others run in
//! two sweeps over the rows, the three directions from the row above downwards and the three from the row below
//! upwards, in parallel bands of columns. The sums add with wrapping arithmetic, so the
//! order of the directions changes nothing. All arrays are u8/u16 with saturating arithmetic, so the inner loops
//! over the disparities vectorise.

use rayon::prelude::*;

/// Penalties of the smoothness term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Penalties {
    /// For a change of disparity by one pixel.
    pub p1: u16,
    /// For a larger jump, where the grey level does not change.
    pub p2: u16,
    /// Grey-level step (8-bit units) at which P2 is halved: P2(p) = max(P1 + 1, P2 * g / (g + |I(p) - I(p-r)|)).
    pub p2_gradient: u16,
}

/// Pixels per parallel task of a sweep's row: one task's path costs of the row before (3 x 258 u16 a pixel at 256
/// disparities) stay within a core's 512 KiB L2; a whole row of Motorcycle (741 pixels) as one task did not, and
/// ran at half the speed (docs/stereo.md, "Speed").
const BAND: usize = 128;

/// Large enough never to win a minimum, small enough that adding P1 does not saturate into something meaningful.
const SENTINEL: u16 = u16::MAX / 2;

/// The summed path costs `S(p, d)` of all eight directions, `s[(y * width + x) * ndisp + d]`, from a whole cost
/// volume in the same layout (for tests and benchmarks; the matcher streams with [`aggregate_rows`]).
pub fn aggregate(cost: &[u8], gray8: &[u8], width: usize, height: usize, ndisp: usize, pen: Penalties) -> Vec<u16> {
    let n = ndisp;
    let mut s = vec![0u16; width * height * n];
    aggregate_rows(cost, gray8, width, height, n, pen, |y, row| {
        s[y * width * n..][..width * n].copy_from_slice(row)
    });
    s
}

/// Streams the eight directions over the image: `cost` is the matching-cost volume, `cost[(y * width + x) *
/// ndisp + d]`, and `on_row(y, sums)` receives each row's summed path costs once all eight directions are in,
/// bottom row first.
///
/// The horizontal directions of every row come first, into the sums (the only whole-image array, u16); the
/// downward sweep adds the three directions from the row above, the upward sweep the three from the row below,
/// and hands each finished row on while the next is aggregated.
pub fn aggregate_rows<R>(
    cost: &[u8],
    gray8: &[u8],
    width: usize,
    height: usize,
    ndisp: usize,
    pen: Penalties,
    mut on_row: R,
) where
    R: FnMut(usize, &[u16]) + Send,
{
    let n = ndisp;
    let row_len = width * n;
    let table = p2_table(pen);
    let mut s = vec![0u16; width * height * n];
    // The two horizontal directions depend on nothing across rows: every row at once, in parallel.
    s.par_chunks_mut(row_len.max(1)).enumerate().for_each(|(y, s_row)| {
        let ctx = RowContext {
            cost: &cost[y * row_len..][..row_len],
            gray: &gray8[y * width..][..width],
            from: None,
            width,
            ndisp: n,
            p1: pen.p1,
            p2_table: &table,
        };
        dispatch_horizontal(&ctx, s_row);
    });
    let stride = n + 2;
    let mut prev = vec![SENTINEL; width * 3 * stride];
    let mut cur = vec![SENTINEL; width * 3 * stride];
    let mut prev_min = vec![0u16; width * 3];
    let mut cur_min = vec![0u16; width * 3];
    for downwards in [true, false] {
        let rows: Vec<usize> = if downwards {
            (0..height).collect()
        } else {
            (0..height).rev().collect()
        };
        for (i, &y) in rows.iter().enumerate() {
            let c_row = &cost[y * row_len..][..row_len];
            let g_row = &gray8[y * width..][..width];
            let from = (i > 0).then(|| {
                let yp = rows[i - 1];
                (&prev[..], &prev_min[..], &gray8[yp * width..][..width])
            });
            let ctx = RowContext {
                cost: c_row,
                gray: g_row,
                from,
                width,
                ndisp: n,
                p1: pen.p1,
                p2_table: &table,
            };
            // Upwards, row y + 1 is complete: hand it on while row y is aggregated.
            let (before, after) = s.split_at_mut((y + 1) * row_len);
            let s_row = &mut before[y * row_len..];
            let finished = (!downwards && i > 0).then(|| &after[..row_len]);
            let on_row = &mut on_row;
            let (cur_rows, cur_mins) = (&mut cur, &mut cur_min);
            rayon::join(
                || {
                    if let Some(row) = finished {
                        on_row(y + 1, row);
                    }
                },
                || {
                    s_row
                        .par_chunks_mut(BAND * n)
                        .zip(cur_rows.par_chunks_mut(BAND * 3 * stride))
                        .zip(cur_mins.par_chunks_mut(BAND * 3))
                        .enumerate()
                        .for_each(|(k, ((s_band, l_band), m_band))| {
                            dispatch_vertical(&ctx, k * BAND, s_band, l_band, m_band);
                        })
                },
            );
            std::mem::swap(&mut prev, &mut cur);
            std::mem::swap(&mut prev_min, &mut cur_min);
        }
    }
    if height > 0 {
        on_row(0, &s[..row_len]);
    }
}

/// P2 for every grey-level step 0..=255.
fn p2_table(pen: Penalties) -> [u16; 256] {
    let mut t = [0u16; 256];
    let g = pen.p2_gradient.max(1) as u32;
    for (step, v) in t.iter_mut().enumerate() {
        let p2 = pen.p2 as u32 * g / (g + step as u32);
        *v = (p2 as u16).max(pen.p1 + 1);
    }
    t
}

/// What the pixels of one row need from the row before it on the sweep.
struct RowContext<'a> {
    cost: &'a [u8],
    gray: &'a [u8],
    /// Path costs, their minima and the grey levels of the previous row; `None` on the first row.
    from: Option<(&'a [u16], &'a [u16], &'a [u8])>,
    width: usize,
    ndisp: usize,
    p1: u16,
    p2_table: &'a [u16; 256],
}

fn dispatch_horizontal(ctx: &RowContext, out: &mut [u16]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if has!("avx512bw") {
            // SAFETY: the CPU has AVX-512BW (checked just above), the only feature the function is compiled for.
            return unsafe { horizontal_avx512(ctx, out) };
        }
        if has!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above), the only feature the function is compiled for.
            return unsafe { horizontal_avx2(ctx, out) };
        }
    }
    horizontal_both(ctx, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512bw")]
fn horizontal_avx512(ctx: &RowContext, out: &mut [u16]) {
    horizontal_both(ctx, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn horizontal_avx2(ctx: &RowContext, out: &mut [u16]) {
    horizontal_both(ctx, out)
}

/// Both horizontal directions along a row: left to right written into `out`, right to left added.
#[inline(always)]
fn horizontal_both(ctx: &RowContext, out: &mut [u16]) {
    horizontal::<false>(ctx, true, out);
    horizontal::<true>(ctx, false, out);
}

/// One horizontal direction along a row (left to right, or right to left); writes `out`, or adds to it (`ADD`).
#[inline(always)]
fn horizontal<const ADD: bool>(ctx: &RowContext, rightwards: bool, out: &mut [u16]) {
    let (n, w) = (ctx.ndisp, ctx.width);
    let stride = n + 2;
    let mut a = vec![SENTINEL; stride];
    let mut b = vec![SENTINEL; stride];
    let first = if rightwards { 0 } else { w - 1 };
    let mut m = start::<ADD>(&ctx.cost[first * n..][..n], &mut a, &mut out[first * n..][..n]);
    let mut xp = first;
    for i in 1..w {
        let x = if rightwards { i } else { w - 1 - i };
        let pen2 = ctx.p2_table[ctx.gray[x].abs_diff(ctx.gray[xp]) as usize];
        m = step::<ADD>(
            &ctx.cost[x * n..][..n],
            &a,
            m,
            ctx.p1,
            pen2,
            &mut b,
            &mut out[x * n..][..n],
        );
        std::mem::swap(&mut a, &mut b);
        xp = x;
    }
}

fn dispatch_vertical(ctx: &RowContext, x0: usize, s_chunk: &mut [u16], l_chunk: &mut [u16], m_chunk: &mut [u16]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if has!("avx512bw") {
            // SAFETY: the CPU has AVX-512BW (checked just above), the only feature the function is compiled for.
            return unsafe { vertical_avx512(ctx, x0, s_chunk, l_chunk, m_chunk) };
        }
        if has!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above), the only feature the function is compiled for.
            return unsafe { vertical_avx2(ctx, x0, s_chunk, l_chunk, m_chunk) };
        }
    }
    vertical(ctx, x0, s_chunk, l_chunk, m_chunk)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512bw")]
fn vertical_avx512(ctx: &RowContext, x0: usize, s_chunk: &mut [u16], l_chunk: &mut [u16], m_chunk: &mut [u16]) {
    vertical(ctx, x0, s_chunk, l_chunk, m_chunk)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn vertical_avx2(ctx: &RowContext, x0: usize, s_chunk: &mut [u16], l_chunk: &mut [u16], m_chunk: &mut [u16]) {
    vertical(ctx, x0, s_chunk, l_chunk, m_chunk)
}

/// The three directions from the previous row (from its pixel x-1, x and x+1) for pixels x0.. of a row; adds to
/// the row of `S`.
#[inline(always)]
fn vertical(ctx: &RowContext, x0: usize, s_chunk: &mut [u16], l_chunk: &mut [u16], m_chunk: &mut [u16]) {
    let n = ctx.ndisp;
    let stride = n + 2;
    let count = s_chunk.len() / n;
    for i in 0..count {
        let x = x0 + i;
        let costs = &ctx.cost[x * n..][..n];
        let sums = &mut s_chunk[i * n..][..n];
        for dir in 0..3 {
            let out = &mut l_chunk[(i * 3 + dir) * stride..][..stride];
            let source = x as isize + dir as isize - 1;
            m_chunk[i * 3 + dir] = match ctx.from {
                Some((prev, prev_min, prev_gray)) if source >= 0 && (source as usize) < ctx.width => {
                    let src = source as usize;
                    let pen2 = ctx.p2_table[ctx.gray[x].abs_diff(prev_gray[src]) as usize];
                    let l_prev = &prev[(src * 3 + dir) * stride..][..stride];
                    step::<true>(costs, l_prev, prev_min[src * 3 + dir], ctx.p1, pen2, out, sums)
                }
                _ => start::<true>(costs, out, sums),
            };
        }
    }
}

/// The first pixel of a path: its cost alone. Returns the minimum.
#[inline(always)]
fn start<const ADD: bool>(costs: &[u8], out: &mut [u16], sums: &mut [u16]) -> u16 {
    let n = costs.len();
    let (out, sums) = (&mut out[1..=n], &mut sums[..n]);
    let mut m = u16::MAX;
    for d in 0..n {
        let l = costs[d] as u16;
        out[d] = l;
        sums[d] = if ADD { sums[d].wrapping_add(l) } else { l };
        m = m.min(l);
    }
    m
}

/// One step along a path: the recurrence for all disparities of pixel p from the path costs `prev` of p - r.
/// `prev` and `out` hold the disparities at 1..=n with SENTINEL at 0 and n + 1. Returns the minimum over d.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn step<const ADD: bool>(
    costs: &[u8],
    prev: &[u16],
    prev_min: u16,
    p1: u16,
    p2: u16,
    out: &mut [u16],
    sums: &mut [u16],
) -> u16 {
    let n = costs.len();
    let jump = prev_min.saturating_add(p2);
    let (below, same, above) = (&prev[0..n], &prev[1..=n], &prev[2..n + 2]);
    let (out, sums) = (&mut out[1..=n], &mut sums[..n]);
    let mut m = u16::MAX;
    for d in 0..n {
        let best = same[d]
            .min(below[d].saturating_add(p1))
            .min(above[d].saturating_add(p1))
            .min(jump);
        // best >= prev_min, so this does not wrap.
        let l = (costs[d] as u16 + best).wrapping_sub(prev_min);
        out[d] = l;
        sums[d] = if ADD { sums[d].wrapping_add(l) } else { l };
        m = m.min(l);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Straightforward eight-direction SGM, pixel by pixel, to check the sweeps against.
    fn reference(cost: &[u8], gray: &[u8], w: usize, h: usize, n: usize, pen: Penalties) -> Vec<u16> {
        let table = p2_table(pen);
        let mut s = vec![0u32; w * h * n];
        for (dx, dy) in [
            (1i32, 0i32),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (-1, 1),
            (1, -1),
            (-1, -1),
        ] {
            let mut l = vec![0u32; w * h * n];
            let ys: Vec<usize> = if dy >= 0 {
                (0..h).collect()
            } else {
                (0..h).rev().collect()
            };
            let xs: Vec<usize> = if dx >= 0 {
                (0..w).collect()
            } else {
                (0..w).rev().collect()
            };
            let order: Vec<(usize, usize)> = if dy == 0 {
                ys.iter().flat_map(|&y| xs.iter().map(move |&x| (x, y))).collect()
            } else {
                ys.iter().flat_map(|&y| (0..w).map(move |x| (x, y))).collect()
            };
            for (x, y) in order {
                let (px, py) = (x as i32 - dx, y as i32 - dy);
                let p = y * w + x;
                if px < 0 || py < 0 || px >= w as i32 || py >= h as i32 {
                    for d in 0..n {
                        l[p * n + d] = cost[p * n + d] as u32;
                    }
                    continue;
                }
                let q = py as usize * w + px as usize;
                let prev = &l[q * n..q * n + n].to_vec();
                let mn = *prev.iter().min().unwrap();
                let p2 = table[gray[p].abs_diff(gray[q]) as usize] as u32;
                for d in 0..n {
                    let mut best = prev[d].min(mn + p2);
                    if d > 0 {
                        best = best.min(prev[d - 1] + pen.p1 as u32);
                    }
                    if d + 1 < n {
                        best = best.min(prev[d + 1] + pen.p1 as u32);
                    }
                    l[p * n + d] = cost[p * n + d] as u32 + best - mn;
                }
            }
            for i in 0..s.len() {
                s[i] += l[i];
            }
        }
        s.into_iter().map(|v| v as u16).collect()
    }

    #[test]
    fn sweeps_equal_the_direct_recurrence() {
        let (w, h, n) = (71, 13, 9);
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as u32
        };
        let cost: Vec<u8> = (0..w * h * n).map(|_| (next() % 63) as u8).collect();
        let gray: Vec<u8> = (0..w * h).map(|_| (next() % 256) as u8).collect();
        let pen = Penalties {
            p1: 7,
            p2: 90,
            p2_gradient: 12,
        };
        let expected = reference(&cost, &gray, w, h, n, pen);
        // The chunks of a row go to whichever thread is free: the sums must not depend on it.
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            assert_eq!(
                pool.install(|| aggregate(&cost, &gray, w, h, n, pen)),
                expected,
                "{threads} threads"
            );
        }
    }
}
