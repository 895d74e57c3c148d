//! Point clouds to the Potree 2.0 octree format (metadata.json, hierarchy.bin, octree.bin), the
//! format the browser's Potree loaders stream with HTTP Range requests, and a reader for it.
//!
//! [`convert`] runs in passes that never hold the whole cloud in memory:
//! 1. `spool`: read the input iterator once, check every point, measure the bounds, and write the
//!    points to a raw temporary file;
//! 2. `chunks`: count points on a 32^3 grid and cut the octree into chunks of at most
//!    `max_chunk_points`, each appended to its own temporary file (a grid cell denser than
//!    that is split into its octants on disk in pass 3, before it is indexed);
//! 3. `octree`: index one chunk at a time in memory (split nodes above `max_leaf_points`), fill
//!    inner nodes bottom-up with a Poisson-disk subset at the level's spacing (`sampling`), and
//!    stream each node to octree.bin as soon as its parent has sampled it;
//! 4. `hierarchy` and `metadata`: write hierarchy.bin (22-byte records in chunks of 4 levels)
//!    and metadata.json.
//!
//! [`convert_source`] feeds it from the `pointcloud` readers (LAS/LAZ, PLY, E57, XYZ).
//! [`reader`] reads the three files back the way the loaders do (the tests use it).

mod chunks;
mod error;
mod geometry;
mod hierarchy;
mod metadata;
mod octree;
pub mod reader;
mod sampling;
mod source;
mod spool;

use std::path::Path;

pub use error::Error;
pub use geometry::{Bounds, Cube, NodeKey};
pub use metadata::{Attribute, Metadata};
pub use source::convert_source;

/// One input point: position in metres, colour when the scan has it (8-bit values are fine:
/// the viewers read values up to 255 as 8-bit and divide larger ones by 256).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub position: [f64; 3],
    pub rgb: Option<[u16; 3]>,
}

/// Tuning of the octree.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// A node holding more points than this is split (PotreeConverter: 10,000).
    pub max_leaf_points: usize,
    /// Largest chunk indexed in memory at once (18 bytes a point).
    pub max_chunk_points: u64,
    /// Finest grid step in metres (stored coordinates are integers of this step).
    pub min_scale: f64,
    /// The `name` written to metadata.json.
    pub name: String,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_leaf_points: 10_000,
            max_chunk_points: 2_000_000,
            min_scale: 0.001,
            name: "cloud".into(),
        }
    }
}

/// Which pass the converter is in, for progress reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Reading the input; `total` is unknown.
    Reading,
    /// Counting and cutting into chunks.
    Chunking,
    /// Indexing and writing octree.bin.
    Indexing,
    Done,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub stage: Stage,
    pub points_done: u64,
    pub points_total: Option<u64>,
}

impl Progress {
    /// Overall fraction done, weighting reading 40 %, chunking 20 %, indexing 40 %.
    pub fn fraction(&self) -> f64 {
        let within = match self.points_total {
            Some(total) if total > 0 => self.points_done as f64 / total as f64,
            _ => 0.0,
        };
        match self.stage {
            Stage::Reading => 0.0,
            Stage::Chunking => 0.4 + 0.2 * within,
            Stage::Indexing => 0.6 + 0.4 * within,
            Stage::Done => 1.0,
        }
    }
}

/// What a conversion produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub points: u64,
    pub nodes: usize,
    /// Deepest node level.
    pub depth: u32,
    /// The octree's root cube.
    pub cube: Cube,
    /// Tight bounds of the input.
    pub bounds: Bounds,
    pub has_rgb: bool,
    pub octree_bytes: u64,
    pub hierarchy_bytes: u64,
    /// Most points indexed in memory at once (at most `Options::max_chunk_points`, unless more
    /// than that share one position at the deepest level): the conversion's memory is bounded
    /// by it, not by the cloud's size.
    pub largest_chunk_points: u64,
}

