//! Incidents (a building, a geo-reference, a default entry pose) and their responders.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use footslam::StartPose;
use serde::Deserialize;
use serde_json::{Value, json};

use crate::auth::Caller;
use crate::error::{ApiError, ApiResult};
use crate::lookup;
use crate::state::AppState;
use crate::store::incidents::{IncidentRow, ResponderMeta};
use crate::store::is_unique_violation;

/// A start pose on the wire: building frame, metres and radians.
#[derive(Clone, Debug, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct WirePose {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    #[serde(default)]
    pub heading: f64,
    #[serde(default)]
    pub level: i32,
    #[serde(default)]
    pub sigma_xy: f64,
    #[serde(default)]
    pub sigma_heading: f64,
}

impl WirePose {
    fn check(&self, field: &str) -> ApiResult<StartPose> {
        for (name, v) in [("x", self.x), ("y", self.y), ("z", self.z), ("heading", self.heading)] {
            if !v.is_finite() {
                return Err(ApiError::bad_request(format!(
                    "`{field}.{name}` is not a finite number"
                )));
            }
        }
        Ok(StartPose {
            x: self.x,
            y: self.y,
            z: self.z,
            heading: self.heading,
            level: self.level,
            sigma_xy: self.sigma_xy.abs(),
            sigma_heading: self.sigma_heading.abs(),
        })
    }
}

#[derive(Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NewIncident {
    pub name: String,
    /// Building id (its prior is used by the trackers).
    pub building: Option<String>,
    /// Default start pose of responders that name neither `start` nor `entry`.
    pub start: WirePose,
    /// Geo-reference of the building frame, for CoT and GeoJSON; default: the building's.
    #[schema(value_type = Object)]
    pub georef: Option<floorplan::GeoReference>,
}

fn parse<T: serde::de::DeserializeOwned>(body: &str, what: &str) -> ApiResult<T> {
    serde_json::from_str(body).map_err(|e| ApiError::bad_request(format!("{what}: {e}")))
}

#[utoipa::path(post, path = "/api/v1/incidents", tag = "incidents", request_body = NewIncident,
    responses((status = 201, description = "`{\"id\"}`"), (status = 400, description = "invalid, naming the field")))]
pub async fn create(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    body: String,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_operator()?;
    let new: NewIncident = parse(&body, "incident")?;
    let start = new.start.check("start")?;
    if let Some(b) = &new.building {
        crate::buildings::load_plan(&app, b)
            .await
            .map_err(|_| ApiError::bad_request(format!("`building`: building `{b}` does not exist")))?;
    }
    let id = app
        .store
        .insert_incident(&new.name, new.building.as_deref(), &start, new.georef.as_ref())
        .await?;
    app.hubs.get(id);
    Ok((StatusCode::CREATED, Json(json!({"id": id}))))
}

fn incident_json(row: &IncidentRow) -> Value {
    let parse = |s: Option<&str>| s.and_then(|s| serde_json::from_str::<Value>(s).ok());
    json!({
        "id": row.id,
        "name": row.name,
        "building": row.building,
        "start": parse(Some(&row.start)),
        "georef": parse(row.georef.as_deref()),
        "created_at": row.created_at,
    })
}

#[utoipa::path(get, path = "/api/v1/incidents", tag = "incidents", responses((status = 200, description = "all incidents")))]
pub async fn list(State(app): State<Arc<AppState>>, caller: Caller) -> ApiResult<Json<Vec<Value>>> {
    caller.require_reader()?;
    let rows = app.store.incidents().await?;
    // A commander bound to one incident sees only that one.
    let visible = |r: &&IncidentRow| caller.require_reader_of(r.id).is_ok();
    Ok(Json(rows.iter().filter(visible).map(incident_json).collect()))
}

#[utoipa::path(get, path = "/api/v1/incidents/{incident}", tag = "incidents", params(("incident" = i64, Path)),
    responses((status = 200, description = "the incident"), (status = 404, description = "no such incident")))]
