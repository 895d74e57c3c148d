//! Pass 1: stream the input to a raw temporary file while measuring its bounds, so the input
//! iterator is read once and memory stays flat however large the cloud is.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use crate::geometry::Bounds;
use crate::{Error, Point};

/// Bytes of one spooled point: x, y, z as f64, then r, g, b as u16, then a flag "has rgb".
const RECORD: usize = 8 * 3 + 2 * 3 + 1;

/// The spooled input: where it is, how many points, their bounds, whether any carried colour.
pub struct Spool {
    pub path: PathBuf,
    pub points: u64,
    pub bounds: Bounds,
    pub has_rgb: bool,
    /// Per-channel colour range over the points that had colour.
    pub rgb_min: [u16; 3],
    pub rgb_max: [u16; 3],
}

/// Reads every chunk, checks each point, and writes it to `path`.
pub fn write<I, E>(input: I, given: Option<&Bounds>, path: &Path, mut progress: impl FnMut(u64)) -> Result<Spool, Error>
where
    I: IntoIterator<Item = Result<Vec<Point>, E>>,
    E: std::fmt::Display,
{
    let file = File::create(path).map_err(Error::io(path))?;
    let mut out = BufWriter::with_capacity(1 << 20, file);
    let mut bounds = Bounds::empty();
    let (mut points, mut has_rgb) = (0u64, false);
    let (mut rgb_min, mut rgb_max) = ([u16::MAX; 3], [0u16; 3]);
    for (chunk, result) in input.into_iter().enumerate() {
        let chunk_points = result.map_err(|e| Error::Input {
            chunk: chunk as u64,
            message: e.to_string(),
        })?;
        for point in chunk_points {
            check(&point, points, given)?;
            bounds.grow(point.position);
            if let Some(rgb) = point.rgb {
                has_rgb = true;
                for c in 0..3 {
                    rgb_min[c] = rgb_min[c].min(rgb[c]);
                    rgb_max[c] = rgb_max[c].max(rgb[c]);
                }
            }
            out.write_all(&encode(&point)).map_err(Error::io(path))?;
            points += 1;
        }
        progress(points);
    }
    out.flush().map_err(Error::io(path))?;
    if points == 0 {
        return Err(Error::Empty);
    }
    Ok(Spool {
        path: path.to_path_buf(),
        points,
        bounds,
        has_rgb,
        rgb_min,
        rgb_max,
    })
}

/// A point must be finite and, when the caller gave bounds, inside them.
fn check(point: &Point, index: u64, given: Option<&Bounds>) -> Result<(), Error> {
    for (a, axis) in ['x', 'y', 'z'].into_iter().enumerate() {
        let value = point.position[a];
        if !value.is_finite() {
            return Err(Error::NonFinite { index, axis, value });
        }
    }
    match given {
        Some(b) if !b.contains(point.position) => Err(Error::OutsideBounds {
            index,
            position: point.position,
            min: b.min,
            max: b.max,
        }),
        _ => Ok(()),
    }
}

fn encode(point: &Point) -> [u8; RECORD] {
    let mut record = [0u8; RECORD];
    for a in 0..3 {
        record[a * 8..a * 8 + 8].copy_from_slice(&point.position[a].to_le_bytes());
    }
    if let Some(rgb) = point.rgb {
        for c in 0..3 {
            record[24 + c * 2..26 + c * 2].copy_from_slice(&rgb[c].to_le_bytes());
        }
        record[30] = 1;
    }
    record
}

fn decode(record: &[u8; RECORD]) -> Point {
    let f = |a: usize| f64::from_le_bytes(record[a * 8..a * 8 + 8].try_into().expect("8 bytes"));
    let c = |i: usize| u16::from_le_bytes([record[24 + i * 2], record[25 + i * 2]]);
    Point {
        position: [f(0), f(1), f(2)],
        rgb: (record[30] == 1).then(|| [c(0), c(1), c(2)]),
    }
}

impl Spool {
    /// Streams the spooled points back, in input order.
    pub fn read(&self, mut visit: impl FnMut(Point) -> Result<(), Error>) -> Result<(), Error> {
        let file = File::open(&self.path).map_err(Error::io(&self.path))?;
        let mut input = BufReader::with_capacity(1 << 20, file);
        let mut record = [0u8; RECORD];
        for _ in 0..self.points {
            input.read_exact(&mut record).map_err(Error::io(&self.path))?;
            visit(decode(&record))?;
        }
        Ok(())
    }
}
