//! Buildings: floor plans (Lantern GeoJSON), their priors (built as a background job, stored as
//! blobs in the prior crate's format), the single point-cloud upload (the several clouds of a
//! building are `crate::pointclouds`) and the octree's files.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::{Value, json};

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

pub(crate) fn valid_id(id: &str) -> ApiResult<()> {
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
