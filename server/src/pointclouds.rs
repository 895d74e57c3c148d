//! `/api/v1/buildings/{b}/pointclouds`: the operator lists, adds, replaces and removes the clouds
//! of a building (an aerial envelope, indoor scans, stereo sequences). A file is streamed to disk
//! (any size up to `limits.pointcloud_bytes`), its header read at once (a file that is no point
//! cloud is a 400), and the rest is a job (`crate::pointcloud`): the file read whole, then the
//! building's octree (and its reconstructed plan, for a building made from its clouds) built
//! again from all its clouds merged.

use std::sync::Arc;

use axum::Json;
use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use futures_util::TryStreamExt;
use serde::Deserialize;
use serde_json::{Value, json};
use tokio::io::AsyncWriteExt;

use crate::auth::Caller;
use crate::cloud_frame::{self, Rigid};
use crate::error::{ApiError, ApiResult};
use crate::jobs::run_job;
use crate::lookup;
use crate::pointcloud::{Change, Reading, Upload};
use crate::state::AppState;
use crate::store::pointclouds::PointCloudRow;

/// How an uploaded cloud is read and placed (the query of every upload).
#[derive(Clone, Debug, Deserialize)]
pub struct CloudQuery {
    /// las, laz, ply, e57 or xyz.
    pub format: String,
    /// Units of the file (m, cm, mm, ft, in; default m) and its up axis (x, y, z, -x, -y, -z;
    /// default z).
    pub units: Option<String>,
    pub up: Option<String>,
    /// What took it: a word of 1-32 of [a-z0-9_-], e.g. aerial, indoor, stereo, scan (default).
    pub source: Option<String>,
    /// The cloud frame's geo-reference, `lat,lon,height,rotation_deg`; default: the building's.
    pub georef: Option<String>,
    /// The cloud's own rigid transform from the file (metres, z up) into its frame: 12 numbers,
    /// the rows of `[R | t]`; default: none.
    pub transform: Option<String>,
    /// For a building without a plan (an id not known yet): its name; default: the id.
    pub name: Option<String>,
    /// For a building made from this cloud: the number of the lowest level the reconstruction
    /// finds (default 0); later reconstructions keep the plan's numbering.
    pub first_level: Option<i32>,
}

/// The building a cloud is for, as the upload finds it.
struct Target {
    known: bool,
    georef: Option<floorplan::GeoReference>,
}

async fn target(app: &AppState, building: &str) -> ApiResult<Target> {
    crate::buildings::valid_id(building)?;
    match lookup::building(&app.store, building).await {
        Ok(row) => Ok(Target {
            known: true,
            georef: row.georef.as_deref().and_then(|g| serde_json::from_str(g).ok()),
        }),
        Err(e) if e.status == StatusCode::NOT_FOUND => Ok(Target {
            known: false,
            georef: None,
        }),
        Err(e) => Err(e),
    }
}

/// The query checked, the body streamed to a new file of the building's cloud folder and its
/// header read; every refusal names the query field or the file's problem, and keeps nothing.
async fn receive(app: &AppState, building: &str, target: &Target, q: &CloudQuery, body: Body) -> ApiResult<Upload> {
    let format = q.format.to_ascii_lowercase();
    if !["las", "laz", "ply", "e57", "xyz"].contains(&format.as_str()) {
        return Err(ApiError::bad_request(format!(
            "query `format` = `{}`: expected las, laz, ply, e57 or xyz",
            q.format
        )));
    }
    let scale = pointcloud::ReadOptions::scale_of_unit(q.units.as_deref().unwrap_or("m"))
        .map_err(|e| ApiError::bad_request(format!("query `units`: {e}")))?;
    let up_text = q.up.as_deref().unwrap_or("z").to_ascii_lowercase();
    let up = up_text
        .parse::<pointcloud::UpAxis>()
        .map_err(|e| ApiError::bad_request(format!("query `up`: {e}")))?;
    let source = q.source.clone().unwrap_or_else(|| "scan".into());
    let word = |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_';
    if source.is_empty() || source.len() > 32 || !source.chars().all(word) {
        return Err(ApiError::bad_request(format!(
            "query `source` = `{source}`: use 1-32 of [a-z0-9_-], e.g. aerial, indoor, stereo, scan"
        )));
    }
    let georef = match &q.georef {
        Some(text) => {
            Some(cloud_frame::parse_georef(text).map_err(|e| ApiError::bad_request(format!("query `georef`: {e}")))?)
        }
        None => None,
    };
    if georef.is_some() && target.known && target.georef.is_none() {
        return Err(ApiError::bad_request(format!(
            "query `georef`: building `{building}` has no geo-reference, so a cloud's cannot be placed in it; \
             leave `georef` out (`transform` then places the cloud in the building frame)"
        )));
    }
    let transform = match &q.transform {
        Some(text) => Rigid::parse(text).map_err(|e| ApiError::bad_request(format!("query `transform`: {e}")))?,
        None => Rigid::IDENTITY,
    };
    let reading = Reading {
        format: format.clone(),
        scale,
        up,
        first_level: q.first_level.unwrap_or(0),
    };
    let dir = app.config.data_dir.join(building).join("pointclouds");
    tokio::fs::create_dir_all(&dir)
        .await
        .map_err(|e| ApiError::internal(format!("creating {}: {e}", dir.display())))?;
    let path = crate::pointcloud::new_path(&dir, &format);
    let bytes = stream_to_file(body, &path, app.config.limits.pointcloud_bytes).await?;
    if let Err(e) = crate::pointcloud::check_header(path.clone(), &reading).await {
        let _ = tokio::fs::remove_file(&path).await;
        return Err(ApiError::bad_request(e));
    }
    Ok(Upload {
        building: building.to_string(),
        path,
        bytes,
        reading,
        up: up_text,
        source,
        georef,
        transform,
    })
}

