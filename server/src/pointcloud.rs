//! The point-cloud job: the uploaded file -> a Potree 2.0 octree for the viewer
//! (`crates/pointcloud` reads the formats, `crates/potree` builds the octree), on a blocking
//! thread with progress.
//!
//! A cloud uploaded for a building that has no plan yet (an id not known) goes further: the
//! reconstruction (`crates/reconstruct`) finds its levels, walls and doors, the plan becomes the
//! building's, and the prior is built from it, of kind `scan` (`crate::prior_job::build_prior`:
//! its trackers take the scan profile). Progress: the octree 0-40 %, the reconstruction 40-80 %,
//! the prior 80-100 %.

use std::path::PathBuf;
use std::sync::Arc;

use pointcloud::PointSource;
use serde_json::{Value, json};

use crate::state::AppState;

/// How the uploaded file is read.
#[derive(Clone, Debug)]
pub struct Reading {
    pub format: String,
    /// Metres per file unit.
    pub scale: f64,
    pub up: pointcloud::UpAxis,
    /// Number of the lowest level the reconstruction finds.
    pub first_level: i32,
}

impl Reading {
    fn options(&self) -> pointcloud::ReadOptions {
        pointcloud::ReadOptions {
            format: pointcloud_format(&self.format),
            scale: self.scale,
            up: self.up,
            ..Default::default()
        }
    }
}

/// A cloud that refuses to yield more than `cap` points: a job's memory grows with the points it
/// reads (the octree's nodes, the reconstruction's grids), so the cap bounds it whatever the file.
pub struct Capped {
    inner: pointcloud::Cloud,
    cap: u64,
    seen: u64,
}

impl Capped {
    /// Opens the file; refuses it at once when its header declares more points than `cap`.
    pub fn open(path: &std::path::Path, options: &pointcloud::ReadOptions, cap: u64) -> Result<Capped, String> {
        let inner = pointcloud::open(path, options).map_err(|e| format!("reading the point cloud: {e}"))?;
        if let Some(n) = inner.header().point_count.filter(|&n| n > cap) {
            return Err(too_many(n, cap));
        }
        Ok(Capped { inner, cap, seen: 0 })
    }
}

fn too_many(n: u64, cap: u64) -> String {
    format!("the point cloud has {n} points or more, over the limit of {cap} (limits.pointcloud_points): thin it first")
}

impl PointSource for Capped {
    fn header(&self) -> &pointcloud::Header {
        self.inner.header()
    }

    fn next_chunk(&mut self, out: &mut Vec<pointcloud::Point>) -> pointcloud::Result<bool> {
        let more = self.inner.next_chunk(out)?;
        self.seen += out.len() as u64;
        if self.seen > self.cap {
            return Err(pointcloud::Error::Format {
                path: self.inner.header().path.clone(),
                problem: too_many(self.seen, self.cap),
            });
        }
        Ok(more)
    }

    fn rewind(&mut self) -> pointcloud::Result<()> {
        self.seen = 0;
        self.inner.rewind()
    }

    fn skipped_non_finite(&self) -> u64 {
        self.inner.skipped_non_finite()
    }

    fn warnings(&self) -> Vec<String> {
        self.inner.warnings()
    }
}

/// The octree of a cloud, on a blocking thread; progress mapped into `span`.
async fn convert(
    app: &Arc<AppState>,
    building: &str,
    upload: PathBuf,
    reading: &Reading,
    out_dir: PathBuf,
    job: i64,
    span: (f64, f64),
) -> Result<potree::Summary, String> {
    let progress_app = app.clone();
    let name = building.to_string();
    let options = reading.options();
    let cap = app.config.limits.pointcloud_points;
    tokio::task::spawn_blocking(move || {
        let mut cloud = Capped::open(&upload, &options, cap)?;
        let potree_options = potree::Options {
            name,
            ..Default::default()
        };
        potree::convert_source(&mut cloud, &out_dir, &potree_options, |p| {
            progress_app
                .jobs
                .set_progress(job, span.0 + (span.1 - span.0) * p.fraction())
        })
        .map_err(|e| format!("Potree conversion: {e}"))
    })
    .await
    .map_err(|e| format!("point-cloud job panicked: {e}"))?
}

async fn record_octree(
    app: &AppState,
    building: &str,
    out_dir: &std::path::Path,
    summary: &potree::Summary,
) -> Result<(), String> {
    app.store
        .put_asset(
            building,
            "potree",
            out_dir,
            summary.octree_bytes + summary.hierarchy_bytes,
        )
        .await
        .map_err(|e| format!("recording the octree: {e}"))?;
    Ok(())
}

