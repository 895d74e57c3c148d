//! E57 through the `e57` crate: every scan in the file, with its pose applied, in chunks.
//! The crate's point iterator borrows its reader, so a thread owns both and hands chunks over a
//! channel of depth two: at most three chunks are in memory at once.

use crate::error::{Error, Result};
use crate::point::{Bounds3, Point};
use crate::source::{FileInfo, RawReader};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

const CHUNK: usize = 65_536;

pub(crate) struct E57Reader {
    rx: Receiver<Result<Vec<Point>>>,
    pending: Vec<Point>,
}

pub(crate) fn open(path: &Path) -> Result<(Box<dyn RawReader>, FileInfo)> {
    let reader = e57::E57Reader::from_file(path).map_err(|e| Error::format(path, format!("E57: {e}")))?;
    let clouds = reader.pointclouds();
    let count = clouds.iter().map(|c| c.records).sum();
    let has_color = clouds.iter().any(|c| c.has_color());
    // Scan bounds are in each scan's own frame; with poses they say little, so none are given.
    let info = FileInfo {
        point_count: Some(count),
        bounds: None::<Bounds3>,
        has_color,
    };
    let (tx, rx) = sync_channel(2);
    let path_buf = path.to_path_buf();
    std::thread::spawn(move || stream(path_buf, reader, clouds, tx));
    Ok((
        Box::new(E57Reader {
            rx,
            pending: Vec::new(),
        }),
        info,
    ))
}

/// The thread: reads every scan and sends chunks until done, an error, or the receiver is gone.
fn stream(
    path: PathBuf,
    mut reader: e57::E57Reader<std::io::BufReader<std::fs::File>>,
    clouds: Vec<e57::PointCloud>,
    tx: SyncSender<Result<Vec<Point>>>,
) {
    for pc in &clouds {
        let iter = match reader.pointcloud_simple(pc) {
            Ok(it) => it,
            Err(e) => {
                let _ = tx.send(Err(Error::format(&path, format!("E57 scan: {e}"))));
                return;
            }
        };
        let mut chunk = Vec::with_capacity(CHUNK);
        for p in iter {
            let p = match p {
                Ok(p) => p,
                Err(e) => {
                    let _ = tx.send(Err(Error::format(&path, format!("E57 point: {e}"))));
                    return;
                }
            };
            // Points without valid Cartesian coordinates have no place in the cloud.
            let e57::CartesianCoordinate::Valid { x, y, z } = p.cartesian else {
                continue;
            };
            let rgb = p
                .color
                .map(|c| [c.red, c.green, c.blue].map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8));
            chunk.push(Point { x, y, z, rgb });
            if chunk.len() == CHUNK
                && tx
                    .send(Ok(std::mem::replace(&mut chunk, Vec::with_capacity(CHUNK))))
                    .is_err()
            {
                return;
            }
        }
        if !chunk.is_empty() && tx.send(Ok(chunk)).is_err() {
            return;
        }
    }
}

impl RawReader for E57Reader {
    fn read(&mut self, out: &mut Vec<Point>, max: usize) -> Result<usize> {
        if self.pending.is_empty() {
            match self.rx.recv() {
                Ok(chunk) => self.pending = chunk?,
                Err(_) => return Ok(0),
            }
        }
        let take = self.pending.len().min(max);
        out.extend(self.pending.drain(..take));
        Ok(take)
    }
}