/// Streams the body to `path` chunk by chunk (never all in memory) through a `.partial` file;
/// more than `limit` bytes: 413, and nothing is kept.
pub async fn stream_to_file(body: Body, path: &std::path::Path, limit: u64) -> ApiResult<u64> {
    let partial = path.with_extension("partial");
    let io = |e: std::io::Error| ApiError::internal(format!("writing {}: {e}", partial.display()));
    let mut file = tokio::fs::File::create(&partial).await.map_err(io)?;
    let mut stream = body.into_data_stream();
    let mut bytes = 0u64;
    loop {
        let chunk = match stream.try_next().await {
            Ok(Some(chunk)) => chunk,
            Ok(None) => break,
            Err(e) => {
                drop(file);
                let _ = tokio::fs::remove_file(&partial).await;
                return Err(ApiError::bad_request(format!("upload interrupted: {e}")));
            }
        };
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

/// A cloud as listed: what the upload said, where it lands in the building frame
/// (`to_building`, the rows of `[R | t]`), its file's size and count, and its state.
pub fn cloud_json(row: &PointCloudRow, building_georef: Option<&floorplan::GeoReference>) -> Value {
    let stored = crate::pointcloud::stored(row);
    let (transform, to_building) = match &stored {
        Ok((_, own, georef)) => (
            json!(own.rows()),
            cloud_frame::to_building(own, georef.as_ref(), building_georef)
                .map(|r| json!(r.rows()))
                .unwrap_or(Value::Null),
        ),
        Err(_) => (Value::Null, Value::Null),
    };
    json!({
        "id": row.id,
        "source": row.source,
        "format": row.format,
        "scale": row.scale,
        "up": row.up,
        "georef": row.georef.as_deref().and_then(|g| serde_json::from_str::<Value>(g).ok()),
        "transform": transform,
        "to_building": to_building,
        "bytes": row.bytes,
        "points": row.points,
        "state": row.state,
        "default": row.is_default,
        "created_at": row.created_at,
        "updated_at": row.updated_at,
    })
}

#[utoipa::path(get, path = "/api/v1/buildings/{building}/pointclouds", tag = "buildings",
    params(("building" = String, Path)),
    responses((status = 200, description = "the building's clouds, oldest first: `[{id,source,format,scale,up,georef,transform,to_building,bytes,points,state,default,created_at,updated_at}]`"),
        (status = 404, description = "no such building")))]
pub async fn list(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(building): Path<String>,
) -> ApiResult<Json<Vec<Value>>> {
    caller.require_operator()?;
    let row = lookup::building(&app.store, &building).await?;
    let georef: Option<floorplan::GeoReference> = row.georef.as_deref().and_then(|g| serde_json::from_str(g).ok());
    let clouds = app.store.pointclouds(&building).await?;
    Ok(Json(clouds.iter().map(|c| cloud_json(c, georef.as_ref())).collect()))
}

#[utoipa::path(get, path = "/api/v1/buildings/{building}/pointclouds/{id}", tag = "buildings",
    params(("building" = String, Path), ("id" = i64, Path)),
    responses((status = 200, description = "one cloud, as listed"), (status = 404, description = "no such building or cloud")))]
