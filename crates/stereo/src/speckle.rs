//! Speckle removal: small islands of similar disparity are almost always mismatches (a patch of repeated texture,
//! a reflection), so connected regions smaller than a bound are cleared.

use crate::disparity::DisparityMap;

/// Clears 4-connected regions of fewer than `max_size` pixels whose neighbours differ by at most `max_step`.
pub fn remove_speckles(map: &mut DisparityMap, max_size: usize, max_step: f32) {
    if max_size == 0 {
        return;
    }
    let (w, h) = (map.width, map.height);
    let mut label = vec![0u32; w * h];
    let mut next_label = 0u32;
    let mut stack = Vec::new();
    let mut region = Vec::new();
    for start in 0..w * h {
        if label[start] != 0 || !map.data[start].is_finite() {
            continue;
        }
        next_label += 1;
        label[start] = next_label;
        stack.push(start);
        region.clear();
        while let Some(p) = stack.pop() {
            region.push(p);
            let (x, y) = (p % w, p / w);
            let d = map.data[p];
            let mut visit = |q: usize| {
                if label[q] == 0 && map.data[q].is_finite() && (map.data[q] - d).abs() <= max_step {
                    label[q] = next_label;
                    stack.push(q);
                }
            };
            if x > 0 {
                visit(p - 1);
            }
            if x + 1 < w {
                visit(p + 1);
            }
            if y > 0 {
                visit(p - w);
            }
            if y + 1 < h {
                visit(p + w);
            }
        }
        if region.len() < max_size {
            for &p in &region {
                map.data[p] = f32::INFINITY;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_island_goes_large_region_stays() {
        let mut m = DisparityMap::new(10, 10);
        for v in m.data.iter_mut() {
            *v = 10.0;
        }
        m.data[55] = 30.0;
        m.data[56] = 30.5;
        remove_speckles(&mut m, 3, 1.0);
        assert!(!m.data[55].is_finite() && !m.data[56].is_finite());
        assert_eq!(m.data.iter().filter(|d| d.is_finite()).count(), 98);
    }
}
