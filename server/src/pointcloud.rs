//! The point-cloud jobs. A building keeps every cloud uploaded for it (`crate::store::pointclouds`);
//! each is placed in the building frame by its own transform and, when its geo-reference differs
//! from the building's, through WGS84 (`crate::cloud_frame`). The clouds, merged in that frame,
//! become the building's Potree 2.0 octree for the viewer (`crates/potree`) and, for a building
//! whose plan comes from its clouds, the reconstruction (`crates/reconstruct`) and the prior of
//! kind `scan` (`crate::prior_job::build_prior`: its trackers take the scan profile).
//!
//! A new file is read whole before it joins the others: a cloud that turns out bad is dropped
//! with its file and the building's other clouds, octree and plan stay as they were. The octree
//! is written beside the served one and swapped in when complete. One rebuild of a building runs
//! at a time on a server.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use floorplan::GeoReference;
use pointcloud::PointSource;
use serde_json::{Value, json};

use crate::cloud_frame::{self, Rigid};
use crate::state::AppState;
use crate::store::pointclouds::{NewPointCloud, PointCloudRow};

/// How an uploaded file is read.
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

/// An uploaded cloud as its upload describes it: its file, how to read it, what took it, its
/// geo-reference and its own transform.
#[derive(Clone, Debug)]
pub struct Upload {
    pub building: String,
    pub path: PathBuf,
    pub bytes: u64,
    pub reading: Reading,
    /// The query's text of the up axis, as stored.
    pub up: String,
    pub source: String,
    pub georef: Option<GeoReference>,
    pub transform: Rigid,
}

impl Upload {
    pub fn row(&self) -> NewPointCloud {
        NewPointCloud {
            building: self.building.clone(),
            source: self.source.clone(),
            format: self.reading.format.clone(),
            scale: self.reading.scale,
            up: self.up.clone(),
            georef: self
                .georef
                .as_ref()
                .map(|g| serde_json::to_string(g).unwrap_or_default()),
            transform: serde_json::to_string(&self.transform.rows()).unwrap_or_default(),
            path: self.path.display().to_string(),
            bytes: self.bytes,
        }
    }

    fn placed(&self, place: Rigid) -> Placed {
        Placed {
            path: self.path.clone(),
            options: self.reading.options(),
            place,
        }
    }
}

/// Where a stored cloud's file is, how it is read and where it goes in the building frame.
#[derive(Clone, Debug)]
pub struct Placed {
    pub path: PathBuf,
    pub options: pointcloud::ReadOptions,
    pub place: Rigid,
}

/// A stored cloud's reading, own transform and geo-reference, from its row.
pub fn stored(row: &PointCloudRow) -> Result<(pointcloud::ReadOptions, Rigid, Option<GeoReference>), String> {
    let what = |e: String| format!("stored cloud {} of `{}`: {e}", row.id, row.building);
    let up = row.up.parse::<pointcloud::UpAxis>().map_err(what)?;
    let rows: [[f64; 4]; 3] = serde_json::from_str(&row.transform).map_err(|e| what(e.to_string()))?;
    let own = Rigid::from_rows(&rows).map_err(what)?;
    let georef = match &row.georef {
        Some(text) => Some(serde_json::from_str::<GeoReference>(text).map_err(|e| what(e.to_string()))?),
        None => None,
    };
    let options = pointcloud::ReadOptions {
        format: pointcloud_format(&row.format),
        scale: row.scale,
        up,
        ..Default::default()
    };
    Ok((options, own, georef))
}

/// A stored cloud's placement in a building with geo-reference `building`.
pub fn placement(row: &PointCloudRow, building: Option<&GeoReference>) -> Result<Placed, String> {
    let (options, own, georef) = stored(row)?;
    let place = cloud_frame::to_building(&own, georef.as_ref(), building)
        .map_err(|e| format!("cloud {} of `{}`: {e}", row.id, row.building))?;
    Ok(Placed {
        path: PathBuf::from(&row.path),
        options,
        place,
    })
}

/// Several clouds read one after the other, each moved into the building frame, refusing to
/// yield more than `cap` points in all: a job's memory grows with the points it reads (the
/// octree's nodes, the reconstruction's grids), so the cap bounds it whatever the files.
pub struct Merged {
    parts: Vec<Placed>,
    current: usize,
    open: Option<pointcloud::Cloud>,
    header: pointcloud::Header,
    cap: u64,
    seen: u64,
    skipped: u64,
}

