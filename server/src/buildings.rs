//! Buildings: floor plans (Lantern GeoJSON), their priors (built as a background job, stored as
//! blobs in the prior crate's format) and point-cloud uploads (streamed to disk, any size).

use std::sync::Arc;

use axum::Json;
use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use futures_util::TryStreamExt;
use serde::Deserialize;
use serde_json::{Value, json};
use tokio::io::AsyncWriteExt;

use crate::auth::Caller;
use crate::error::{ApiError, ApiResult};
use crate::jobs::run_job;
use crate::lookup;
use crate::state::AppState;
use crate::store::buildings::{BuildingRow, PriorKind};
use crate::store::is_unique_violation;

#[derive(Deserialize)]
pub struct CreateQuery {
    /// Building id; default: the plan's name, lower-cased, non-alphanumerics as `-`.
    id: Option<String>,
}

fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    let s = s.trim_matches('-').to_string();
    if s.is_empty() { "building".into() } else { s }
}

fn valid_id(id: &str) -> ApiResult<()> {
    let ok = !id.is_empty() && id.len() <= 64 && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(ApiError::bad_request(format!(
            "building id `{id}`: use 1-64 of [A-Za-z0-9_-]"
        )))
    }
}

#[utoipa::path(post, path = "/api/v1/buildings", tag = "buildings",
    request_body(content = String, description = "Lantern GeoJSON floor plan", content_type = "application/geo+json"),
    responses((status = 201, description = "`{\"id\",\"job\"}`: the prior is built by the job"), (status = 400, description = "invalid plan, naming the feature")))]
pub async fn create(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Query(q): Query<CreateQuery>,
    body: String,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_operator()?;
    let plan =
        floorplan::FloorPlan::from_geojson_str(&body).map_err(|e| ApiError::bad_request(format!("floor plan: {e}")))?;
    crate::plan_limits::check(&plan, &app.config.limits)?;
    let id = q.id.unwrap_or_else(|| slug(&plan.name));
    valid_id(&id)?;
    insert_row(&app, &id, &plan, &body).await?;
    let job = app
        .jobs
        .create("prior", "waiting to build the prior from the plan")
        .await?;
    tokio::spawn(run_job(
        app.clone(),
        job,
        "building the prior from the plan",
        crate::prior_job::build_prior(app.clone(), id.clone(), plan, PriorKind::Plan, job, (0.0, 1.0)),
    ));
    Ok((StatusCode::CREATED, Json(json!({"id": id, "job": job}))))
}

/// Stores a building with its plan (as given in `text`); 409 if the id is taken.
async fn insert_row(app: &AppState, id: &str, plan: &floorplan::FloorPlan, text: &str) -> ApiResult<()> {
    match app.store.insert_building(id, plan, text).await {
        Err(e) if is_unique_violation(&e) => Err(ApiError::conflict(format!("building `{id}` exists"))),
        other => Ok(other?),
    }
}

async fn building_json(app: &AppState, row: &BuildingRow) -> ApiResult<Value> {
    let priors = app.store.prior_kinds(&row.id).await?;
    let has_pointcloud = app.store.has_asset(&row.id, "potree").await?;
    Ok(json!({
        "id": row.id,
        "name": row.name,
        "levels": serde_json::from_str::<Value>(&row.levels).unwrap_or(Value::Null),
        "georef": row.georef.as_deref().and_then(|g| serde_json::from_str::<Value>(g).ok()),
        "has_pointcloud": has_pointcloud,
        "priors": priors,
    }))
}

#[utoipa::path(get, path = "/api/v1/buildings", tag = "buildings", responses((status = 200, description = "all buildings")))]
pub async fn list(State(app): State<Arc<AppState>>, caller: Caller) -> ApiResult<Json<Vec<Value>>> {
    caller.require_reader()?;
    let rows = app.store.buildings().await?;
    let mut out = Vec::with_capacity(rows.len());
    for row in &rows {
        out.push(building_json(&app, row).await?);
    }
    Ok(Json(out))
}

#[utoipa::path(get, path = "/api/v1/buildings/{building}", tag = "buildings", params(("building" = String, Path)),
    responses((status = 200, description = "`{id,name,levels,has_pointcloud,priors}`"), (status = 404, description = "no such building")))]
pub async fn get(State(app): State<Arc<AppState>>, caller: Caller, Path(id): Path<String>) -> ApiResult<Json<Value>> {
    caller.require_reader()?;
    let row = lookup::building(&app.store, &id).await?;
    Ok(Json(building_json(&app, &row).await?))
}

