//! The poses file of a posed sequence (docs/formats.md, "Stereo poses file"): one line per rectified pair naming
//! its two images and the left camera's pose, either in the building frame or in WGS84 through the file's
//! geo-reference.

use std::path::{Path, PathBuf};

use crate::cloud::Pose;
use crate::error::{Result, StereoError};

/// Where the building frame sits on the earth: the WGS84 position and ellipsoidal height of its origin and the
/// rotation of its x axis from east, counter-clockwise (as in the floor plan's `georef`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoReference {
    pub lat: f64,
    pub lon: f64,
    pub height: f64,
    pub rotation_deg: f64,
}

impl GeoReference {
    /// A WGS84 position (degrees, metres) in the building frame, through map_3d's WGS84 geodetic -> ENU.
    pub fn to_building(&self, lat: f64, lon: f64, height: f64) -> [f64; 3] {
        let (e, n, u) = map_3d::geodetic2enu(
            lat.to_radians(),
            lon.to_radians(),
            height,
            self.lat.to_radians(),
            self.lon.to_radians(),
            self.height,
            map_3d::Ellipsoid::WGS84,
        );
        let r = self.enu_to_building();
        std::array::from_fn(|i| r[i][0] * e + r[i][1] * n + r[i][2] * u)
    }

    /// The rotation taking east-north-up axes to the building's (a turn about up by -rotation).
    pub fn enu_to_building(&self) -> [[f64; 3]; 3] {
        let (s, c) = self.rotation_deg.to_radians().sin_cos();
        [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]
    }
}

/// One pair of a sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct PosedPair {
    pub left: PathBuf,
    pub right: PathBuf,
    /// Left camera to building frame.
    pub pose: Pose,
    /// The line of the poses file it came from.
    pub line: usize,
}

/// A parsed poses file.
#[derive(Clone, Debug, PartialEq)]
pub struct PosesFile {
    pub georef: Option<GeoReference>,
    pub pairs: Vec<PosedPair>,
}

/// Largest departure of R^T R from the identity accepted as a rotation (rounding in a text file).
const ORTHONORMAL_TOLERANCE: f64 = 1e-3;

impl PosesFile {
    /// Reads a poses file; image names are relative to its folder. Every image must exist.
    pub fn read(path: &Path) -> Result<PosesFile> {
        let text = std::fs::read_to_string(path).map_err(|e| StereoError::io(path, e))?;
        let poses = PosesFile::parse(path, &text)?;
        for pair in &poses.pairs {
            for (field, image) in [("left", &pair.left), ("right", &pair.right)] {
                if !image.is_file() {
                    return Err(StereoError::field(
                        path,
                        pair.line,
                        field,
                        format!("image {} does not exist", image.display()),
                    ));
                }
            }
        }
        Ok(poses)
    }

    /// Parses the text of a poses file at `path` (which names it in errors and anchors the image names).
    pub fn parse(path: &Path, text: &str) -> Result<PosesFile> {
        let base = path.parent().unwrap_or(Path::new("."));
        let mut georef = None;
        let mut pairs = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            let tokens: Vec<&str> = content.split_whitespace().collect();
            let number = |k: usize, field: &str| -> Result<f64> {
                let t = tokens
                    .get(k)
                    .ok_or_else(|| StereoError::field(path, line, field, "missing"))?;
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| StereoError::field(path, line, field, format!("`{t}` is not a number")))
            };
            if tokens[0] == "georef" {
                if !pairs.is_empty() || georef.is_some() {
                    return Err(StereoError::field(
                        path,
                        line,
                        "georef",
                        "must come once, before the first pair",
                    ));
                }
                if tokens.len() != 5 {
                    return Err(StereoError::field(
                        path,
                        line,
                        "georef",
                        "expected `georef LAT LON HEIGHT ROTATION_DEG`",
                    ));
                }
                let g = GeoReference {
                    lat: number(1, "lat")?,
                    lon: number(2, "lon")?,
                    height: number(3, "height")?,
                    rotation_deg: number(4, "rotation_deg")?,
                };
                if g.lat.abs() > 90.0 || g.lon.abs() > 180.0 {
                    return Err(StereoError::field(
                        path,
                        line,
                        "lat",
                        "latitude or longitude out of range",
                    ));
                }
                georef = Some(g);
                continue;
            }
            let wgs84 = tokens.get(11) == Some(&"wgs84");
            let expected = if wgs84 { 15 } else { 14 };
            if tokens.len() != expected {
                return Err(StereoError::field(
                    path,
                    line,
                    "pair",
                    format!(
                        "expected `LEFT RIGHT r11 r12 r13 r21 r22 r23 r31 r32 r33 TX TY TZ` or `... r33 wgs84 LAT LON HEIGHT`, found {} fields",
                        tokens.len()
                    ),
                ));
            }
            let mut rotation = [[0.0; 3]; 3];
            for (k, cell) in rotation.iter_mut().flatten().enumerate() {
                *cell = number(2 + k, &format!("r{}{}", k / 3 + 1, k % 3 + 1))?;
            }
            check_rotation(path, line, &rotation)?;
            let pose = if wgs84 {
                let g = georef.ok_or_else(|| {
                    StereoError::field(path, line, "wgs84", "a WGS84 pose needs a `georef` line before it")
                })?;
                let (lat, lon, height) = (number(12, "lat")?, number(13, "lon")?, number(14, "height")?);
                if lat.abs() > 90.0 || lon.abs() > 180.0 {
                    return Err(StereoError::field(
                        path,
                        line,
                        "lat",
                        "latitude or longitude out of range",
                    ));
                }
                let r = g.enu_to_building();
                Pose {
                    rotation: std::array::from_fn(|i| {
                        std::array::from_fn(|j| (0..3).map(|k| r[i][k] * rotation[k][j]).sum())
                    }),
                    translation: g.to_building(lat, lon, height),
                }
            } else {
                Pose {
                    rotation,
                    translation: [number(11, "tx")?, number(12, "ty")?, number(13, "tz")?],
                }
            };
            pairs.push(PosedPair {
                left: base.join(tokens[0]),
                right: base.join(tokens[1]),
                pose,
                line,
            });
        }
        if pairs.is_empty() {
            return Err(StereoError::file(
                path,
                "no pairs: a poses file needs one line per rectified pair",
            ));
        }
        Ok(PosesFile { georef, pairs })
    }
}

