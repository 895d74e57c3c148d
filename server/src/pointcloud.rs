//! The point-cloud job: the uploaded file -> a Potree 2.0 octree for the viewer
//! (`crates/pointcloud` reads the formats, `crates/potree` builds the octree), on a blocking
//! thread with progress. The reconstruction of a floor plan from a scan is the offline
//! `lantern reconstruct`; its plan is uploaded with `POST /api/v1/buildings`.

use std::path::PathBuf;
use std::sync::Arc;

use serde_json::{Value, json};

use crate::db::now_ms;
use crate::state::AppState;

pub async fn process(
    app: Arc<AppState>,
    building: String,
    upload: PathBuf,
    format: String,
    out_dir: PathBuf,
    job: i64,
) -> Result<(String, Value), String> {
    let progress_app = app.clone();
    let dir = out_dir.clone();
    let name = building.clone();
    let summary = tokio::task::spawn_blocking(move || {
        let options = pointcloud::ReadOptions {
            format: pointcloud_format(&format),
            ..Default::default()
        };
        let mut cloud = pointcloud::open(&upload, &options).map_err(|e| format!("reading the point cloud: {e}"))?;
        let potree_options = potree::Options {
            name,
            ..Default::default()
        };
        potree::convert_source(&mut cloud, &dir, &potree_options, |p| {
            progress_app.jobs.set_progress(job, p.fraction())
        })
        .map_err(|e| format!("Potree conversion: {e}"))
    })
    .await
    .map_err(|e| format!("point-cloud job panicked: {e}"))??;
    sqlx::query(
        "INSERT OR REPLACE INTO assets (building, name, path, bytes, created_at) VALUES (?, 'potree', ?, ?, ?)",
    )
    .bind(&building)
    .bind(out_dir.display().to_string())
    .bind((summary.octree_bytes + summary.hierarchy_bytes) as i64)
    .bind(now_ms())
    .execute(&app.pool)
    .await
    .map_err(|e| format!("recording the octree: {e}"))?;
    Ok((
        format!(
            "{} points in a Potree octree of {} nodes",
            summary.points, summary.nodes
        ),
        json!({"building": building, "points": summary.points, "nodes": summary.nodes, "depth": summary.depth,
               "octree_bytes": summary.octree_bytes}),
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
