//! Hole filling: pixels left without a disparity (occlusions, removed speckles) mostly belong to the background
//! behind a depth edge, so each is given the smaller (farther) of the nearest valid disparities to its left and
//! right, and, where a row has none, the nearest above or below.

use crate::disparity::DisparityMap;

/// Fills every unknown pixel of a map that has at least one known pixel.
pub fn fill_holes(map: &mut DisparityMap) {
    let (w, h) = (map.width, map.height);
    let mut filled = map.data.clone();
    for y in 0..h {
        let row = &map.data[y * w..][..w];
        let mut left = vec![f32::INFINITY; w];
        let mut last = f32::INFINITY;
        for x in 0..w {
            if row[x].is_finite() {
                last = row[x];
            }
            left[x] = last;
        }
        let mut last = f32::INFINITY;
        for x in (0..w).rev() {
            if row[x].is_finite() {
                last = row[x];
            } else {
                filled[y * w + x] = left[x].min(last);
            }
        }
    }
    // Rows with no valid pixel at all: take the nearest row that has.
    for x in 0..w {
        let mut last = f32::INFINITY;
        for y in 0..h {
            let v = &mut filled[y * w + x];
            if v.is_finite() {
                last = *v;
            } else {
                *v = last;
            }
        }
        let mut last = f32::INFINITY;
        for y in (0..h).rev() {
            let v = &mut filled[y * w + x];
            if v.is_finite() {
                last = *v;
            } else {
                *v = last;
            }
        }
    }
    map.data = filled;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_take_the_background() {
        let mut m = DisparityMap::new(5, 2);
        m.data = vec![
            20.0,
            f32::INFINITY,
            f32::INFINITY,
            8.0,
            8.0,
            f32::INFINITY,
            5.0,
            f32::INFINITY,
            f32::INFINITY,
            f32::INFINITY,
        ];
        fill_holes(&mut m);
        assert_eq!(m.data, vec![20.0, 8.0, 8.0, 8.0, 8.0, 5.0, 5.0, 5.0, 5.0, 5.0]);
    }
}
