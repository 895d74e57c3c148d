//! From a 3D scan to a floor plan: levels, walls, doors and stairs from a point cloud, and the
//! quality of the result against a reference plan.
//!
//! Why a crate of its own rather than a module of `crates/prior`: its dependencies (the point-cloud
//! readers and their LAS/LAZ/E57 stack) stay out of the prior build. The readers themselves are
//! `crates/pointcloud`, shared with the Potree converter.
//!
//! The pipeline streams the cloud three times, so no pass holds the points:
//! 1. bounds ([`pointcloud::scan_bounds`]);
//! 2. [`levels`]: the height histogram of near-horizontal surfaces gives floors and ceilings;
//! 3. [`grid`]: per level a plan grid of point moments, bounds and height profiles.
//!
//! Then, per level, all on the grid: [`walls`] (wall cells, a PCA line per cell, region growing,
//! one regression line per group, the paper's section 2.3), [`contour`] (merge fragments of one
//! wall, intersect adjacent ends into closed contours), [`doors`] (door-wide gaps empty to door
//! height, and operator doors), [`lintels`] (openings marked by the wall above them), [`stairs`] (treads rising to the next level, and operator polygons), [`rooms`] (closed contours) and [`plan`] (the
//! [`floorplan::FloorPlan`]). [`quality`] compares a plan with a reference; [`render`] draws a
//! level as a PNG. [`pca`] and [`segment`] are the geometry underneath.

pub mod contour;
pub mod doors;
pub mod grid;
pub mod levels;
pub mod lintels;
pub mod operator;
pub mod pca;
pub mod plan;
pub mod quality;
pub mod render;
pub mod rooms;
pub mod segment;
pub mod stairs;
pub mod walls;

use grid::LevelGrid;
use levels::{HeightHistogram, LevelSpan};
use pointcloud::{Point, PointSource};

pub use operator::OperatorInput;
pub use plan::{LevelResult, Reconstruction};

/// Parameters of the reconstruction; the defaults suit a hand-held scan with 1-3 cm noise.
#[derive(Clone, Debug)]
pub struct Config {
    /// Plan grid cell, metres (the paper: chosen against the noise of the points).
    pub cell: f64,
    /// Height histogram bin, metres.
    pub z_bin: f64,
    /// A horizontal surface covers at least this share of the largest one.
    pub surface_share: f64,
    /// Bounds of a storey's clear height (floor to ceiling), metres.
    pub storey_height: (f64, f64),
    /// Points a cell and its 8 neighbours need together to be a wall cell.
    pub min_cell_points: usize,
    /// Share of the storey's height profile a wall cell must cover.
    pub wall_height_share: f64,
    /// The PCA line of a cell is fitted over the (2 * block + 1)^2 wall cells around it.
    pub pca_block: usize,
    /// Largest rho = sigma_min / sigma_max of a line cell.
    pub rho_max: f64,
    /// Region growing: largest angle between neighbouring line cells, degrees.
    pub angle_threshold_deg: f64,
    /// Smallest group of cells, and shortest wall, kept.
    pub min_group_cells: usize,
    pub min_wall_length: f64,
    /// Two faces of one wall are at most this far apart, metres.
    pub wall_thickness: f64,
    /// Pieces of one wall lie within this distance of each other's line, metres.
    pub collinear_tolerance: f64,
    /// Door width range and door height, metres.
    pub door_width: (f64, f64),
    pub door_height: f64,
    /// Segment ends this close to another wall's line are intersected with it, metres.
    pub corner_snap: f64,
    /// Number of the lowest level found (-1 for a basement).
    pub first_level: i32,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            cell: 0.1,
            z_bin: 0.05,
            surface_share: 0.1,
            storey_height: (2.0, 6.0),
            min_cell_points: 8,
            wall_height_share: 0.6,
            pca_block: 2,
            rho_max: 0.35,
            angle_threshold_deg: 10.0,
            min_group_cells: 4,
            min_wall_length: 0.5,
            wall_thickness: 0.35,
            collinear_tolerance: 0.15,
            door_width: (0.7, 1.4),
            door_height: 2.0,
            corner_snap: 0.7,
            first_level: 0,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Read(#[from] pointcloud::Error),
    #[error("{path}: the cloud holds no points")]
    Empty { path: String },
    #[error(
        "{path}: no floor found: the height histogram has no near-horizontal surface (is the up axis right? try --up y)"
    )]
    NoLevels { path: String },
}