/// Converts a stream of point chunks to a Potree 2.0 octree in `out_dir` (created if missing;
/// metadata.json, hierarchy.bin and octree.bin are replaced). `bounds`, when known (a LAS
/// header), is checked against every point; otherwise it is measured while reading.
pub fn convert<I, E>(
    chunks: I,
    bounds: Option<Bounds>,
    out_dir: &Path,
    options: &Options,
    mut progress: impl FnMut(Progress),
) -> Result<Summary, Error>
where
    I: IntoIterator<Item = Result<Vec<Point>, E>>,
    E: std::fmt::Display,
{
    if let Some(b) = &bounds {
        b.validate()?;
    }
    std::fs::create_dir_all(out_dir).map_err(Error::io(out_dir))?;
    let work = out_dir.join(".potree-work");
    std::fs::create_dir_all(&work).map_err(Error::io(&work))?;
    let result = run(chunks, bounds, out_dir, &work, options, &mut progress);
    // Temporary files go whatever happened; a failure to delete them must not hide the result.
    let _ = std::fs::remove_dir_all(&work);
    result
}

fn run<I, E>(
    chunks: I,
    bounds: Option<Bounds>,
    out_dir: &Path,
    work: &Path,
    options: &Options,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, Error>
where
    I: IntoIterator<Item = Result<Vec<Point>, E>>,
    E: std::fmt::Display,
{
    let report = |stage, done, total| Progress {
        stage,
        points_done: done,
        points_total: total,
    };
    // Pass 1: spool and measure.
    let spool = spool::write(chunks, bounds.as_ref(), &work.join("spool.bin"), |n| {
        progress(report(Stage::Reading, n, None))
    })?;
    let total = Some(spool.points);
    let cube = Cube::around(bounds.as_ref().unwrap_or(&spool.bounds), options.min_scale);
    // Pass 2: cut into chunks.
    progress(report(Stage::Chunking, 0, total));
    let chunking = chunks::Chunking::plan(&spool, &cube, options.max_chunk_points.max(1), work)?;
    chunking.distribute(&spool, &cube)?;
    std::fs::remove_file(&spool.path).map_err(Error::io(&spool.path))?;
    progress(report(Stage::Chunking, spool.points, total));
    // Pass 3: index chunk by chunk and stream octree.bin.
    let octree_path = out_dir.join("octree.bin");
    let mut indexing = |n| progress(report(Stage::Indexing, n, total));
    let writer = octree::OctreeWriter::new(&cube, &chunking, options, spool.has_rgb, &octree_path, &mut indexing)?;
    let (records, largest_chunk_points) = writer.run()?;
    // Pass 4: hierarchy.bin and metadata.json.
    let (hierarchy_bytes, first_chunk_size) = hierarchy::encode(&records);
    let hierarchy_path = out_dir.join("hierarchy.bin");
    std::fs::write(&hierarchy_path, &hierarchy_bytes).map_err(Error::io(&hierarchy_path))?;
    let depth = records.keys().map(|k| k.level).max().unwrap_or(0);
    let mut attributes = vec![metadata::position(spool.bounds.min, spool.bounds.max)];
    if spool.has_rgb {
        attributes.push(metadata::rgb(spool.rgb_min, spool.rgb_max));
    }
    let meta = Metadata {
        version: "2.0".into(),
        name: options.name.clone(),
        description: String::new(),
        points: spool.points,
        projection: String::new(),
        hierarchy: metadata::Hierarchy {
            first_chunk_size,
            step_size: hierarchy::STEP,
            depth,
        },
        offset: cube.min,
        scale: [cube.scale; 3],
        spacing: cube.spacing(),
        bounding_box: metadata::BoundingBox {
            min: cube.min,
            max: cube.min.map(|v| v + cube.size),
        },
        encoding: "DEFAULT".into(),
        attributes,
    };
    let meta_path = out_dir.join("metadata.json");
    let json = serde_json::to_vec_pretty(&meta).expect("metadata serialises");
    std::fs::write(&meta_path, json).map_err(Error::io(&meta_path))?;
    let octree_bytes = records.values().map(|r| r.byte_size).sum();
    progress(report(Stage::Done, spool.points, total));
    Ok(Summary {
        points: spool.points,
        nodes: records.len(),
        depth,
        cube,
        bounds: spool.bounds,
        has_rgb: spool.has_rgb,
        octree_bytes,
        hierarchy_bytes: hierarchy_bytes.len() as u64,
        largest_chunk_points,
    })
}