#[utoipa::path(get, path = "/api/v1/buildings/{building}/plan", tag = "buildings", params(("building" = String, Path)),
    responses((status = 200, description = "the floor plan, Lantern GeoJSON")))]
pub async fn plan(State(app): State<Arc<AppState>>, caller: Caller, Path(id): Path<String>) -> ApiResult<Response> {
    caller.require_reader()?;
    let row = lookup::building(&app.store, &id).await?;
    Ok(([(header::CONTENT_TYPE, "application/geo+json")], row.plan).into_response())
}

/// The plan of a building, parsed.
pub async fn load_plan(app: &AppState, id: &str) -> ApiResult<floorplan::FloorPlan> {
    let row = lookup::building(&app.store, id).await?;
    floorplan::FloorPlan::from_geojson_str(&row.plan)
        .map_err(|e| ApiError::internal(format!("stored plan of `{id}`: {e}")))
}

#[derive(Deserialize)]
pub struct HexagonQuery {
    level: Option<i32>,
}

#[utoipa::path(get, path = "/api/v1/buildings/{building}/prior/hexagons", tag = "buildings",
    params(("building" = String, Path), ("level" = Option<i32>, Query)),
    responses((status = 200, description = "`{radius, hexagons:[{q,r,layer,x,y,z,counters}]}`"), (status = 404, description = "no prior yet")))]
pub async fn prior_hexagons(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(id): Path<String>,
    Query(q): Query<HexagonQuery>,
) -> ApiResult<Json<Value>> {
    caller.require_reader()?;
    let data = app.store.building_prior(&id).await?.map(|(_, data)| data);
    let data = data.ok_or_else(|| ApiError::not_found(format!("building `{id}` has no prior (yet)")))?;
    let file = prior::format::read_prior(&data).map_err(|e| ApiError::internal(format!("stored prior: {e}")))?;
    let grid = file
        .map
        .grid
        .ok_or_else(|| ApiError::internal("stored prior has no grid".into()))?;
    // A prism belongs to the level whose floor is at or below its centre.
    let level_of = |z: f64| {
        file.levels
            .iter()
            .filter(|l| l.elevation <= z + 1e-6)
            .max_by(|a, b| a.elevation.total_cmp(&b.elevation))
            .map(|l| l.level)
    };
    let mut hexagons: Vec<Value> = Vec::new();
    let mut prisms: Vec<_> = file.map.counters.iter().collect();
    prisms.sort_by_key(|(p, _)| (p.layer, p.r, p.q));
    for (p, counters) in prisms {
        let x = grid.radius * 3f64.sqrt() * (f64::from(p.q) + f64::from(p.r) / 2.0);
        let y = grid.radius * 1.5 * f64::from(p.r);
        let z = grid.z_origin + (f64::from(p.layer) + 0.5) * grid.layer_height;
        if q.level.is_some_and(|l| level_of(z) != Some(l)) {
            continue;
        }
        hexagons.push(json!({"q": p.q, "r": p.r, "layer": p.layer, "x": x, "y": y, "z": z, "counters": counters}));
    }
    Ok(Json(
        json!({"radius": grid.radius, "layer_height": grid.layer_height, "hexagons": hexagons}),
    ))
}

#[derive(Deserialize)]
pub struct UploadQuery {
    format: String,
    /// For a building without a plan (an id not known yet): its name; default: the id.
    name: Option<String>,
    /// Units of the cloud (m, cm, mm, ft, in; default m) and its up axis (x, y, z, -x, -y, -z;
    /// default z), for the reading and the reconstruction.
    units: Option<String>,
    up: Option<String>,
    /// Number of the lowest level the reconstruction finds (default 0).
    first_level: Option<i32>,
}

#[utoipa::path(put, path = "/api/v1/buildings/{building}/pointcloud", tag = "buildings",
    params(("building" = String, Path), ("format" = String, Query, description = "las|laz|ply|e57|xyz")),
    request_body(content = Vec<u8>, description = "the point cloud, streamed", content_type = "application/octet-stream"),
    responses((status = 202, description = "`{\"job\",\"bytes\"}`")))]