/// Stages reported to the progress callback, with the points read so far in that stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Bounds,
    Levels,
    Grid,
    Walls,
}

/// Streams every chunk of the cloud through `f`, reporting progress.
fn pass(
    source: &mut dyn PointSource,
    stage: Stage,
    progress: &mut dyn FnMut(Stage, u64),
    mut f: impl FnMut(&Point),
) -> Result<u64, Error> {
    let mut chunk = Vec::new();
    let mut n = 0u64;
    while source.next_chunk(&mut chunk)? {
        chunk.iter().for_each(&mut f);
        n += chunk.len() as u64;
        progress(stage, n);
    }
    source.rewind()?;
    Ok(n)
}

/// The whole pipeline: a cloud (and the operator's doors and stairs) to a floor plan.
pub fn reconstruct(
    source: &mut dyn PointSource,
    cfg: &Config,
    operator: &OperatorInput,
    progress: &mut dyn FnMut(Stage, u64),
) -> Result<Reconstruction, Error> {
    let path = source.header().path.display().to_string();
    let mut warnings = Vec::new();
    // Pass 1: bounds, and whether they look like a building in metres with z up.
    let mut bounds = pointcloud::Bounds3::empty();
    let count = pass(source, Stage::Bounds, progress, |p| bounds.add(p))?;
    if count == 0 {
        return Err(Error::Empty { path });
    }
    warnings.extend(
        pointcloud::check_extents(&bounds)
            .iter()
            .map(|w| format!("{path}: {w}")),
    );
    // Pass 2: floors and ceilings from the height histogram.
    let mut hist = HeightHistogram::new(&bounds, cfg.z_bin);
    pass(source, Stage::Levels, progress, |p| hist.add(p))?;
    let surfaces = hist.surfaces(cfg.surface_share);
    let spans = levels::find_levels(&surfaces, hist.top(), cfg.storey_height.0, cfg.storey_height.1);
    if spans.is_empty() {
        return Err(Error::NoLevels { path });
    }
    // The floor is the most scanned surface; at the top of a cloud in which no floor found
    // its ceiling, it says "upside down".
    if let Some(biggest) = surfaces.iter().max_by_key(|s| s.coverage)
        && spans.iter().all(|s| !s.ceiling_found)
        && bounds.max[2] - biggest.z < 0.5
        && biggest.z - bounds.min[2] > 1.0
    {
        warnings.push(format!(
            "{path}: the largest horizontal surface is at the top of the cloud (z = {:.2} m) with points {:.1} m below it: the cloud looks upside down (try --up -z)",
            biggest.z,
            biggest.z - bounds.min[2]
        ));
    }
    for s in spans.iter().filter(|s| !s.ceiling_found) {
        warnings.push(format!(
            "{path}: no ceiling found above the floor at z = {:.2} m; the level is taken up to {:.2} m",
            s.floor, s.ceiling
        ));
    }
    // Pass 3: one plan grid per level, fed with the points between its floor and ceiling.
    let cell = grid_cell(&bounds, spans.len(), cfg.cell, &path, &mut warnings);
    let (min, max) = ([bounds.min[0], bounds.min[1]], [bounds.max[0], bounds.max[1]]);
    let mut grids: Vec<LevelGrid> = spans.iter().map(|s| LevelGrid::new(*s, min, max, cell)).collect();
    pass(source, Stage::Grid, progress, |p| {
        if let Some(g) = grids.iter_mut().find(|g| in_band(&g.span, p.z)) {
            g.add(p);
        }
    })?;
    warnings.extend(source.warnings());
    progress(Stage::Walls, count);
    Ok(plan::build(grids, cfg, operator, warnings, count))
}

