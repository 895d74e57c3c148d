//! Pass 3: index each chunk into an octree, fill inner nodes bottom-up by Poisson-disk sampling,
//! and stream every node to octree.bin as soon as it is final (when its parent has sampled it).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use rustc_hash::FxHashMap;

use crate::chunks::{self, Chunking, QPoint};
use crate::geometry::{Cube, NodeKey};
use crate::sampling::poisson_disk;
use crate::{Error, Options};

/// Deepest level: beyond it a node stays a leaf even when it is crowded (duplicate points).
const MAX_LEVEL: u32 = 20;

/// Where a written node's points are in octree.bin, and which children it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeRecord {
    pub num_points: u32,
    pub byte_offset: u64,
    pub byte_size: u64,
    pub child_mask: u8,
}

/// A node whose points may still be taken by its parent's sampling.
struct Pending {
    key: NodeKey,
    points: Vec<QPoint>,
    child_mask: u8,
}

/// Builds the octree and writes octree.bin; the records then become hierarchy.bin.
pub struct OctreeWriter<'a> {
    cube: &'a Cube,
    chunking: &'a Chunking,
    max_leaf_points: usize,
    max_chunk_points: u64,
    /// Most points indexed in memory at once so far.
    pub largest_chunk: u64,
    has_rgb: bool,
    path: PathBuf,
    out: BufWriter<File>,
    written_bytes: u64,
    written_points: u64,
    pub records: FxHashMap<NodeKey, NodeRecord>,
    progress: &'a mut dyn FnMut(u64),
}

impl<'a> OctreeWriter<'a> {
    pub fn new(
        cube: &'a Cube,
        chunking: &'a Chunking,
        options: &Options,
        has_rgb: bool,
        path: &Path,
        progress: &'a mut dyn FnMut(u64),
    ) -> Result<Self, Error> {
        let file = File::create(path).map_err(Error::io(path))?;
        Ok(OctreeWriter {
            cube,
            chunking,
            max_leaf_points: options.max_leaf_points.max(1),
            max_chunk_points: options.max_chunk_points.max(1),
            largest_chunk: 0,
            has_rgb,
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 20, file),
            written_bytes: 0,
            written_points: 0,
            records: FxHashMap::default(),
            progress,
        })
    }

    /// Indexes the whole cloud and writes the root last; returns the node records and the most
    /// points indexed in memory at once.
    pub fn run(mut self) -> Result<(FxHashMap<NodeKey, NodeRecord>, u64), Error> {
        let root = self.build_above_chunks(NodeKey::ROOT)?.ok_or(Error::Empty)?;
        self.write(root)?;
        self.out.flush().map_err(Error::io(&self.path))?;
        Ok((self.records, self.largest_chunk))
    }

    /// Above the chunks the counting grid says which children exist.
    fn build_above_chunks(&mut self, key: NodeKey) -> Result<Option<Pending>, Error> {
        if self.chunking.count(&key) == 0 {
            return Ok(None);
        }
        if let Some(id) = self.chunking.chunk_id(&key) {
            return self.build_chunk(key, &self.chunking.file(id)).map(Some);
        }
        let mut children = Vec::new();
        for index in 0..8 {
            if let Some(child) = self.build_above_chunks(key.child(index))? {
                children.push(child);
            }
        }
        self.sample_and_release(key, children).map(Some)
    }

    /// A chunk of at most `max_chunk_points` is indexed in memory; a bigger one (a cell of the
    /// counting grid denser than that) is split into its octants on disk first, and they in
    /// turn, so that no more than `max_chunk_points` points are held at once.
    fn build_chunk(&mut self, key: NodeKey, path: &Path) -> Result<Pending, Error> {
        let n = chunks::points_in(path)?;
        if n <= self.max_chunk_points || key.level >= MAX_LEVEL {
            self.largest_chunk = self.largest_chunk.max(n);
            let points = chunks::load(path)?;
            return self.build_in_memory(key, points);
        }
        let mut children = Vec::new();
        for (child, part) in chunks::split(path, key, self.cube)? {
            children.push(self.build_chunk(child, &part)?);
        }
        self.sample_and_release(key, children)
    }

    /// Inside a chunk: split crowded nodes into octants until each leaf is small enough.
    fn build_in_memory(&mut self, key: NodeKey, points: Vec<QPoint>) -> Result<Pending, Error> {
        if points.len() <= self.max_leaf_points || key.level >= MAX_LEVEL {
            return Ok(Pending {
                key,
                points,
                child_mask: 0,
            });
        }
        let mut octants: [Vec<QPoint>; 8] = Default::default();
        for p in points {
            let cell = self.cube.cell(p.pos, key.level + 1);
            let index = ((cell[0] & 1) << 2 | (cell[1] & 1) << 1 | (cell[2] & 1)) as u8;
            octants[index as usize].push(p);
        }
        let mut children = Vec::new();
        for (index, octant) in octants.into_iter().enumerate() {
            if !octant.is_empty() {
                children.push(self.build_in_memory(key.child(index as u8), octant)?);
            }
        }
        self.sample_and_release(key, children)
    }

    /// Fills `key` from its children by Poisson-disk sampling; the children are then final and
    /// are written (children left with no points and no descendants are dropped).
    fn sample_and_release(&mut self, key: NodeKey, mut children: Vec<Pending>) -> Result<Pending, Error> {
        let cells = f64::from(1u32 << key.level);
        let spacing = self.cube.spacing() / cells / self.cube.scale;
        let edge = self.cube.steps() / cells;
        let origin = key.cell.map(|c| f64::from(c) * edge);
        let points = {
            let mut sources: Vec<&mut Vec<QPoint>> = children.iter_mut().map(|c| &mut c.points).collect();
            poisson_disk(&mut sources, spacing, origin)
        };
        let mut child_mask = 0u8;
        for child in children {
            if child.points.is_empty() && child.child_mask == 0 {
                continue;
            }
            child_mask |= 1 << key.child_index_of(child.key.cell, child.key.level);
            self.write(child)?;
        }
        Ok(Pending {
            key,
            points,
            child_mask,
        })
    }

    /// Appends a node's points (position int32 x3, then rgb u16 x3) and records where they are.
    fn write(&mut self, node: Pending) -> Result<(), Error> {
        let per_point = if self.has_rgb { 18 } else { 12 };
        let mut blob = Vec::with_capacity(node.points.len() * per_point);
        for p in &node.points {
            for v in p.pos {
                blob.extend_from_slice(&v.to_le_bytes());
            }
            if self.has_rgb {
                for c in p.rgb {
                    blob.extend_from_slice(&c.to_le_bytes());
                }
            }
        }
        self.out.write_all(&blob).map_err(Error::io(&self.path))?;
        let size = blob.len() as u64;
        let record = NodeRecord {
            num_points: node.points.len() as u32,
            byte_offset: if size == 0 { 0 } else { self.written_bytes },
            byte_size: size,
            child_mask: node.child_mask,
        };
        self.records.insert(node.key, record);
        self.written_bytes += size;
        self.written_points += node.points.len() as u64;
        (self.progress)(self.written_points);
        Ok(())
    }
}
