//! LAS and LAZ through the `las` crate (LAZ through its `laz` feature), read in chunks.

use crate::error::{Error, Result};
use crate::point::{Bounds3, Point};
use crate::source::{FileInfo, RawReader};
use std::path::{Path, PathBuf};

pub(crate) struct LasReader {
    path: PathBuf,
    reader: las::Reader,
    remaining: u64,
}

pub(crate) fn open(path: &Path) -> Result<(Box<dyn RawReader>, FileInfo)> {
    let reader = las::Reader::from_path(path).map_err(|e| Error::format(path, format!("LAS: {e}")))?;
    let header = reader.header();
    let b = header.bounds();
    let bounds = Bounds3 {
        min: [b.min.x, b.min.y, b.min.z],
        max: [b.max.x, b.max.y, b.max.z],
    };
    let info = FileInfo {
        point_count: Some(header.number_of_points()),
        bounds: Some(bounds),
        has_color: header.point_format().has_color,
    };
    let remaining = header.number_of_points();
    Ok((
        Box::new(LasReader {
            path: path.to_path_buf(),
            reader,
            remaining,
        }),
        info,
    ))
}

impl RawReader for LasReader {
    fn read(&mut self, out: &mut Vec<Point>, max: usize) -> Result<usize> {
        let n = self.remaining.min(max as u64);
        if n == 0 {
            return Ok(0);
        }
        let data = self
            .reader
            .read_points(n)
            .map_err(|e| Error::format(&self.path, format!("LAS points: {e}")))?;
        if data.is_empty() {
            let problem = format!(
                "LAS: the header declares {} more points than the file holds",
                self.remaining
            );
            return Err(Error::format(&self.path, problem));
        }
        let start = out.len();
        for p in data.points() {
            let p = p.map_err(|e| Error::format(&self.path, format!("LAS point: {e}")))?;
            let rgb = p.color.map(|c| eight_bit([c.red, c.green, c.blue]));
            out.push(Point {
                x: p.x,
                y: p.y,
                z: p.z,
                rgb,
            });
        }
        self.remaining -= (out.len() - start) as u64;
        Ok(out.len() - start)
    }
}

/// LAS colour is 16 bits a channel; many writers store 8-bit values in it, kept as they are.
fn eight_bit(c: [u16; 3]) -> [u8; 3] {
    if c.iter().all(|&v| v <= 255) {
        c.map(|v| v as u8)
    } else {
        c.map(|v| (v >> 8) as u8)
    }
}