pub async fn get(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((building, id)): Path<(String, i64)>,
) -> ApiResult<Json<Value>> {
    caller.require_operator()?;
    let row = lookup::building(&app.store, &building).await?;
    let georef: Option<floorplan::GeoReference> = row.georef.as_deref().and_then(|g| serde_json::from_str(g).ok());
    let cloud = existing(&app, &building, id).await?;
    Ok(Json(cloud_json(&cloud, georef.as_ref())))
}

async fn existing(app: &AppState, building: &str, id: i64) -> ApiResult<PointCloudRow> {
    app.store
        .pointcloud(building, id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("building `{building}` has no point cloud {id}")))
}

#[utoipa::path(post, path = "/api/v1/buildings/{building}/pointclouds", tag = "buildings",
    params(("building" = String, Path), ("format" = String, Query, description = "las|laz|ply|e57|xyz"),
        ("units" = Option<String>, Query), ("up" = Option<String>, Query), ("source" = Option<String>, Query),
        ("georef" = Option<String>, Query, description = "lat,lon,height,rotation_deg of the cloud's frame"),
        ("transform" = Option<String>, Query, description = "12 numbers: the rows of [R | t], file -> cloud frame"),
        ("name" = Option<String>, Query), ("first_level" = Option<i32>, Query)),
    request_body(content = Vec<u8>, description = "the point cloud, streamed", content_type = "application/octet-stream"),
    responses((status = 202, description = "`{\"id\",\"job\",\"bytes\",\"reconstruct\"}`: the job reads it whole and merges it"),
        (status = 400, description = "a bad query field or a file that is no point cloud"), (status = 413, description = "over limits.pointcloud_bytes")))]
pub async fn add(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(building): Path<String>,
    Query(q): Query<CloudQuery>,
    body: Body,
) -> ApiResult<(StatusCode, Json<Value>)> {
    let upload = match received(&app, &caller, &building, &q, body).await? {
        Received::BuildingMade(made) => return Ok(made),
        Received::ForKnown(upload) => *upload,
    };
    let is_default = app.store.pointclouds(&building).await?.is_empty();
    add_known(&app, upload, is_default).await
}

/// An operator's upload, received whole: for a building Lantern knows, or (an unknown id) one
/// made from the cloud at once.
enum Received {
    BuildingMade((StatusCode, Json<Value>)),
    ForKnown(Box<Upload>),
}

async fn received(
    app: &Arc<AppState>,
    caller: &Caller,
    building: &str,
    q: &CloudQuery,
    body: Body,
) -> ApiResult<Received> {
    caller.require_operator()?;
    let target = target(app, building).await?;
    let upload = receive(app, building, &target, q, body).await?;
    if !target.known {
        return create_building(app, building, q, upload)
            .await
            .map(Received::BuildingMade);
    }
    Ok(Received::ForKnown(Box::new(upload)))
}

/// A building without a plan is made from its first cloud: reconstruction, then prior.
pub async fn create_building(
    app: &Arc<AppState>,
    building: &str,
    q: &CloudQuery,
    upload: Upload,
) -> ApiResult<(StatusCode, Json<Value>)> {
    let bytes = upload.bytes;
    let job = app
        .jobs
        .create("pointcloud", "waiting to reconstruct the building from its point cloud")
        .await?;
    let name = q.name.clone().unwrap_or_else(|| building.to_string());
    let work = crate::pointcloud::create_building(app.clone(), name, upload, job);
    let start = "point cloud -> octree, reconstructed plan, prior";
    tokio::spawn(run_job(app.clone(), job, start, work));
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": null, "job": job, "bytes": bytes, "reconstruct": true})),
    ))
}

/// A cloud added to a known building: recorded as `checking`, then the job.
pub async fn add_known(app: &Arc<AppState>, upload: Upload, is_default: bool) -> ApiResult<(StatusCode, Json<Value>)> {
    let bytes = upload.bytes;
    let id = match app.store.insert_pointcloud(&upload.row(), is_default).await {
        Ok(id) => id,
        Err(e) => {
            let _ = tokio::fs::remove_file(&upload.path).await;
            return Err(e.into());
        }
    };
    let job = app
        .jobs
        .create("pointcloud", "waiting to read the point cloud and merge it")
        .await?;
    let work = crate::pointcloud::add(app.clone(), id, upload, job);
    tokio::spawn(run_job(app.clone(), job, "reading the point cloud, then merging", work));
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": id, "job": job, "bytes": bytes, "reconstruct": false})),
    ))
}