impl Merged {
    /// Opens each file once for its header; refuses at once when the headers declare more
    /// points than `cap` together.
    pub fn open(parts: Vec<Placed>, cap: u64) -> Result<Merged, String> {
        let Some(first) = parts.first() else {
            return Err("no point cloud to read".into());
        };
        let mut declared = Some(0u64);
        let mut has_color = false;
        let mut format = pointcloud::Format::Xyz;
        for (i, part) in parts.iter().enumerate() {
            let cloud =
                pointcloud::open(&part.path, &part.options).map_err(|e| format!("reading the point cloud: {e}"))?;
            let h = cloud.header();
            declared = declared.zip(h.point_count).map(|(a, b)| a + b);
            has_color |= h.has_color;
            if i == 0 {
                format = h.format;
            }
        }
        if let Some(n) = declared.filter(|&n| n > cap) {
            return Err(too_many(n, cap));
        }
        let path = if parts.len() == 1 {
            first.path.clone()
        } else {
            first.path.parent().map(Path::to_path_buf).unwrap_or_default()
        };
        let header = pointcloud::Header {
            path,
            format,
            point_count: declared,
            bounds: None,
            has_color,
        };
        Ok(Merged {
            parts,
            current: 0,
            open: None,
            header,
            cap,
            seen: 0,
            skipped: 0,
        })
    }

    /// Points read so far.
    pub fn seen(&self) -> u64 {
        self.seen
    }
}

fn too_many(n: u64, cap: u64) -> String {
    format!("the point cloud has {n} points or more, over the limit of {cap} (limits.pointcloud_points): thin it first")
}

impl PointSource for Merged {
    fn header(&self) -> &pointcloud::Header {
        &self.header
    }

    fn next_chunk(&mut self, out: &mut Vec<pointcloud::Point>) -> pointcloud::Result<bool> {
        loop {
            let Some(part) = self.parts.get(self.current) else {
                out.clear();
                return Ok(false);
            };
            let cloud = match &mut self.open {
                Some(cloud) => cloud,
                None => self.open.insert(pointcloud::open(&part.path, &part.options)?),
            };
            if cloud.next_chunk(out)? {
                let place = part.place;
                if !place.is_identity() {
                    for p in out.iter_mut() {
                        [p.x, p.y, p.z] = place.apply([p.x, p.y, p.z]);
                    }
                }
                self.seen += out.len() as u64;
                if self.seen > self.cap {
                    return Err(pointcloud::Error::Format {
                        path: part.path.clone(),
                        problem: too_many(self.seen, self.cap),
                    });
                }
                return Ok(true);
            }
            self.skipped += cloud.skipped_non_finite();
            self.open = None;
            self.current += 1;
        }
    }

    fn rewind(&mut self) -> pointcloud::Result<()> {
        self.current = 0;
        self.open = None;
        self.seen = 0;
        self.skipped = 0;
        Ok(())
    }

    fn skipped_non_finite(&self) -> u64 {
        self.skipped + self.open.as_ref().map_or(0, |c| c.skipped_non_finite())
    }
}

/// Reads a new cloud whole (in a blocking thread); its point count. A file that cannot be read
/// to its end, has no point, or has too many is refused naming why.
async fn check(app: &Arc<AppState>, part: Placed, job: i64, span: (f64, f64)) -> Result<u64, String> {
    let cap = app.config.limits.pointcloud_points;
    let progress_app = app.clone();
    tokio::task::spawn_blocking(move || {
        let path = part.path.clone();
        let mut cloud = Merged::open(vec![part], cap)?;
        let total = cloud.header().point_count.unwrap_or(0).max(1) as f64;
        let mut chunk = Vec::new();
        while cloud
            .next_chunk(&mut chunk)
            .map_err(|e| format!("reading the point cloud: {e}"))?
        {
            let within = (cloud.seen() as f64 / total).min(1.0);
            progress_app.jobs.set_progress(job, span.0 + (span.1 - span.0) * within);
        }
        match cloud.seen() {
            0 => Err(format!("{}: no point with finite coordinates", path.display())),
            n => Ok(n),
        }
    })
    .await
    .map_err(|e| format!("point-cloud check panicked: {e}"))?
}

