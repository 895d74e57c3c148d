//! Middlebury `calib.txt`: the two cameras' intrinsics, the baseline and the disparity offset of a rectified pair,
//! which turn a disparity into a depth.

use std::path::Path;

use crate::error::{Result, StereoError};

/// Calibration of a rectified pair in Middlebury's layout (`cam0=[f 0 cx; 0 f cy; 0 0 1]`, `cam1=...`, `doffs`,
/// `baseline` in millimetres, `width`, `height`, `ndisp`).
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// Focal length in pixels (cam0's).
    pub focal: f64,
    /// Principal point of the left camera, pixels.
    pub cx: f64,
    pub cy: f64,
    /// Difference of the principal points' x (cam1 - cam0), pixels.
    pub doffs: f64,
    /// Distance of the two camera centres, metres (the file gives millimetres).
    pub baseline: f64,
    pub width: usize,
    pub height: usize,
    /// A bound on the disparities in the scene (exclusive), pixels.
    pub ndisp: usize,
}

impl Calibration {
    /// Depth in metres along the optical axis for disparity `d` (pixels).
    pub fn depth(&self, d: f64) -> f64 {
        self.baseline * self.focal / (d + self.doffs)
    }

    /// The point in the left camera's frame (x right, y down, z forward; metres) seen at pixel (u, v) with
    /// disparity `d`.
    pub fn point(&self, u: f64, v: f64, d: f64) -> [f64; 3] {
        let z = self.depth(d);
        [(u - self.cx) * z / self.focal, (v - self.cy) * z / self.focal, z]
    }

    /// Checks that the calibration describes images of this size.
    pub fn check_size(&self, path: &Path, width: usize, height: usize) -> Result<()> {
        if self.width != width || self.height != height {
            return Err(StereoError::file(
                path,
                format!(
                    "the calibration is for {}x{} images but the images are {width}x{height}",
                    self.width, self.height
                ),
            ));
        }
        Ok(())
    }

    /// Reads a Middlebury `calib.txt`.
    pub fn read(path: &Path) -> Result<Calibration> {
        let text = std::fs::read_to_string(path).map_err(|e| StereoError::io(path, e))?;
        Calibration::parse(path, &text)
    }

    /// Parses the text of a `calib.txt`; `path` only names it in errors.
    pub fn parse(path: &Path, text: &str) -> Result<Calibration> {
        let mut cam0: Option<([f64; 9], usize)> = None;
        let mut cam1: Option<([f64; 9], usize)> = None;
        let mut scalars: Vec<(&str, f64, usize)> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let raw = raw.trim();
            if raw.is_empty() || raw.starts_with('#') {
                continue;
            }
            let Some((key, value)) = raw.split_once('=') else {
                return Err(StereoError::field(
                    path,
                    line,
                    "name=value",
                    format!("`{}` has no `=`", short(raw)),
                ));
            };
            let (key, value) = (key.trim(), value.trim());
            match key {
                "cam0" | "cam1" => {
                    let m = parse_matrix(path, line, key, value)?;
                    if key == "cam0" {
                        cam0 = Some((m, line));
                    } else {
                        cam1 = Some((m, line));
                    }
                }
                _ => {
                    let v: f64 = value
                        .parse()
                        .map_err(|_| StereoError::field(path, line, key, format!("`{value}` is not a number")))?;
                    if !v.is_finite() {
                        return Err(StereoError::field(path, line, key, "not a finite number"));
                    }
                    scalars.push((key, v, line));
                }
            }
        }
        let last = text.lines().count().max(1);
        let missing = |field: &str| StereoError::field(path, last, field, "missing");
        let (cam0, line0) = cam0.ok_or_else(|| missing("cam0"))?;
        let scalar = |name: &str| -> Result<(f64, usize)> {
            scalars
                .iter()
                .rev()
                .find(|(k, _, _)| *k == name)
                .map(|&(_, v, l)| (v, l))
                .ok_or_else(|| missing(name))
        };
        let positive_int = |name: &str| -> Result<usize> {
            let (v, l) = scalar(name)?;
            if v < 1.0 || v.fract() != 0.0 || v > 1.0e6 {
                return Err(StereoError::field(
                    path,
                    l,
                    name,
                    format!("{v} is not a positive whole number"),
                ));
            }
            Ok(v as usize)
        };
        let focal = cam0[0];
        if focal <= 0.0 {
            return Err(StereoError::field(
                path,
                line0,
                "cam0",
                "the focal length must be positive",
            ));
        }
        if (cam0[4] - focal).abs() > 1e-6 * focal {
            return Err(StereoError::field(
                path,
                line0,
                "cam0",
                "fx and fy differ: the pair is not rectified for square pixels",
            ));
        }
        if let Some((m, l)) = cam1
            && ((m[0] - focal).abs() > 1e-6 * focal || (m[5] - cam0[5]).abs() > 1e-6 * focal)
        {
            return Err(StereoError::field(
                path,
                l,
                "cam1",
                "focal length or principal-point row differs from cam0: not a rectified pair",
            ));
        }
        let (doffs, doffs_line) = scalar("doffs")?;
        if let Some((m, l)) = cam1
            && (m[2] - cam0[2] - doffs).abs() > 1e-3
        {
            return Err(StereoError::field(
                path,
                l.max(doffs_line),
                "doffs",
                format!("{doffs} is not cam1's cx - cam0's cx ({})", m[2] - cam0[2]),
            ));
        }
        let (baseline_mm, baseline_line) = scalar("baseline")?;
        if baseline_mm <= 0.0 {
            return Err(StereoError::field(
                path,
                baseline_line,
                "baseline",
                "must be positive (millimetres)",
            ));
        }
        Ok(Calibration {
            focal,
            cx: cam0[2],
            cy: cam0[5],
            doffs,
            baseline: baseline_mm / 1000.0,
            width: positive_int("width")?,
            height: positive_int("height")?,
            ndisp: positive_int("ndisp")?,
        })
    }

    /// The `calib.txt` text of this calibration.
    pub fn to_text(&self) -> String {
        let f = self.focal;
        format!(
            "cam0=[{f} 0 {cx}; 0 {f} {cy}; 0 0 1]\ncam1=[{f} 0 {cx1}; 0 {f} {cy}; 0 0 1]\ndoffs={doffs}\nbaseline={b}\nwidth={w}\nheight={h}\nndisp={n}\n",
            cx = self.cx,
            cy = self.cy,
            cx1 = self.cx + self.doffs,
            doffs = self.doffs,
            b = self.baseline * 1000.0,
            w = self.width,
            h = self.height,
            n = self.ndisp
        )
    }
}

