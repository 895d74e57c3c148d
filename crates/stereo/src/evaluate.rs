//! Accuracy of a disparity map against ground truth, as the Middlebury benchmark counts it: on the pixels with
//! ground truth, the share of output pixels off by more than a threshold (bad-2.0), the density, the bad rate with
//! unfilled pixels counted as errors, and the average error.

use crate::disparity::DisparityMap;

/// Figures of one map against its ground truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accuracy {
    /// Pixels with ground truth.
    pub known: usize,
    /// Of those, pixels the map gives a disparity for.
    pub output: usize,
    /// Share of output pixels with |d - truth| > threshold.
    pub bad_output: f64,
    /// Share of known pixels that are either missing or off by more than the threshold.
    pub bad_all: f64,
    /// output / known.
    pub density: f64,
    /// Mean |d - truth| over output pixels, pixels.
    pub average_error: f64,
}

/// Compares `map` with `truth` (same size) at `threshold` pixels.
pub fn accuracy(map: &DisparityMap, truth: &DisparityMap, threshold: f32) -> Accuracy {
    assert_eq!(
        (map.width, map.height),
        (truth.width, truth.height),
        "map and ground truth differ in size"
    );
    let (mut known, mut output, mut bad, mut sum) = (0usize, 0usize, 0usize, 0.0f64);
    for (&d, &t) in map.data.iter().zip(&truth.data) {
        if !t.is_finite() {
            continue;
        }
        known += 1;
        if d.is_finite() {
            output += 1;
            let e = (d - t).abs();
            sum += e as f64;
            if e > threshold {
                bad += 1;
            }
        }
    }
    let k = known.max(1) as f64;
    let o = output.max(1) as f64;
    Accuracy {
        known,
        output,
        bad_output: bad as f64 / o,
        bad_all: (bad + known - output) as f64 / k,
        density: output as f64 / k,
        average_error: sum / o,
    }
}