/// The octree of the merged clouds, on a blocking thread; progress mapped into `span`. Written
/// into `potree.next` beside the served `potree` and swapped in when complete.
async fn convert(
    app: &Arc<AppState>,
    building: &str,
    parts: Vec<Placed>,
    job: i64,
    span: (f64, f64),
) -> Result<potree::Summary, String> {
    let progress_app = app.clone();
    let name = building.to_string();
    let cap = app.config.limits.pointcloud_points;
    let dir = app.config.data_dir.join(building);
    tokio::task::spawn_blocking(move || {
        let mut cloud = Merged::open(parts, cap)?;
        let next = dir.join("potree.next");
        let _ = std::fs::remove_dir_all(&next);
        let potree_options = potree::Options {
            name,
            ..Default::default()
        };
        let summary = potree::convert_source(&mut cloud, &next, &potree_options, |p| {
            progress_app
                .jobs
                .set_progress(job, span.0 + (span.1 - span.0) * p.fraction())
        })
        .map_err(|e| format!("Potree conversion: {e}"))?;
        swap_in(&next, &dir.join("potree")).map_err(|e| format!("putting the new octree in place: {e}"))?;
        Ok(summary)
    })
    .await
    .map_err(|e| format!("point-cloud job panicked: {e}"))?
}

