//! A disparity map (pixels, the left image's), with reading and writing of PFM, Middlebury's format for them.

use std::io::Write;
use std::path::Path;

use crate::error::{Result, StereoError};

/// Disparity per left-image pixel, row-major, top row first; `f32::INFINITY` where unknown (as in Middlebury's PFM).
#[derive(Clone, Debug, PartialEq)]
pub struct DisparityMap {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl DisparityMap {
    pub fn new(width: usize, height: usize) -> DisparityMap {
        DisparityMap {
            width,
            height,
            data: vec![f32::INFINITY; width * height],
        }
    }

    pub fn get(&self, x: usize, y: usize) -> Option<f32> {
        let d = self.data[y * self.width + x];
        d.is_finite().then_some(d)
    }

    /// Share of pixels with a disparity.
    pub fn density(&self) -> f64 {
        self.data.iter().filter(|d| d.is_finite()).count() as f64 / self.data.len().max(1) as f64
    }

    /// Reads a one-channel PFM (`Pf`; either byte order; rows stored bottom to top). Non-finite values are unknown.
    pub fn read_pfm(path: &Path) -> Result<DisparityMap> {
        let bytes = std::fs::read(path).map_err(|e| StereoError::io(path, e))?;
        // The header is three whitespace-separated text lines: `Pf`, `width height`, `scale`.
        let mut pos = 0;
        let mut line = 0;
        let mut next_line = |pos: &mut usize| -> Result<String> {
            line += 1;
            let start = *pos;
            while *pos < bytes.len() && bytes[*pos] != b'\n' {
                *pos += 1;
                if *pos - start > 256 {
                    return Err(StereoError::field(path, line, "header", "header line too long"));
                }
            }
            if *pos >= bytes.len() {
                return Err(StereoError::field(path, line, "header", "file ends inside the header"));
            }
            *pos += 1;
            Ok(String::from_utf8_lossy(&bytes[start..*pos - 1]).trim().to_string())
        };
        let magic = next_line(&mut pos)?;
        match magic.as_str() {
            "Pf" => {}
            "PF" => {
                return Err(StereoError::field(
                    path,
                    1,
                    "magic",
                    "a 3-channel PFM (`PF`) is not a disparity map",
                ));
            }
            other => return Err(StereoError::field(path, 1, "magic", format!("`{other}` is not `Pf`"))),
        }
        let dims = next_line(&mut pos)?;
        let parts: Vec<&str> = dims.split_whitespace().collect();
        let dim = |i: usize, name: &str| -> Result<usize> {
            parts
                .get(i)
                .and_then(|s| s.parse::<usize>().ok())
                .filter(|&v| v > 0 && v <= 1 << 16)
                .ok_or_else(|| StereoError::field(path, 2, name, format!("`{dims}` does not give a size in 1..=65536")))
        };
        let (width, height) = (dim(0, "width")?, dim(1, "height")?);
        let scale_text = next_line(&mut pos)?;
        let scale: f32 = scale_text
            .parse()
            .ok()
            .filter(|s: &f32| s.is_finite() && *s != 0.0)
            .ok_or_else(|| StereoError::field(path, 3, "scale", format!("`{scale_text}` is not a non-zero number")))?;
        let n = width * height;
        let body = &bytes[pos..];
        if body.len() != 4 * n {
            return Err(StereoError::file(
                path,
                format!(
                    "{width}x{height} floats need {} bytes after the header, found {}",
                    4 * n,
                    body.len()
                ),
            ));
        }
        let mut data = vec![0.0f32; n];
        for (i, chunk) in body.chunks_exact(4).enumerate() {
            let b = [chunk[0], chunk[1], chunk[2], chunk[3]];
            let v = if scale < 0.0 {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            };
            let (x, y_from_bottom) = (i % width, i / width);
            data[(height - 1 - y_from_bottom) * width + x] = if v.is_finite() { v } else { f32::INFINITY };
        }
        Ok(DisparityMap { width, height, data })
    }

    /// Writes a little-endian one-channel PFM, rows bottom to top, `inf` where unknown.
    pub fn write_pfm(&self, path: &Path) -> Result<()> {
        let mut out = Vec::with_capacity(32 + 4 * self.data.len());
        write!(out, "Pf\n{} {}\n-1.0\n", self.width, self.height).expect("writing to memory");
        for y in (0..self.height).rev() {
            for &d in &self.data[y * self.width..][..self.width] {
                out.extend_from_slice(&d.to_le_bytes());
            }
        }
        std::fs::write(path, out).map_err(|e| StereoError::io(path, e))
    }

    /// Writes a false-colour PNG: blue (small disparity: far) to red (large disparity: near) over `[lo, hi]`,
    /// black where unknown. With `None` the range is the map's own.
    pub fn write_png(&self, path: &Path, range: Option<(f32, f32)>) -> Result<()> {
        let (lo, hi) = range.unwrap_or_else(|| {
            self.data
                .iter()
                .filter(|d| d.is_finite())
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &d| (a.min(d), b.max(d)))
        });
        let span = if hi > lo { hi - lo } else { 1.0 };
        let mut rgb = Vec::with_capacity(3 * self.data.len());
        for &d in &self.data {
            let c = if d.is_finite() {
                turbo(((d - lo) / span).clamp(0.0, 1.0))
            } else {
                [0, 0, 0]
            };
            rgb.extend_from_slice(&c);
        }
        crate::image::write_rgb_png(path, self.width, self.height, &rgb)
    }
}

/// Google's Turbo colour map (Mikhailov 2019), its published polynomial approximation.
fn turbo(t: f32) -> [u8; 3] {
    let t = t as f64;
    let r =
        0.13572138 + t * (4.61539260 + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
    let g = 0.09140261 + t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
    let b =
        0.10667330 + t * (12.64194608 + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
    let to8 = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [to8(r), to8(g), to8(b)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pfm_round_trip_keeps_values_and_unknowns() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.pfm");
        let mut m = DisparityMap::new(3, 2);
        m.data = vec![1.5, f32::INFINITY, 3.0, 4.25, 5.0, 6.0];
        m.write_pfm(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(b"Pf\n3 2\n-1.0\n"));
        // the bottom row comes first in the file
        assert_eq!(&bytes[12..16], &4.25f32.to_le_bytes());
        assert_eq!(DisparityMap::read_pfm(&path).unwrap(), m);
        m.write_png(&dir.path().join("d.png"), None).unwrap();
    }

    #[test]
    fn truncated_pfm_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.pfm");
        std::fs::write(&path, b"Pf\n3 2\n-1.0\n\0\0\0\0").unwrap();
        let e = DisparityMap::read_pfm(&path).unwrap_err().to_string();
        assert!(e.contains("need 24 bytes") && e.contains("found 4"), "{e}");
        std::fs::write(&path, b"Pf\n3 x\n-1.0\n").unwrap();
        let e = DisparityMap::read_pfm(&path).unwrap_err().to_string();
        assert!(e.contains(":2: field `height`"), "{e}");
    }
}
