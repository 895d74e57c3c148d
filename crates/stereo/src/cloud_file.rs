//! Writing a coloured cloud: binary PLY for `.ply`, LAS or LAZ (compressed, through the `las` crate) for `.las`
//! and `.laz`, the formats the point-cloud readers of `crates/pointcloud` take back.

use std::io::{BufWriter, Write};
use std::path::Path;

use crate::cloud::ColouredPoint;
use crate::error::{Result, StereoError};

/// Writes `points` in the format the extension of `path` names (`.ply`, `.las`, `.laz`).
pub fn write_cloud(path: &Path, points: &[ColouredPoint]) -> Result<()> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("ply") => write_ply(path, points),
        Some("las") | Some("laz") => write_las(path, points),
        _ => Err(StereoError::file(path, "the output must end in .ply, .las or .laz")),
    }
}

/// Binary little-endian PLY: `x y z` double (metres), `red green blue` uchar.
pub fn write_ply(path: &Path, points: &[ColouredPoint]) -> Result<()> {
    let io = |e| StereoError::io(path, e);
    let mut w = BufWriter::new(std::fs::File::create(path).map_err(io)?);
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment written by lantern stereo; metres\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\n\
         property uchar blue\nend_header\n",
        points.len()
    )
    .map_err(io)?;
    for p in points {
        for c in p.position {
            w.write_all(&c.to_le_bytes()).map_err(io)?;
        }
        w.write_all(&p.colour).map_err(io)?;
    }
    w.flush().map_err(io)
}

/// LAS 1.2, point format 2 (colour), millimetre resolution; compressed when the name ends in `.laz`.
pub fn write_las(path: &Path, points: &[ColouredPoint]) -> Result<()> {
    let las_err = |e: las::Error| StereoError::file(path, format!("cannot write LAS/LAZ: {e}"));
    let mut min = [f64::INFINITY; 3];
    for p in points {
        for (m, c) in min.iter_mut().zip(p.position) {
            *m = m.min(c);
        }
    }
    let offset = min.map(|m| if m.is_finite() { m.floor() } else { 0.0 });
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(2).map_err(las_err)?;
    let t = |o: f64| las::Transform {
        scale: 0.001,
        offset: o,
    };
    builder.transforms = las::Vector {
        x: t(offset[0]),
        y: t(offset[1]),
        z: t(offset[2]),
    };
    builder.generating_software = "lantern stereo".to_string();
    let header = builder.into_header().map_err(las_err)?;
    let mut writer = las::Writer::from_path(path, header).map_err(las_err)?;
    for p in points {
        let c = |v: u8| v as u16 * 257;
        let point = las::Point {
            x: p.position[0],
            y: p.position[1],
            z: p.position[2],
            color: Some(las::Color {
                red: c(p.colour[0]),
                green: c(p.colour[1]),
                blue: c(p.colour[2]),
            }),
            ..Default::default()
        };
        writer.write_point(point).map_err(las_err)?;
    }
    writer.close().map_err(las_err)
}
