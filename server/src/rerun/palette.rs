//! Colours of recordings, as RGBA bytes.

/// Weight, count or any value in [0, 1] -> dark blue, through magenta, to yellow (perceptually
/// ordered, readable on the viewer's dark background). Out-of-range values are clamped.
pub fn ramp(v: f64) -> [u8; 4] {
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
    // Three stops, linear in between.
    const STOPS: [[f64; 3]; 3] = [[40.0, 30.0, 140.0], [220.0, 50.0, 120.0], [255.0, 230.0, 40.0]];
    let (a, b, f) = if v < 0.5 {
        (STOPS[0], STOPS[1], v * 2.0)
    } else {
        (STOPS[1], STOPS[2], v * 2.0 - 1.0)
    };
    let c = |i: usize| (a[i] + (b[i] - a[i]) * f).round() as u8;
    [c(0), c(1), c(2), 255]
}

pub const ESTIMATE: [u8; 4] = [255, 255, 255, 255];
pub const DISC: [u8; 4] = [255, 255, 255, 160];
pub const NAVSHOE: [u8; 4] = [250, 140, 30, 255];
pub const PATH: [u8; 4] = [60, 200, 255, 255];
pub const TRUTH: [u8; 4] = [90, 220, 90, 255];
pub const WALL: [u8; 4] = [200, 200, 200, 255];
pub const GLASS: [u8; 4] = [120, 190, 230, 255];
pub const DOOR: [u8; 4] = [230, 170, 60, 255];
pub const STAIRS: [u8; 4] = [170, 120, 220, 255];
pub const GTP: [u8; 4] = [255, 80, 80, 255];
/// Prior counters that repel (not-allowed areas).
pub const REPEL: [u8; 4] = [200, 40, 40, 255];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_clamps() {
        assert_eq!(ramp(0.0), [40, 30, 140, 255]);
        assert_eq!(ramp(1.0), [255, 230, 40, 255]);
        assert_eq!(ramp(0.5), [220, 50, 120, 255]);
        assert_eq!(ramp(-3.0), ramp(0.0));
        assert_eq!(ramp(f64::NAN), ramp(0.0));
    }
}
