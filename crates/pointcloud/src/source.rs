//! The [`PointSource`] trait (a cloud read chunk by chunk, with rewind for a second pass),
//! [`open`] for files and [`VecSource`] for points already in memory (tests, synthetic scans).

use crate::error::{Error, Result};
use crate::options::{Format, ReadOptions};
use crate::point::{Bounds3, Point};
use std::path::{Path, PathBuf};

/// What a cloud says about itself before it is read.
#[derive(Clone, Debug)]
pub struct Header {
    pub path: PathBuf,
    pub format: Format,
    /// Point count from the file header, when the format has one.
    pub point_count: Option<u64>,
    /// Bounds from the file header in the building frame, when the format has them.
    pub bounds: Option<Bounds3>,
    pub has_color: bool,
}

/// A cloud read in chunks, so that it never has to sit in memory whole.
pub trait PointSource {
    fn header(&self) -> &Header;
    /// Clears `out` and fills it with the next chunk; `Ok(false)` once the cloud is exhausted.
    fn next_chunk(&mut self, out: &mut Vec<Point>) -> Result<bool>;
    /// Starts again from the first point, for another pass over the cloud.
    fn rewind(&mut self) -> Result<()>;
    /// Points skipped so far because a coordinate was NaN or infinite.
    fn skipped_non_finite(&self) -> u64 {
        0
    }
    /// Problems found while reading that did not stop it (e.g. data past the declared count).
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }
}

/// What a format reader knows from the file header.
pub(crate) struct FileInfo {
    pub point_count: Option<u64>,
    pub bounds: Option<Bounds3>,
    pub has_color: bool,
}

/// One format's reader, yielding points in file coordinates.
pub(crate) trait RawReader {
    /// Appends up to `max` points to `out`; returns how many (0 at the end of the cloud).
    fn read(&mut self, out: &mut Vec<Point>, max: usize) -> Result<usize>;
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }
}

/// A point-cloud file opened with [`open`].
pub struct Cloud {
    header: Header,
    options: ReadOptions,
    raw: Box<dyn RawReader>,
    skipped: u64,
}

/// Opens a point-cloud file; the format comes from `options.format` or the extension.
pub fn open(path: impl AsRef<Path>, options: &ReadOptions) -> Result<Cloud> {
    let path = path.as_ref();
    let format = match options.format.or_else(|| Format::from_path(path)) {
        Some(f) => f,
        None => {
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_string();
            return Err(Error::UnknownFormat {
                path: path.to_path_buf(),
                ext,
            });
        }
    };
    let (raw, info) = open_raw(path, format)?;
    let bounds = info.bounds.map(|b| transform_bounds(&b, options));
    let header = Header {
        path: path.to_path_buf(),
        format,
        point_count: info.point_count,
        bounds,
        has_color: info.has_color,
    };
    Ok(Cloud {
        header,
        options: options.clone(),
        raw,
        skipped: 0,
    })
}

fn open_raw(path: &Path, format: Format) -> Result<(Box<dyn RawReader>, FileInfo)> {
    match format {
        Format::Ply => crate::ply::open(path),
        Format::Xyz => crate::xyz::open(path),
        Format::Las => crate::las_file::open(path),
        Format::E57 => crate::e57_file::open(path),
    }
}

/// The file's bounds in the building frame: transform the eight corners.
fn transform_bounds(b: &Bounds3, options: &ReadOptions) -> Bounds3 {
    let mut out = Bounds3::empty();
    for i in 0..8 {
        let pick = |axis: usize| if i & (1 << axis) == 0 { b.min[axis] } else { b.max[axis] };
        let mut p = Point::new(pick(0), pick(1), pick(2));
        options.apply(&mut p);
        out.add(&p);
    }
    out
}

impl PointSource for Cloud {
    fn header(&self) -> &Header {
        &self.header
    }

    fn next_chunk(&mut self, out: &mut Vec<Point>) -> Result<bool> {
        out.clear();
        while out.is_empty() {
            if self.raw.read(out, self.options.chunk_size.max(1))? == 0 {
                return Ok(false);
            }
            // Points with NaN or infinite coordinates are dropped, and counted.
            let before = out.len();
            out.retain(Point::is_finite);
            self.skipped += (before - out.len()) as u64;
        }
        for p in out.iter_mut() {
            self.options.apply(p);
        }
        Ok(true)
    }

    fn rewind(&mut self) -> Result<()> {
        self.raw = open_raw(&self.header.path, self.header.format)?.0;
        self.skipped = 0;
        Ok(())
    }

    fn skipped_non_finite(&self) -> u64 {
        self.skipped
    }

    fn warnings(&self) -> Vec<String> {
        let mut w = self.raw.warnings();
        if self.skipped > 0 {
            w.push(format!(
                "{}: skipped {} points with NaN or infinite coordinates",
                self.header.path.display(),
                self.skipped
            ));
        }
        w
    }
}

/// Points already in memory, served in chunks like a file.
pub struct VecSource {
    header: Header,
    points: Vec<Point>,
    chunk_size: usize,
    next: usize,
}

impl VecSource {
    /// Non-finite points are kept out, as a file reader would.
    pub fn new(name: &str, points: Vec<Point>) -> Self {
        let points: Vec<Point> = points.into_iter().filter(Point::is_finite).collect();
        let mut bounds = Bounds3::empty();
        points.iter().for_each(|p| bounds.add(p));
        let has_color = points.iter().any(|p| p.rgb.is_some());
        let header = Header {
            path: PathBuf::from(name),
            format: Format::Xyz,
            point_count: Some(points.len() as u64),
            bounds: Some(bounds),
            has_color,
        };
        VecSource {
            header,
            points,
            chunk_size: 65_536,
            next: 0,
        }
    }
}

impl PointSource for VecSource {
    fn header(&self) -> &Header {
        &self.header
    }

    fn next_chunk(&mut self, out: &mut Vec<Point>) -> Result<bool> {
        out.clear();
        let end = (self.next + self.chunk_size).min(self.points.len());
        out.extend_from_slice(&self.points[self.next..end]);
        self.next = end;
        Ok(!out.is_empty())
    }

    fn rewind(&mut self) -> Result<()> {
        self.next = 0;
        Ok(())
    }
}

/// One pass over the cloud: its bounds and point count (then rewinds it).
pub fn scan_bounds(source: &mut dyn PointSource) -> Result<(Bounds3, u64)> {
    let mut bounds = Bounds3::empty();
    let mut count = 0u64;
    let mut chunk = Vec::new();
    while source.next_chunk(&mut chunk)? {
        chunk.iter().for_each(|p| bounds.add(p));
        count += chunk.len() as u64;
    }
    source.rewind()?;
    Ok((bounds, count))
}