/// Moves a complete octree folder to where it is served, the old one out of the way first.
fn swap_in(next: &Path, served: &Path) -> std::io::Result<()> {
    let old = served.with_extension("old");
    let _ = std::fs::remove_dir_all(&old);
    if served.exists() {
        std::fs::rename(served, &old)?;
    }
    std::fs::rename(next, served)?;
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// The reconstruction of the merged clouds, on a blocking thread; progress mapped into `span`.
async fn reconstruct_plan(
    app: &Arc<AppState>,
    parts: Vec<Placed>,
    first_level: i32,
    job: i64,
    span: (f64, f64),
) -> Result<reconstruct::Reconstruction, String> {
    let progress_app = app.clone();
    let cap = app.config.limits.pointcloud_points;
    tokio::task::spawn_blocking(move || {
        let mut cloud = Merged::open(parts, cap)?;
        let total = cloud.header().point_count.unwrap_or(0).max(1) as f64;
        let cfg = reconstruct::Config {
            first_level,
            ..reconstruct::Config::default()
        };
        // Four passes over the points (bounds, levels, grid, walls).
        let mut progress = |stage: reconstruct::Stage, n: u64| {
            let pass = match stage {
                reconstruct::Stage::Bounds => 0.0,
                reconstruct::Stage::Levels => 1.0,
                reconstruct::Stage::Grid => 2.0,
                reconstruct::Stage::Walls => 3.0,
            };
            let within = (n as f64 / total).min(1.0);
            progress_app
                .jobs
                .set_progress(job, span.0 + (span.1 - span.0) * (pass + within) / 4.0);
        };
        reconstruct::reconstruct(&mut cloud, &cfg, &reconstruct::OperatorInput::default(), &mut progress)
            .map_err(|e| format!("reconstruction: {e}"))
    })
    .await
    .map_err(|e| format!("reconstruction panicked: {e}"))?
}

/// One rebuild of a building's merged products at a time on this server.
fn building_lock(building: &str) -> Arc<tokio::sync::Mutex<()>> {
    static LOCKS: Mutex<Option<HashMap<String, Arc<tokio::sync::Mutex<()>>>>> = Mutex::new(None);
    let mut locks = LOCKS.lock().expect("rebuild locks");
    locks
        .get_or_insert_with(HashMap::new)
        .entry(building.to_string())
        .or_default()
        .clone()
}

/// What changes before a rebuild, under the building's lock.
pub enum Change {
    /// A cloud recorded as `checking` whose file was read whole: `ready` with its count.
    Added { id: i64, points: u64 },
    /// A new file for cloud `id`: the row takes it and the old file is removed.
    Replaced {
        id: i64,
        upload: Box<Upload>,
        points: u64,
        old_path: PathBuf,
    },
    /// Cloud `id` is gone from the store: its file is removed.
    Removed { path: PathBuf },
}

/// Applies `change`, then builds the building's octree from its ready clouds merged and, if its
/// plan comes from its clouds, the plan (numbered from its lowest level as stored) and the prior
/// again.
pub async fn rebuild(
    app: Arc<AppState>,
    building: String,
    change: Change,
    job: i64,
    span_start: f64,
) -> Result<(String, Value), String> {
    let lock = building_lock(&building);
    let _held = lock.lock().await;
    let store_err = |e: sqlx::Error| format!("store: {e}");
    let changed = match change {
        Change::Added { id, points } => {
            app.store.pointcloud_ready(id, points).await.map_err(store_err)?;
            id
        }
        Change::Replaced {
            id,
            upload,
            points,
            old_path,
        } => {
            if !app
                .store
                .replace_pointcloud(id, &upload.row(), points)
                .await
                .map_err(store_err)?
            {
                let _ = tokio::fs::remove_file(&upload.path).await;
                return Err(format!("cloud {id} of `{building}` was removed meanwhile"));
            }
            if old_path != upload.path {
                let _ = tokio::fs::remove_file(&old_path).await;
            }
            id
        }
        Change::Removed { path } => {
            let _ = tokio::fs::remove_file(&path).await;
            0
        }
    };
    let row = app.store.building(&building).await.map_err(store_err)?;
    let row = row.ok_or_else(|| format!("building `{building}` was removed meanwhile"))?;
    let georef: Option<GeoReference> = row.georef.as_deref().and_then(|g| serde_json::from_str(g).ok());
    let clouds: Vec<PointCloudRow> = app
        .store
        .pointclouds(&building)
        .await
        .map_err(store_err)?
        .into_iter()
        .filter(|c| c.state == "ready")
        .collect();
    let parts = clouds
        .iter()
        .map(|c| placement(c, georef.as_ref()))
        .collect::<Result<Vec<_>, _>>()?;
    if parts.is_empty() {
        let served = app.config.data_dir.join(&building).join("potree");
        let _ = tokio::fs::remove_dir_all(&served).await;
        app.store.delete_asset(&building, "potree").await.map_err(store_err)?;
        return Ok((
            format!("`{building}` has no point cloud left: its octree is removed"),
            json!({"building": building, "clouds": 0, "points": 0}),
        ));
    }
    let from_clouds = app.store.plan_from(&building).await.map_err(store_err)?.as_deref() == Some("pointclouds");
    let octree_end = if from_clouds { 0.5 } else { 1.0 };
    let summary = convert(&app, &building, parts.clone(), job, (span_start, octree_end)).await?;
    record_octree(&app, &building, &summary).await?;
    let mut result = json!({"building": building, "cloud": changed, "clouds": parts.len(), "points": summary.points,
                            "nodes": summary.nodes, "depth": summary.depth, "octree_bytes": summary.octree_bytes});
    let mut message = format!(
        "{} clouds, {} points in a Potree octree of {} nodes",
        parts.len(),
        summary.points,
        summary.nodes
    );
    if from_clouds {
        let levels: Vec<floorplan::Level> = serde_json::from_str(&row.levels).unwrap_or_default();
        let first_level = levels.iter().map(|l| l.level).min().unwrap_or(0);
        let rec = reconstruct_plan(&app, parts, first_level, job, (0.5, 0.8)).await?;
        let mut plan = rec.plan;
        plan.name = row.name.clone();
        plan.georef = georef;
        app.store
            .put_reconstructed_plan(&building, &plan)
            .await
            .map_err(|e| format!("storing the reconstructed plan: {e}"))?;
        let (_, prior) = crate::prior_job::build_prior(
            app.clone(),
            building.clone(),
            plan.clone(),
            crate::store::buildings::PriorKind::Scan,
            job,
            (0.8, 1.0),
        )
        .await?;
        add_plan(&mut result, &plan, rec.warnings, &prior);
        message.push_str("; plan reconstructed from them; prior built");
    }
    Ok((message, result))
}

async fn record_octree(app: &AppState, building: &str, summary: &potree::Summary) -> Result<(), String> {
    let served = app.config.data_dir.join(building).join("potree");
    app.store
        .put_asset(
            building,
            "potree",
            &served,
            summary.octree_bytes + summary.hierarchy_bytes,
        )
        .await
        .map_err(|e| format!("recording the octree: {e}"))
}

fn add_plan(result: &mut Value, plan: &floorplan::FloorPlan, warnings: Vec<String>, prior: &Value) {
    let count = |wall: bool| {
        plan.features
            .iter()
            .filter(|f| match f.kind {
                floorplan::FeatureKind::Wall { .. } => wall,
                floorplan::FeatureKind::Door { .. } => !wall,
                _ => false,
            })
            .count()
    };
    result["plan"] = json!("reconstructed");
    result["levels"] = json!(plan.levels.len());
    result["walls"] = json!(count(true));
    result["doors"] = json!(count(false));
    result["warnings"] = json!(warnings);
    result["prior_bytes"] = prior["bytes"].clone();
}

/// A cloud added to a known building (recorded as cloud `id`, `checking`): read whole, then
/// merged with the others. A bad file is dropped with its row.
pub async fn add(app: Arc<AppState>, id: i64, upload: Upload, job: i64) -> Result<(String, Value), String> {
    let placed = upload.placed(Rigid::IDENTITY);
    let points = match check(&app, placed, job, (0.0, 0.2)).await {
        Ok(n) => n,
        Err(e) => {
            let _ = app.store.delete_pointcloud(&upload.building, id).await;
            let _ = tokio::fs::remove_file(&upload.path).await;
            return Err(format!(
                "cloud not added (the building's other clouds are unchanged): {e}"
            ));
        }
    };
    rebuild(app, upload.building.clone(), Change::Added { id, points }, job, 0.2).await
}

/// A new file for cloud `id` (whose file is `old_path`): read whole, then in its place. A bad
/// file is dropped and the cloud keeps its old one.
pub async fn replace(
    app: Arc<AppState>,
    id: i64,
    old_path: PathBuf,
    upload: Upload,
    job: i64,
) -> Result<(String, Value), String> {
    let placed = upload.placed(Rigid::IDENTITY);
    let points = match check(&app, placed, job, (0.0, 0.2)).await {
        Ok(n) => n,
        Err(e) => {
            let _ = tokio::fs::remove_file(&upload.path).await;
            return Err(format!("cloud {id} not replaced (it keeps its old file): {e}"));
        }
    };
    let change = Change::Replaced {
        id,
        upload: Box::new(upload.clone()),
        points,
        old_path,
    };
    rebuild(app, upload.building.clone(), change, job, 0.2).await
}

/// A cloud for a building without a plan: read whole, reconstructed (the building is created
/// with the plan, in the cloud's frame and with its geo-reference), recorded as the building's
/// default cloud, its octree built and the prior.
pub async fn create_building(
    app: Arc<AppState>,
    name: String,
    upload: Upload,
    job: i64,
) -> Result<(String, Value), String> {
    let building = upload.building.clone();
    let drop_file = |e: String| {
        let path = upload.path.clone();
        async move {
            let _ = tokio::fs::remove_file(&path).await;
            e
        }
    };
    let placed = upload.placed(upload.transform);
    let points = match check(&app, placed.clone(), job, (0.0, 0.1)).await {
        Ok(n) => n,
        Err(e) => return Err(drop_file(e).await),
    };
    let rec = match reconstruct_plan(&app, vec![placed], upload.reading.first_level, job, (0.1, 0.5)).await {
        Ok(rec) => rec,
        Err(e) => return Err(drop_file(e).await),
    };
    let mut plan = rec.plan;
    plan.name = name;
    plan.georef = upload.georef.clone();
    if let Err(e) = app
        .store
        .insert_building(&building, &plan, &plan.to_geojson_string())
        .await
    {
        return Err(drop_file(format!("creating building `{building}` from its reconstruction: {e}")).await);
    }
    let store_err = |e: sqlx::Error| format!("store: {e}");
    app.store
        .put_reconstructed_plan(&building, &plan)
        .await
        .map_err(store_err)?;
    let id = app
        .store
        .insert_pointcloud(&upload.row(), true)
        .await
        .map_err(store_err)?;
    app.store.pointcloud_ready(id, points).await.map_err(store_err)?;
    let parts = vec![upload.placed(upload.transform)];
    let summary = convert(&app, &building, parts, job, (0.5, 0.8)).await?;
    record_octree(&app, &building, &summary).await?;
    let (_, prior) = crate::prior_job::build_prior(
        app.clone(),
        building.clone(),
        plan.clone(),
        crate::store::buildings::PriorKind::Scan,
        job,
        (0.8, 1.0),
    )
    .await?;
    let mut result = json!({"building": building, "cloud": id, "clouds": 1, "points": summary.points,
                            "nodes": summary.nodes, "depth": summary.depth, "octree_bytes": summary.octree_bytes});
    add_plan(&mut result, &plan, rec.warnings, &prior);
    Ok((
        format!(
            "{} points: octree of {} nodes; plan reconstructed ({} levels, {} walls, {} doors); prior built",
            summary.points, summary.nodes, result["levels"], result["walls"], result["doors"]
        ),
        result,
    ))
}

/// A new file's name in the building's cloud folder: never the name of another.
pub fn new_path(dir: &Path, format: &str) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!("{}-{n}.{format}", crate::store::now_ms()))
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

/// Opens the file for its header only (in a blocking thread): a file that is no point cloud of
/// its format is refused at the upload, before any job.
pub async fn check_header(path: PathBuf, reading: &Reading) -> Result<(), String> {
    let options = reading.options();
    tokio::task::spawn_blocking(move || pointcloud::open(&path, &options).map(|_| ()))
        .await
        .map_err(|e| format!("reading the header panicked: {e}"))?
        .map_err(|e| format!("reading the point cloud: {e}"))
}
