//! Pass 2: split the cloud into chunks small enough to index in memory. A counting grid tells
//! how many points fall in each cell; the largest octree nodes holding at most
//! `max_chunk_points` become chunks, and every point is appended to its chunk's file.

use std::fs::{File, OpenOptions};
use std::io::{BufReader, Read, Write};
use std::path::{Path, PathBuf};

use rustc_hash::FxHashMap;

use crate::Error;
use crate::geometry::{Cube, NodeKey};
use crate::spool::Spool;

/// Level of the counting grid: 32^3 cells.
const GRID_LEVEL: u32 = 5;
/// Points buffered per chunk before they are appended to its file.
const FLUSH_POINTS: usize = 8192;
/// Bytes of a quantized point in a chunk file: X, Y, Z as i32, then r, g, b as u16.
const QRECORD: usize = 18;

/// A point on the integer grid, with its colour (0 when the input had none).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QPoint {
    pub pos: [i32; 3],
    pub rgb: [u16; 3],
}

/// The counting pyramid and the chunks chosen from it.
pub struct Chunking {
    /// Point counts per level 0..=GRID_LEVEL, indexed x + y n + z n^2.
    counts: Vec<Vec<u64>>,
    /// Chunk id of every node chosen as a chunk.
    chunks: FxHashMap<NodeKey, usize>,
    dir: PathBuf,
}

fn index(cell: [u32; 3], level: u32) -> usize {
    let n = 1usize << level;
    cell[0] as usize + cell[1] as usize * n + cell[2] as usize * n * n
}

impl Chunking {
    /// Counts the spooled points per grid cell and picks the chunks.
    pub fn plan(spool: &Spool, cube: &Cube, max_chunk_points: u64, dir: &Path) -> Result<Self, Error> {
        let mut finest = vec![0u64; 1 << (3 * GRID_LEVEL)];
        spool.read(|p| {
            finest[index(cube.cell(cube.quantize(p.position), GRID_LEVEL), GRID_LEVEL)] += 1;
            Ok(())
        })?;
        let counts = pyramid(finest);
        let mut chunking = Chunking {
            counts,
            chunks: FxHashMap::default(),
            dir: dir.to_path_buf(),
        };
        chunking.choose(NodeKey::ROOT, max_chunk_points);
        Ok(chunking)
    }

    /// Points under `key` (for keys at or above the grid level).
    pub fn count(&self, key: &NodeKey) -> u64 {
        self.counts[key.level as usize][index(key.cell, key.level)]
    }

    pub fn chunk_id(&self, key: &NodeKey) -> Option<usize> {
        self.chunks.get(key).copied()
    }

    pub fn len(&self) -> usize {
        self.chunks.len()
    }

    /// Top-down: a non-empty node small enough (or at the grid's finest level) is a chunk.
    fn choose(&mut self, key: NodeKey, max_chunk_points: u64) {
        let count = self.count(&key);
        if count == 0 {
            return;
        }
        if count <= max_chunk_points || key.level == GRID_LEVEL {
            let id = self.chunks.len();
            self.chunks.insert(key, id);
            return;
        }
        for child in 0..8 {
            self.choose(key.child(child), max_chunk_points);
        }
    }

    /// The chunk that owns a grid cell at the finest level: walk up until a chunk is met.
    fn owner(&self, cell: [u32; 3]) -> usize {
        let mut level = GRID_LEVEL;
        loop {
            let shift = GRID_LEVEL - level;
            let key = NodeKey {
                level,
                cell: cell.map(|c| c >> shift),
            };
            if let Some(id) = self.chunk_id(&key) {
                return id;
            }
            level -= 1;
        }
    }

    fn path(&self, id: usize) -> PathBuf {
        self.dir.join(format!("chunk-{id}.bin"))
    }

    /// Appends every spooled point, quantized, to its chunk's file.
    pub fn distribute(&self, spool: &Spool, cube: &Cube) -> Result<(), Error> {
        let mut owners = vec![usize::MAX; 1 << (3 * GRID_LEVEL)];
        let mut buffers: Vec<Vec<u8>> = vec![Vec::new(); self.len()];
        spool.read(|p| {
            let pos = cube.quantize(p.position);
            let cell = cube.cell(pos, GRID_LEVEL);
            let slot = &mut owners[index(cell, GRID_LEVEL)];
            if *slot == usize::MAX {
                *slot = self.owner(cell);
            }
            let buffer = &mut buffers[*slot];
            buffer.extend_from_slice(&encode(&QPoint {
                pos,
                rgb: p.rgb.unwrap_or([0; 3]),
            }));
            if buffer.len() >= FLUSH_POINTS * QRECORD {
                self.append(*slot, buffer)?;
            }
            Ok(())
        })?;
        for (id, buffer) in buffers.iter_mut().enumerate() {
            self.append(id, buffer)?;
        }
        Ok(())
    }