/// Points this far inside the floor and ceiling belong to walls and furniture, not to the
/// horizontal surfaces themselves.
fn in_band(span: &LevelSpan, z: f64) -> bool {
    z > span.floor + 0.15 && z < span.ceiling - 0.15
}

/// Most bytes the plan grids may take: the cells of every level, and the working grids of the
/// level being built. The cloud's extent, not its point count, sets the grids' size, so a scan
/// with far outliers or an aerial cloud of a campus must coarsen the cell rather than grow
/// (a point-cloud job stays within 1 GB with the octree's and the readers' buffers).
pub const GRID_BUDGET_BYTES: f64 = 512.0 * 1024.0 * 1024.0;

/// Bytes the plan grids of `levels` levels take at `cells` cells each: every level's [`grid::Cell`]s
/// held through the pass, plus one level's wall flags, PCA lines and region labels
/// (`walls::wall_cells`, `walls::cell_lines`, `walls::grow_regions`).
pub fn grid_bytes(cells: f64, levels: usize) -> f64 {
    use std::mem::size_of;
    let held = (size_of::<grid::Cell>() * levels) as f64;
    let working = (size_of::<bool>() + size_of::<Option<pca::Line>>() + 2 * size_of::<usize>()) as f64;
    cells * (held + working)
}

/// The configured cell, coarsened until the grids fit [`GRID_BUDGET_BYTES`].
pub fn grid_cell(b: &pointcloud::Bounds3, levels: usize, cell: f64, path: &str, warnings: &mut Vec<String>) -> f64 {
    let mut c = cell;
    while grid_bytes((b.size()[0] / c + 1.0) * (b.size()[1] / c + 1.0), levels) > GRID_BUDGET_BYTES {
        c *= 1.5;
    }
    if c > cell {
        warnings.push(format!(
            "{path}: the cloud is {:.0} m x {:.0} m; the grid cell is coarsened to {c:.2} m",
            b.size()[0],
            b.size()[1]
        ));
    }
    c
}

#[cfg(test)]
mod tests {
    use super::{GRID_BUDGET_BYTES, grid_bytes, grid_cell};

    fn bounds(x: f64, y: f64) -> pointcloud::Bounds3 {
        let mut b = pointcloud::Bounds3::empty();
        b.add(&pointcloud::Point::new(0.0, 0.0, 0.0));
        b.add(&pointcloud::Point::new(x, y, 12.0));
        b
    }

    /// Whatever the extent, the grids the reconstruction allocates fit the budget; a building
    /// keeps the configured 10 cm cell.
    #[test]
    fn the_plan_grids_fit_their_budget_for_any_extent() {
        let mut warnings = Vec::new();
        // A 120 m x 130 m building of three levels: 1.6 million cells a level at 10 cm.
        let building = grid_cell(&bounds(120.0, 130.0), 3, 0.1, "b", &mut warnings);
        assert_eq!(building, 0.1);
        assert!(warnings.is_empty());
        for (x, y, levels) in [
            (1_000.0, 1_000.0, 1),
            (2_000.0, 2_000.0, 4),
            (100_000.0, 100_000.0, 12),
            (5e6, 10.0, 1),
        ] {
            let cell = grid_cell(&bounds(x, y), levels, 0.1, "big", &mut warnings);
            let cells = (x / cell + 1.0) * (y / cell + 1.0);
            let bytes = grid_bytes(cells, levels);
            assert!(
                bytes <= GRID_BUDGET_BYTES,
                "{x} m x {y} m, {levels} levels: {cell} m cells, {bytes} bytes"
            );
            // Not coarser than it must be: one step finer would not fit.
            let finer = cell / 1.5;
            assert!(
                cell == 0.1 || grid_bytes((x / finer + 1.0) * (y / finer + 1.0), levels) > GRID_BUDGET_BYTES,
                "{x} m x {y} m: {cell} m is coarser than needed"
            );
        }
        assert!(warnings.iter().all(|w| w.contains("coarsened")), "{warnings:?}");
        // The grid cell stays 72 bytes (moments, height bits, bounds): the budget counts on it.
        assert_eq!(std::mem::size_of::<crate::grid::Cell>(), 72);
    }
}