/// A proper rotation: orthonormal rows and determinant +1.
fn check_rotation(path: &Path, line: usize, r: &[[f64; 3]; 3]) -> Result<()> {
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            let dot: f64 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
            worst = worst.max((dot - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    if worst > ORTHONORMAL_TOLERANCE || det < 0.0 {
        return Err(StereoError::field(
            path,
            line,
            "rotation",
            format!("not a rotation matrix (R^T R departs from I by {worst:.3}, determinant {det:.3})"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn building_and_wgs84_poses() {
        let text = "# two pairs\ngeoref 48.0845 11.281 600 90\n\
                    l0.png r0.png 1 0 0 0 1 0 0 0 1 1 2 3\n\
                    l1.png r1.png 1 0 0 0 1 0 0 0 1 wgs84 48.0845 11.281 601.5 # 1.5 m up\n";
        let p = PosesFile::parse(Path::new("/data/poses.txt"), text).unwrap();
        assert_eq!(p.pairs.len(), 2);
        assert_eq!(p.pairs[0].left, Path::new("/data/l0.png"));
        assert_eq!(p.pairs[0].pose.translation, [1.0, 2.0, 3.0]);
        let t = p.pairs[1].pose.translation;
        assert!(
            t[0].abs() < 1e-6 && t[1].abs() < 1e-6 && (t[2] - 1.5).abs() < 1e-6,
            "{t:?}"
        );
        // the building x axis points north: east is building -y
        let g = p.georef.unwrap();
        let east = g.to_building(
            48.0845,
            11.281 + 10.0 / (111_320.0 * 48.0845f64.to_radians().cos()),
            600.0,
        );
        assert!(east[0].abs() < 0.05 && (east[1] + 10.0).abs() < 0.05, "{east:?}");
        assert_eq!(p.pairs[1].pose.rotation[1][0], -1.0);
    }

    #[test]
    fn bad_lines_name_line_and_field() {
        let path = Path::new("poses.txt");
        let e = PosesFile::parse(path, "a.png b.png 1 0 0 0 2 0 0 0 1 0 0 0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("poses.txt:1: field `rotation`: not a rotation matrix"),
            "{e}"
        );
        let e = PosesFile::parse(path, "\na.png b.png 1 0 0 0 1 0 0 0 -1 0 0 0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("poses.txt:2: field `rotation`") && e.contains("determinant -1"),
            "{e}"
        );
        let e = PosesFile::parse(path, "a.png b.png 1 0 0 0 1 0 0 x 1 0 0 0\n")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "poses.txt:1: field `r32`: `x` is not a number");
        let e = PosesFile::parse(path, "a.png b.png 1 0 0 0 1 0 0 0 1 wgs84 48 11 600\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("field `wgs84`: a WGS84 pose needs a `georef` line"), "{e}");
        let e = PosesFile::parse(path, "a.png b.png 1 0 0\n").unwrap_err().to_string();
        assert!(e.contains(":1: field `pair`") && e.contains("found 5 fields"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("poses.txt");
        std::fs::write(&file, "left.png right.png 1 0 0 0 1 0 0 0 1 0 0 0\n").unwrap();
        let e = PosesFile::read(&file).unwrap_err().to_string();
        assert!(
            e.contains("poses.txt:1: field `left`: image") && e.ends_with("left.png does not exist"),
            "{e}"
        );
    }
}
