//! How to read a cloud: units, up axis, chunk size and an optional format override.

use crate::point::Point;
use std::path::Path;

/// Which axis of the file points up (`Neg*`: the file's axis points down). The cloud is
/// rotated (right-handed) so that it becomes z.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UpAxis {
    X,
    Y,
    #[default]
    Z,
    NegX,
    NegY,
    NegZ,
}

impl std::str::FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "x" => Ok(UpAxis::X),
            "y" => Ok(UpAxis::Y),
            "z" => Ok(UpAxis::Z),
            "-x" => Ok(UpAxis::NegX),
            "-y" => Ok(UpAxis::NegY),
            "-z" => Ok(UpAxis::NegZ),
            other => Err(format!("up axis must be x, y, z, -x, -y or -z, not {other:?}")),
        }
    }
}

/// A point-cloud file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Las,
    Ply,
    E57,
    Xyz,
}

impl Format {
    /// The format from the file extension (.las and .laz are both `Las`).
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "las" | "laz" => Some(Format::Las),
            "ply" => Some(Format::Ply),
            "e57" => Some(Format::E57),
            "xyz" | "pts" | "txt" | "csv" => Some(Format::Xyz),
            _ => None,
        }
    }
}

/// Options for [`crate::open`].
#[derive(Clone, Debug)]
pub struct ReadOptions {
    /// Metres per file unit: 1.0 for metres, 0.001 for millimetres.
    pub scale: f64,
    /// The file's up axis.
    pub up: UpAxis,
    /// Points per chunk.
    pub chunk_size: usize,
    /// Format override; `None` takes it from the extension.
    pub format: Option<Format>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            scale: 1.0,
            up: UpAxis::Z,
            chunk_size: 65_536,
            format: None,
        }
    }
}

impl ReadOptions {
    /// Parses a unit name ("m", "cm", "mm", "ft", "in") into metres per unit.
    pub fn scale_of_unit(unit: &str) -> Result<f64, String> {
        match unit.to_ascii_lowercase().as_str() {
            "m" | "metre" | "meter" | "metres" | "meters" => Ok(1.0),
            "cm" => Ok(0.01),
            "mm" => Ok(0.001),
            "ft" | "feet" => Ok(0.3048),
            "in" | "inch" => Ok(0.0254),
            other => Err(format!("unknown unit {other:?}: expected m, cm, mm, ft or in")),
        }
    }

    /// File coordinates to building frame: scale to metres, then rotate the up axis to z.
    pub fn apply(&self, p: &mut Point) {
        let (x, y, z) = (p.x * self.scale, p.y * self.scale, p.z * self.scale);
        (p.x, p.y, p.z) = match self.up {
            UpAxis::Z => (x, y, z),
            // Rotation of +90 degrees about x: y becomes z.
            UpAxis::Y => (x, -z, y),
            // Rotation of -90 degrees about y: x becomes z.
            UpAxis::X => (-z, y, x),
            // Rotation of 180 degrees about x: the cloud was upside down.
            UpAxis::NegZ => (x, -y, -z),
            // Rotation of -90 degrees about x: -y becomes z.
            UpAxis::NegY => (x, z, -y),
            // Rotation of +90 degrees about y: -x becomes z.
            UpAxis::NegX => (z, y, -x),
        };
    }
}