/// A cloud for a known building: its octree.
pub async fn process(
    app: Arc<AppState>,
    building: String,
    upload: PathBuf,
    reading: Reading,
    out_dir: PathBuf,
    job: i64,
) -> Result<(String, Value), String> {
    let summary = convert(&app, &building, upload, &reading, out_dir.clone(), job, (0.0, 1.0)).await?;
    record_octree(&app, &building, &out_dir, &summary).await?;
    Ok((
        format!(
            "{} points in a Potree octree of {} nodes",
            summary.points, summary.nodes
        ),
        json!({"building": building, "points": summary.points, "nodes": summary.nodes, "depth": summary.depth,
               "octree_bytes": summary.octree_bytes}),
    ))
}

/// A cloud for a building without a plan: octree, reconstructed plan (the building is created
/// with it), upload recorded, prior built.
pub async fn process_new_building(
    app: Arc<AppState>,
    building: String,
    name: String,
    upload: PathBuf,
    reading: Reading,
    out_dir: PathBuf,
    job: i64,
) -> Result<(String, Value), String> {
    let summary = convert(
        &app,
        &building,
        upload.clone(),
        &reading,
        out_dir.clone(),
        job,
        (0.0, 0.4),
    )
    .await?;
    let progress_app = app.clone();
    let (options, first_level, file) = (reading.options(), reading.first_level, upload.clone());
    let cap = app.config.limits.pointcloud_points;
    let rec = tokio::task::spawn_blocking(move || {
        let mut cloud = Capped::open(&file, &options, cap)?;
        let total = cloud.header().point_count.unwrap_or(0).max(1) as f64;
        let cfg = reconstruct::Config {
            first_level,
            ..reconstruct::Config::default()
        };
        // Four passes over the points (bounds, levels, grid, walls): 40 % to 80 %.
        let mut progress = |stage: reconstruct::Stage, n: u64| {
            let pass = match stage {
                reconstruct::Stage::Bounds => 0.0,
                reconstruct::Stage::Levels => 1.0,
                reconstruct::Stage::Grid => 2.0,
                reconstruct::Stage::Walls => 3.0,
            };
            let within = (n as f64 / total).min(1.0);
            progress_app.jobs.set_progress(job, 0.4 + 0.1 * (pass + within));
        };
        reconstruct::reconstruct(&mut cloud, &cfg, &reconstruct::OperatorInput::default(), &mut progress)
            .map_err(|e| format!("reconstruction: {e}"))
    })
    .await
    .map_err(|e| format!("reconstruction panicked: {e}"))??;
    let mut plan = rec.plan;
    plan.name = name;
    let walls = plan
        .features
        .iter()
        .filter(|f| matches!(f.kind, floorplan::FeatureKind::Wall { .. }))
        .count();
    let doors = plan
        .features
        .iter()
        .filter(|f| matches!(f.kind, floorplan::FeatureKind::Door { .. }))
        .count();
    app.store
        .insert_building(&building, &plan, &plan.to_geojson_string())
        .await
        .map_err(|e| format!("creating building `{building}` from its reconstruction: {e}"))?;
    let bytes = std::fs::metadata(&upload).map(|m| m.len()).unwrap_or(0);
    app.store
        .put_asset(&building, "upload", &upload, bytes)
        .await
        .map_err(|e| format!("recording the upload: {e}"))?;
    record_octree(&app, &building, &out_dir, &summary).await?;
    let (_, prior) = crate::prior_job::build_prior(
        app.clone(),
        building.clone(),
        plan.clone(),
        crate::store::buildings::PriorKind::Scan,
        job,
        (0.8, 1.0),
    )
    .await?;
    Ok((
        format!(
            "{} points: octree of {} nodes; plan reconstructed ({} levels, {walls} walls, {doors} doors); prior built",
            summary.points,
            summary.nodes,
            plan.levels.len()
        ),
        json!({"building": building, "points": summary.points, "nodes": summary.nodes, "depth": summary.depth,
               "octree_bytes": summary.octree_bytes, "plan": "reconstructed", "levels": plan.levels.len(),
               "walls": walls, "doors": doors, "warnings": rec.warnings, "prior_bytes": prior["bytes"]}),
    ))
}

fn pointcloud_format(format: &str) -> Option<pointcloud::Format> {
    match format {
        "las" | "laz" => Some(pointcloud::Format::Las),
        "ply" => Some(pointcloud::Format::Ply),
        "e57" => Some(pointcloud::Format::E57),
        "xyz" => Some(pointcloud::Format::Xyz),
        _ => None,
    }
}