/// The start of a long line, for error messages.
fn short(line: &str) -> String {
    if line.chars().count() > 40 {
        format!("{}...", line.chars().take(40).collect::<String>())
    } else {
        line.to_string()
    }
}

/// Parses `[a b c; d e f; g h i]`.
fn parse_matrix(path: &Path, line: usize, key: &str, value: &str) -> Result<[f64; 9]> {
    let inner = value
        .strip_prefix('[')
        .and_then(|v| v.strip_suffix(']'))
        .ok_or_else(|| StereoError::field(path, line, key, "expected `[f 0 cx; 0 f cy; 0 0 1]`"))?;
    let mut m = [0.0; 9];
    let mut n = 0;
    for (r, row) in inner.split(';').enumerate() {
        let cells: Vec<&str> = row.split_whitespace().collect();
        if r >= 3 || cells.len() != 3 {
            return Err(StereoError::field(
                path,
                line,
                key,
                "expected a 3x3 matrix `[a b c; d e f; g h i]`",
            ));
        }
        for c in cells {
            m[n] = c
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| StereoError::field(path, line, key, format!("`{c}` is not a number")))?;
            n += 1;
        }
    }
    if n != 9 {
        return Err(StereoError::field(path, line, key, "expected a 3x3 matrix"));
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MOTORCYCLE: &str = "cam0=[994.978 0 311.193; 0 994.978 254.877; 0 0 1]\ncam1=[994.978 0 342.279; 0 994.978 254.877; 0 0 1]\ndoffs=31.086\nbaseline=193.001\nwidth=741\nheight=500\nndisp=72\n";

    #[test]
    fn reads_middlebury_layout() {
        let c = Calibration::parse(Path::new("calib.txt"), MOTORCYCLE).unwrap();
        assert_eq!((c.width, c.height, c.ndisp), (741, 500, 72));
        assert!((c.baseline - 0.193001).abs() < 1e-12);
        // d = 40 px: z = 0.193001 * 994.978 / 71.086 m
        assert!((c.depth(40.0) - 2.70140).abs() < 1e-4, "{}", c.depth(40.0));
        let again = Calibration::parse(Path::new("x"), &c.to_text()).unwrap();
        assert!((again.baseline - c.baseline).abs() < 1e-12 && again.doffs == c.doffs);
    }

    #[test]
    fn errors_name_line_and_field() {
        let text = MOTORCYCLE.replace("baseline=193.001", "baseline=abc");
        let e = Calibration::parse(Path::new("calib.txt"), &text)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "calib.txt:4: field `baseline`: `abc` is not a number");
        let text = MOTORCYCLE.replace("ndisp=72\n", "");
        let e = Calibration::parse(Path::new("calib.txt"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("field `ndisp`: missing"), "{e}");
        let text = MOTORCYCLE.replace("0 994.978 254.877; 0 0 1]\ncam1", "0 994.978; 0 0 1]\ncam1");
        let e = Calibration::parse(Path::new("calib.txt"), &text)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("calib.txt:1: field `cam0`"), "{e}");
    }
}
