//! Reads a Potree 2.0 octree back: metadata.json, then hierarchy.bin from the root chunk
//! following proxies as the browser loaders do, then any node's points from octree.bin.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::geometry::{Bounds, Cube, NodeKey};
use crate::hierarchy::{self, PROXY};
use crate::{Error, Metadata, Point};

/// A node as the hierarchy describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    pub key: NodeKey,
    pub name: String,
    pub child_mask: u8,
    pub num_points: u32,
    pub byte_offset: u64,
    pub byte_size: u64,
    /// Its cube, halved down from the root's as the loaders do.
    pub bounds: Bounds,
    /// Was it listed as a proxy in its parent's chunk (its own chunk then follows)?
    pub was_proxy: bool,
}

/// An opened octree folder.
#[derive(Debug)]
pub struct Octree {
    pub metadata: Metadata,
    pub nodes: Vec<Node>,
    pub cube: Cube,
    dir: PathBuf,
}

fn format_error(path: &Path, message: impl Into<String>) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

impl Octree {
    pub fn open(dir: &Path) -> Result<Octree, Error> {
        let meta_path = dir.join("metadata.json");
        let text = std::fs::read(&meta_path).map_err(Error::io(&meta_path))?;
        let metadata: Metadata = serde_json::from_slice(&text).map_err(|e| format_error(&meta_path, e.to_string()))?;
        if metadata.version != "2.0" || metadata.encoding != "DEFAULT" {
            let got = format!("version {} encoding {}", metadata.version, metadata.encoding);
            return Err(format_error(
                &meta_path,
                format!("expected version 2.0, encoding DEFAULT; got {got}"),
            ));
        }
        let b = &metadata.bounding_box;
        let cube = Cube {
            min: b.min,
            size: b.max[0] - b.min[0],
            scale: metadata.scale[0],
        };
        let hierarchy_path = dir.join("hierarchy.bin");
        let bytes = std::fs::read(&hierarchy_path).map_err(Error::io(&hierarchy_path))?;
        let nodes = read_hierarchy(&bytes, metadata.hierarchy.first_chunk_size, &cube)
            .map_err(|m| format_error(&hierarchy_path, m))?;
        Ok(Octree {
            metadata,
            nodes,
            cube,
            dir: dir.to_path_buf(),
        })
    }

    /// Decodes a node's points: X = int32 * scale + offset; rgb when the cloud has it.
    pub fn points(&self, node: &Node) -> Result<Vec<Point>, Error> {
        let path = self.dir.join("octree.bin");
        let per_point = self.metadata.bytes_per_point();
        if node.byte_size != node.num_points as u64 * per_point as u64 {
            let message = format!(
                "node {}: {} bytes for {} points of {per_point} bytes",
                node.name, node.byte_size, node.num_points
            );
            return Err(format_error(&path, message));
        }
        let mut file = File::open(&path).map_err(Error::io(&path))?;
        let mut blob = vec![0u8; node.byte_size as usize];
        file.seek(SeekFrom::Start(node.byte_offset)).map_err(Error::io(&path))?;
        file.read_exact(&mut blob).map_err(Error::io(&path))?;
        let has_rgb = self.metadata.attributes.iter().any(|a| a.name == "rgb");
        let (scale, offset) = (self.metadata.scale, self.metadata.offset);
        Ok(blob
            .chunks_exact(per_point)
            .map(|r| {
                let i = |a: usize| i32::from_le_bytes(r[a * 4..a * 4 + 4].try_into().expect("4 bytes"));
                let c = |a: usize| u16::from_le_bytes([r[12 + a * 2], r[13 + a * 2]]);
                Point {
                    position: [0, 1, 2].map(|a| f64::from(i(a)) * scale[a] + offset[a]),
                    rgb: has_rgb.then(|| [c(0), c(1), c(2)]),
                }
            })
            .collect())
    }
}

/// Walks the chunks from the root: each proxy's chunk is parsed where its record points.
fn read_hierarchy(bytes: &[u8], first_chunk_size: u64, cube: &Cube) -> Result<Vec<Node>, String> {
    let mut nodes = Vec::new();
    let mut pending = vec![(NodeKey::ROOT, 0u64, first_chunk_size, false)];
    while let Some((root, offset, size, was_proxy)) = pending.pop() {
        let (start, end) = (offset as usize, (offset + size) as usize);
        let chunk = bytes.get(start..end).ok_or_else(|| {
            format!(
                "chunk of node {} at bytes {start}..{end} is past the end ({})",
                root.name(),
                bytes.len()
            )
        })?;
        for (i, (key, entry)) in hierarchy::decode_chunk(chunk, root)
            .map_err(|m| format!("chunk at byte {start}: {m}"))?
            .into_iter()
            .enumerate()
        {
            if entry.kind == PROXY {
                let r = entry.record;
                pending.push((key, r.byte_offset, r.byte_size, true));
                continue;
            }
            nodes.push(Node {
                key,
                name: key.name(),
                child_mask: entry.record.child_mask,
                num_points: entry.record.num_points,
                byte_offset: entry.record.byte_offset,
                byte_size: entry.record.byte_size,
                bounds: cube.node_bounds(&key),
                was_proxy: i == 0 && was_proxy,
            });
        }
    }
    nodes.sort_by_key(|n| (n.key.level, n.name.clone()));
    Ok(nodes)
}