    /// Opens, appends and closes: thousands of chunks never hold thousands of file handles.
    fn append(&self, id: usize, buffer: &mut Vec<u8>) -> Result<(), Error> {
        if buffer.is_empty() {
            return Ok(());
        }
        let path = self.path(id);
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(Error::io(&path))?;
        file.write_all(buffer).map_err(Error::io(&path))?;
        buffer.clear();
        Ok(())
    }

    /// The file of a chunk.
    pub fn file(&self, id: usize) -> PathBuf {
        self.path(id)
    }
}

/// Points in a chunk file, from its size.
pub fn points_in(path: &Path) -> Result<u64, Error> {
    let bytes = std::fs::metadata(path).map_err(Error::io(path))?.len();
    Ok(bytes / QRECORD as u64)
}

/// Reads a chunk file's points into memory, record by record (never the file's bytes and the
/// points at once), and deletes it.
pub fn load(path: &Path) -> Result<Vec<QPoint>, Error> {
    let n = points_in(path)?;
    let mut points = Vec::with_capacity(usize::try_from(n).unwrap_or(0));
    let mut reader = BufReader::with_capacity(1 << 20, File::open(path).map_err(Error::io(path))?);
    let mut record = [0u8; QRECORD];
    for _ in 0..n {
        reader.read_exact(&mut record).map_err(Error::io(path))?;
        points.push(decode(&record));
    }
    std::fs::remove_file(path).map_err(Error::io(path))?;
    Ok(points)
}

/// Splits a chunk file too big to index in memory (a cell of the counting grid denser than
/// `max_chunk_points`) into the files of its eight octants, streamed through buffers of
/// `FLUSH_POINTS`; deletes it. Returns each non-empty octant's key and file.
pub fn split(path: &Path, key: NodeKey, cube: &Cube) -> Result<Vec<(NodeKey, PathBuf)>, Error> {
    let n = points_in(path)?;
    let child_path = |i: usize| path.with_extension(format!("{i}.bin"));
    let mut buffers: [Vec<u8>; 8] = Default::default();
    let mut used = [false; 8];
    let flush = |i: usize, buffer: &mut Vec<u8>| -> Result<(), Error> {
        let p = child_path(i);
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&p)
            .map_err(Error::io(&p))?;
        file.write_all(buffer).map_err(Error::io(&p))?;
        buffer.clear();
        Ok(())
    };
    let mut reader = BufReader::with_capacity(1 << 20, File::open(path).map_err(Error::io(path))?);
    let mut record = [0u8; QRECORD];
    for _ in 0..n {
        reader.read_exact(&mut record).map_err(Error::io(path))?;
        let cell = cube.cell(decode(&record).pos, key.level + 1);
        let i = ((cell[0] & 1) << 2 | (cell[1] & 1) << 1 | (cell[2] & 1)) as usize;
        buffers[i].extend_from_slice(&record);
        used[i] = true;
        if buffers[i].len() >= FLUSH_POINTS * QRECORD {
            flush(i, &mut buffers[i])?;
        }
    }
    drop(reader);
    std::fs::remove_file(path).map_err(Error::io(path))?;
    let mut parts = Vec::new();
    for (i, buffer) in buffers.iter_mut().enumerate() {
        if used[i] {
            flush(i, buffer)?;
            parts.push((key.child(i as u8), child_path(i)));
        }
    }
    Ok(parts)
}

/// Sums the finest counts up to the root: level l has 8^l cells.
fn pyramid(finest: Vec<u64>) -> Vec<Vec<u64>> {
    let mut levels = vec![finest];
    for level in (0..GRID_LEVEL).rev() {
        let finer = levels.last().expect("finest level");
        let n = 1u32 << level;
        let mut coarse = vec![0u64; 1 << (3 * level)];
        for z in 0..2 * n {
            for y in 0..2 * n {
                for x in 0..2 * n {
                    coarse[index([x / 2, y / 2, z / 2], level)] += finer[index([x, y, z], level + 1)];
                }
            }
        }
        levels.push(coarse);
    }
    levels.reverse();
    levels
}

fn encode(p: &QPoint) -> [u8; QRECORD] {
    let mut record = [0u8; QRECORD];
    for a in 0..3 {
        record[a * 4..a * 4 + 4].copy_from_slice(&p.pos[a].to_le_bytes());
        record[12 + a * 2..14 + a * 2].copy_from_slice(&p.rgb[a].to_le_bytes());
    }
    record
}

fn decode(record: &[u8]) -> QPoint {
    let i = |a: usize| i32::from_le_bytes(record[a * 4..a * 4 + 4].try_into().expect("4 bytes"));
    let c = |a: usize| u16::from_le_bytes([record[12 + a * 2], record[13 + a * 2]]);
    QPoint {
        pos: [i(0), i(1), i(2)],
        rgb: [c(0), c(1), c(2)],
    }
}