pub async fn upload_pointcloud(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(id): Path<String>,
    Query(q): Query<UploadQuery>,
    body: Body,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_operator()?;
    valid_id(&id)?;
    // A building without a plan is made from its cloud: reconstruction, then prior.
    let known = match lookup::building(&app.store, &id).await {
        Ok(_) => true,
        Err(e) if e.status == StatusCode::NOT_FOUND => false,
        Err(e) => return Err(e),
    };
    let format = q.format.to_ascii_lowercase();
    if !["las", "laz", "ply", "e57", "xyz"].contains(&format.as_str()) {
        return Err(ApiError::bad_request(format!(
            "query `format` = `{}`: expected las, laz, ply, e57 or xyz",
            q.format
        )));
    }
    let scale = pointcloud::ReadOptions::scale_of_unit(q.units.as_deref().unwrap_or("m"))
        .map_err(|e| ApiError::bad_request(format!("query `units`: {e}")))?;
    let up =
        q.up.as_deref()
            .unwrap_or("z")
            .parse::<pointcloud::UpAxis>()
            .map_err(|e| ApiError::bad_request(format!("query `up`: {e}")))?;
    let reading = crate::pointcloud::Reading {
        format: format.clone(),
        scale,
        up,
        first_level: q.first_level.unwrap_or(0),
    };
    let dir = app.config.data_dir.join(&id);
    tokio::fs::create_dir_all(&dir)
        .await
        .map_err(|e| ApiError::internal(format!("creating {}: {e}", dir.display())))?;
    let path = dir.join(format!("upload.{format}"));
    let bytes = stream_to_file(body, &path, app.config.limits.pointcloud_bytes).await?;
    let potree_dir = dir.join("potree");
    if !known {
        let job = app
            .jobs
            .create("pointcloud", "waiting to reconstruct the building from its point cloud")
            .await?;
        let name = q.name.clone().unwrap_or_else(|| id.clone());
        let work =
            crate::pointcloud::process_new_building(app.clone(), id.clone(), name, path, reading, potree_dir, job);
        let start = "point cloud -> octree, reconstructed plan, prior";
        tokio::spawn(run_job(app.clone(), job, start, work));
        return Ok((
            StatusCode::ACCEPTED,
            Json(json!({"job": job, "bytes": bytes, "reconstruct": true})),
        ));
    }
    app.store.put_asset(&id, "upload", &path, bytes).await?;
    let job = app
        .jobs
        .create("pointcloud", "waiting to process the point cloud")
        .await?;
    let work = crate::pointcloud::process(app.clone(), id.clone(), path, reading, potree_dir, job);
    tokio::spawn(run_job(app.clone(), job, "processing the point cloud", work));
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"job": job, "bytes": bytes, "reconstruct": false})),
    ))
}

/// Writes the body to a temporary file chunk by chunk (never all in memory), then renames it.
/// Streams the body to `path` (through a `.partial` file); more than `limit` bytes: 413, and
/// nothing is kept.
async fn stream_to_file(body: Body, path: &std::path::Path, limit: u64) -> ApiResult<u64> {
    let partial = path.with_extension("partial");
    let io = |e: std::io::Error| ApiError::internal(format!("writing {}: {e}", partial.display()));
    let mut file = tokio::fs::File::create(&partial).await.map_err(io)?;
    let mut stream = body.into_data_stream();
    let mut bytes = 0u64;
    while let Some(chunk) = stream
        .try_next()
        .await
        .map_err(|e| ApiError::bad_request(format!("upload interrupted: {e}")))?
    {
        bytes += chunk.len() as u64;
        if bytes > limit {
            drop(file);
            let _ = tokio::fs::remove_file(&partial).await;
            return Err(ApiError::too_large(format!(
                "the point cloud is larger than the limit of {limit} bytes (limits.pointcloud_bytes)"
            )));
        }
        file.write_all(&chunk).await.map_err(io)?;
    }
    file.sync_all().await.map_err(io)?;
    drop(file);
    tokio::fs::rename(&partial, path).await.map_err(io)?;
    Ok(bytes)
}

#[utoipa::path(get, path = "/api/v1/buildings/{building}/pointcloud/{file}", tag = "buildings",
    params(("building" = String, Path), ("file" = String, Path, description = "metadata.json | hierarchy.bin | octree.bin")),
    responses((status = 200, description = "the file (HTTP Range supported)"), (status = 404, description = "no octree yet")))]
pub async fn pointcloud_file(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((id, file)): Path<(String, String)>,
    request: axum::extract::Request,
) -> ApiResult<Response> {
    caller.require_reader()?;
    if !["metadata.json", "hierarchy.bin", "octree.bin"].contains(&file.as_str()) {
        return Err(ApiError::not_found(format!(
            "`{file}`: expected metadata.json, hierarchy.bin or octree.bin"
        )));
    }
    valid_id(&id)?;
    let path = app.config.data_dir.join(&id).join("potree").join(&file);
    if !path.exists() {
        return Err(ApiError::not_found(format!(
            "building `{id}` has no point-cloud octree (yet)"
        )));
    }
    use tower::ServiceExt;
    let served = tower_http::services::ServeFile::new(path).oneshot(request).await;
    Ok(served.map_err(|e| ApiError::internal(e.to_string()))?.into_response())
}