pub async fn get(State(app): State<Arc<AppState>>, caller: Caller, Path(id): Path<i64>) -> ApiResult<Json<Value>> {
    caller.require_reader_of(id)?;
    Ok(Json(incident_json(&lookup::incident(&app.store, id).await?)))
}

#[derive(Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NewResponder {
    pub id: String,
    pub callsign: String,
    #[serde(default)]
    pub team: String,
    /// `mtw` or `mti600`.
    #[serde(default = "default_grade")]
    pub grade: String,
    pub start: Option<WirePose>,
    /// A named point of the building plan (e.g. `S1`) to start from, at the incident's heading.
    pub entry: Option<String>,
}

fn default_grade() -> String {
    "mtw".into()
}

#[utoipa::path(post, path = "/api/v1/incidents/{incident}/responders", tag = "incidents", params(("incident" = i64, Path)),
    request_body = NewResponder, responses((status = 201, description = "`{\"id\"}`"), (status = 409, description = "responder exists")))]
pub async fn create_responder(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
    body: String,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_operator()?;
    let new: NewResponder = parse(&body, "responder")?;
    let id_ok = !new.id.is_empty()
        && new.id.len() <= 64
        && new.id.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if !id_ok {
        return Err(ApiError::bad_request(format!(
            "`id` = `{}`: use 1-64 of [A-Za-z0-9._-]",
            new.id
        )));
    }
    if !["mtw", "mti600"].contains(&new.grade.as_str()) {
        return Err(ApiError::bad_request(format!(
            "`grade` = `{}`: expected mtw or mti600",
            new.grade
        )));
    }
    let start = responder_start(&app, incident, &new).await?;
    let meta = ResponderMeta {
        incident,
        id: new.id,
        callsign: new.callsign,
        team: new.team,
        grade: new.grade,
        start,
    };
    match app.store.insert_responder(&meta).await {
        Err(e) if is_unique_violation(&e) => {
            return Err(ApiError::conflict(format!(
                "responder `{}` exists in incident {incident}",
                meta.id
            )));
        }
        other => other?,
    }
    app.hubs.get(incident).register(&meta);
    Ok((StatusCode::CREATED, Json(json!({"id": meta.id}))))
}

/// The start pose: given, or a named entry point of the plan, or the incident's default.
async fn responder_start(app: &AppState, incident: i64, new: &NewResponder) -> ApiResult<StartPose> {
    let row = lookup::incident(&app.store, incident).await?;
    let default: StartPose = serde_json::from_str(&row.start).map_err(|e| ApiError::internal(e.to_string()))?;
    match (&new.start, &new.entry) {
        (Some(_), Some(_)) => Err(ApiError::bad_request("give `start` or `entry`, not both".into())),
        (Some(pose), None) => pose.check("start"),
        (None, Some(entry)) => {
            let building = row
                .building
                .ok_or_else(|| ApiError::bad_request(format!("`entry` = `{entry}`: the incident has no building")))?;
            let plan = crate::buildings::load_plan(app, &building).await?;
            let (level, [x, y]) = plan.gtp(entry).ok_or_else(|| {
                ApiError::bad_request(format!("`entry` = `{entry}`: no such point in building `{building}`"))
            })?;
            let z = plan.level_z(level).unwrap_or(default.z);
            Ok(StartPose {
                x,
                y,
                z,
                level,
                ..default
            })
        }
        (None, None) => Ok(default),
    }
}

#[utoipa::path(get, path = "/api/v1/incidents/{incident}/responders", tag = "incidents", params(("incident" = i64, Path)),
    responses((status = 200, description = "the responders")))]
pub async fn list_responders(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
) -> ApiResult<Json<Vec<Value>>> {
    caller.require_reader_of(incident)?;
    lookup::incident_exists(&app.store, incident).await?;
    let all = app.store.responders(Some(incident)).await?;
    let out = all
        .into_iter()
        .map(|m| json!({"id": m.id, "callsign": m.callsign, "team": m.team, "grade": m.grade, "start": m.start}))
        .collect();
    Ok(Json(out))
}