/// The single-cloud upload: it replaces the building's default cloud (the one it uploaded
/// before, else the oldest), or adds the cloud as the default when the building has none, or
/// makes a building without a plan from it.
#[utoipa::path(put, path = "/api/v1/buildings/{building}/pointcloud", tag = "buildings",
    params(("building" = String, Path), ("format" = String, Query, description = "las|laz|ply|e57|xyz"),
        ("units" = Option<String>, Query), ("up" = Option<String>, Query), ("source" = Option<String>, Query),
        ("georef" = Option<String>, Query), ("transform" = Option<String>, Query),
        ("name" = Option<String>, Query), ("first_level" = Option<i32>, Query)),
    request_body(content = Vec<u8>, description = "the point cloud, streamed", content_type = "application/octet-stream"),
    responses((status = 202, description = "`{\"id\",\"job\",\"bytes\",\"reconstruct\"}`: replaces the building's default cloud, or adds it as the default")))]
pub async fn upload_pointcloud(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(building): Path<String>,
    Query(q): Query<CloudQuery>,
    body: Body,
) -> ApiResult<(StatusCode, Json<Value>)> {
    let upload = match received(&app, &caller, &building, &q, body).await? {
        Received::BuildingMade(made) => return Ok(made),
        Received::ForKnown(upload) => *upload,
    };
    match app.store.default_pointcloud(&building).await {
        Ok(Some(old)) => replace_known(&app, old, upload).await,
        Ok(None) => add_known(&app, upload, true).await,
        Err(e) => {
            let _ = tokio::fs::remove_file(&upload.path).await;
            Err(e.into())
        }
    }
}

#[utoipa::path(put, path = "/api/v1/buildings/{building}/pointclouds/{id}", tag = "buildings",
    params(("building" = String, Path), ("id" = i64, Path), ("format" = String, Query, description = "las|laz|ply|e57|xyz"),
        ("units" = Option<String>, Query), ("up" = Option<String>, Query), ("source" = Option<String>, Query),
        ("georef" = Option<String>, Query), ("transform" = Option<String>, Query), ("first_level" = Option<i32>, Query)),
    request_body(content = Vec<u8>, description = "the new file, streamed", content_type = "application/octet-stream"),
    responses((status = 202, description = "`{\"id\",\"job\",\"bytes\"}`: the cloud keeps its old file until the new one is read whole"),
        (status = 404, description = "no such building or cloud")))]
pub async fn replace(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((building, id)): Path<(String, i64)>,
    Query(q): Query<CloudQuery>,
    body: Body,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_operator()?;
    let target = target(&app, &building).await?;
    if !target.known {
        return Err(ApiError::not_found(format!("building `{building}` does not exist")));
    }
    let old = existing(&app, &building, id).await?;
    let upload = receive(&app, &building, &target, &q, body).await?;
    replace_known(&app, old, upload).await
}

/// A new file for a cloud of a known building: the job reads it whole, then it takes the old
/// one's place.
pub async fn replace_known(
    app: &Arc<AppState>,
    old: PointCloudRow,
    upload: Upload,
) -> ApiResult<(StatusCode, Json<Value>)> {
    let bytes = upload.bytes;
    let job = app
        .jobs
        .create("pointcloud", "waiting to read the new point cloud")
        .await?;
    let work = crate::pointcloud::replace(app.clone(), old.id, old.path.clone().into(), upload, job);
    tokio::spawn(run_job(
        app.clone(),
        job,
        "reading the new point cloud, then merging",
        work,
    ));
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"id": old.id, "job": job, "bytes": bytes, "reconstruct": false})),
    ))
}

#[utoipa::path(delete, path = "/api/v1/buildings/{building}/pointclouds/{id}", tag = "buildings",
    params(("building" = String, Path), ("id" = i64, Path)),
    responses((status = 202, description = "`{\"id\",\"job\"}`: removed; the job builds the octree of the others"),
        (status = 404, description = "no such building or cloud")))]
pub async fn remove(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((building, id)): Path<(String, i64)>,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_operator()?;
    lookup::building(&app.store, &building).await?;
    let old = existing(&app, &building, id).await?;
    if !app.store.delete_pointcloud(&building, id).await? {
        return Err(ApiError::not_found(format!(
            "building `{building}` has no point cloud {id}"
        )));
    }
    let job = app
        .jobs
        .create("pointcloud", "waiting to merge the remaining point clouds")
        .await?;
    let change = Change::Removed {
        path: old.path.clone().into(),
    };
    let work = crate::pointcloud::rebuild(app.clone(), building.clone(), change, job, 0.0);
    tokio::spawn(run_job(app.clone(), job, "merging the remaining point clouds", work));
    Ok((StatusCode::ACCEPTED, Json(json!({"id": id, "job": job}))))
}
