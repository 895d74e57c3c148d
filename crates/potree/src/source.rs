//! Adapter from the point-cloud readers (`pointcloud::PointSource`) to [`crate::convert`].

use std::path::Path;

use pointcloud::PointSource;

use crate::{Error, Options, Point, Progress, Summary};

/// Converts a cloud read chunk by chunk (any format `pointcloud` opens). Bounds are measured
/// while reading: header bounds are often rounded and would reject edge points.
pub fn convert_source(
    source: &mut dyn PointSource,
    out_dir: &Path,
    options: &Options,
    progress: impl FnMut(Progress),
) -> Result<Summary, Error> {
    let mut buffer = Vec::new();
    let chunks = std::iter::from_fn(move || match source.next_chunk(&mut buffer) {
        Ok(false) => None,
        Ok(true) => Some(Ok(buffer.iter().map(to_point).collect::<Vec<_>>())),
        Err(e) => Some(Err(e)),
    });
    crate::convert(chunks, None, out_dir, options, progress)
}

fn to_point(p: &pointcloud::Point) -> Point {
    Point {
        position: [p.x, p.y, p.z],
        rgb: p.rgb.map(|c| c.map(u16::from)),
    }
}
