//! The extents check: a building scan is tens of metres wide and a few storeys high. Extents
//! a thousand times too large say millimetres; a vertical extent well above the horizontal ones
//! says the up axis is wrong.

use crate::point::Bounds3;

#[derive(Clone, Debug, PartialEq)]
pub enum ExtentWarning {
    /// Extents over 2 km: the file is probably in millimetres (or centimetres).
    LooksLikeMillimetres { largest_m: f64 },
    /// The vertical extent is more than twice the larger horizontal one.
    UpAxisLooksWrong { vertical_m: f64, horizontal_m: f64 },
    /// Under 1.5 m in every direction: wrong units (feet or kilometres) or almost no points.
    TooSmall { largest_m: f64 },
}

impl std::fmt::Display for ExtentWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExtentWarning::LooksLikeMillimetres { largest_m } => write!(
                f,
                "extents of {largest_m:.0} m are too large for a building: the cloud looks like millimetres (use --units mm)"
            ),
            ExtentWarning::UpAxisLooksWrong {
                vertical_m,
                horizontal_m,
            } => write!(
                f,
                "vertical extent {vertical_m:.1} m is more than twice the horizontal {horizontal_m:.1} m: the up axis looks wrong (try --up y)"
            ),
            ExtentWarning::TooSmall { largest_m } => {
                write!(
                    f,
                    "largest extent is {largest_m:.2} m, too small for a room: check the units"
                )
            }
        }
    }
}

/// Warnings for bounds that do not look like a building in metres with z up.
pub fn check_extents(b: &Bounds3) -> Vec<ExtentWarning> {
    let [sx, sy, sz] = b.size();
    let largest = sx.max(sy).max(sz);
    let horizontal = sx.max(sy);
    let mut out = Vec::new();
    if b.is_empty() {
        return out;
    }
    if largest > 2000.0 {
        out.push(ExtentWarning::LooksLikeMillimetres { largest_m: largest });
    } else if largest < 1.5 {
        out.push(ExtentWarning::TooSmall { largest_m: largest });
    }
    if sz > 2.0 * horizontal && sz > 3.0 {
        out.push(ExtentWarning::UpAxisLooksWrong {
            vertical_m: sz,
            horizontal_m: horizontal,
        });
    }
    out
}
