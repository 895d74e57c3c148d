//! Reads of an incident: current positions, trails over a time range, the non-real-time path,
//! and the exports (GeoJSON, CSV, Cursor on Target). The export bodies are built by functions
//! that take the store, so `lantern export` produces the same bytes offline.

use std::collections::BTreeMap;
use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use floorplan::GeoReference;
use serde::Deserialize;
use serde_json::{Value, json};

use crate::auth::Caller;
use crate::cot;
use crate::error::{ApiError, ApiResult};
use crate::lookup;
use crate::position::ResponderState;
pub use crate::position::TrackPoint;
use crate::state::AppState;
use crate::store::Store;

fn by_responder(points: Vec<TrackPoint>) -> BTreeMap<String, Vec<TrackPoint>> {
    let mut out: BTreeMap<String, Vec<TrackPoint>> = BTreeMap::new();
    for p in points {
        out.entry(p.responder.clone()).or_default().push(p);
    }
    out
}

/// GeoJSON FeatureCollection: one LineString per responder. Coordinates are WGS-84
/// `[lon, lat, hae]` when the incident is geo-referenced, else building-frame metres (the
/// member `lantern_frame` says which).
pub fn geojson(incident: i64, points: Vec<TrackPoint>, georef: Option<&GeoReference>) -> Value {
    let coordinate = |p: &TrackPoint| match georef {
        Some(g) => {
            let (lat, lon, hae) = cot::to_wgs84(g, p.fix.x, p.fix.y, p.fix.z);
            json!([lon, lat, hae])
        }
        None => json!([p.fix.x, p.fix.y, p.fix.z]),
    };
    let features: Vec<Value> = by_responder(points)
        .into_iter()
        .map(|(responder, points)| {
            let last = points.last().cloned();
            json!({
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": points.iter().map(coordinate).collect::<Vec<_>>()},
                "properties": {
                    "incident": incident,
                    "responder": responder,
                    "seq": points.iter().map(|p| p.seq).collect::<Vec<_>>(),
                    "at": points.iter().map(|p| p.at).collect::<Vec<_>>(),
                    "level": points.iter().map(|p| p.fix.level).collect::<Vec<_>>(),
                    "radius95": points.iter().map(|p| p.fix.radius95).collect::<Vec<_>>(),
                    "last": last,
                }
            })
        })
        .collect();
    json!({
        "type": "FeatureCollection",
        "lantern_frame": if georef.is_some() { "wgs84" } else { "building" },
        "features": features,
    })
}

/// CSV, one row per fused estimate, header first.
pub fn csv(points: &[TrackPoint]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "responder",
        "seq",
        "at_ms",
        "t",
        "x",
        "y",
        "z",
        "level",
        "heading",
        "radius95",
        "converged",
    ])?;
    for p in points {
        w.write_record([
            p.responder.clone(),
            p.seq.to_string(),
            p.at.to_string(),
            format!("{:.3}", p.fix.t),
            format!("{:.3}", p.fix.x),
            format!("{:.3}", p.fix.y),
            format!("{:.3}", p.fix.z),
            p.fix.level.to_string(),
            format!("{:.4}", p.fix.heading),
            format!("{:.3}", p.fix.radius95),
            u8::from(p.fix.converged).to_string(),
        ])?;
    }
    Ok(w.into_inner()?)
}

/// The last stored position of every responder as CoT events, one per line.
pub async fn cot_events(store: &Store, incident: i64, stale_s: f64) -> anyhow::Result<String> {
    let g = store.georef(incident).await?.ok_or_else(|| {
        anyhow::anyhow!("incident {incident} has no geo-reference (give `georef` to the incident or its building)")
    })?;
    let last = store.last_positions(incident).await?;
    let building = store.incident(incident).await?.and_then(|i| i.building);
    let levels = match building {
        Some(b) => store.building_levels(&b).await?,
        None => None,
    };
    let mut out = String::new();
    for p in &last {
        let fix = &p.point.fix;
        let report = cot::Report {
            incident,
            responder: &p.point.responder,
            callsign: &p.callsign,
            team: &p.team,
            floor: levels.as_ref().map(|l| l.elevation(fix.level)),
            fix,
            at: p.point.at,
        };
        out.push_str(&cot::event(&g, &report, stale_s));
        out.push('\n');
    }
    Ok(out)
}

#[utoipa::path(get, path = "/api/v1/incidents/{incident}/positions", tag = "reads", params(("incident" = i64, Path)),
    responses((status = 200, description = "[ResponderState]")))]
pub async fn positions(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
) -> ApiResult<Json<Vec<ResponderState>>> {
    caller.require_reader_of(incident)?;
    lookup::incident_exists(&app.store, incident).await?;
    Ok(Json(app.hubs.get(incident).states()))
}

#[derive(Deserialize)]
pub struct Range {
    /// Unix ms, inclusive.
    from: Option<i64>,
    to: Option<i64>,
}

#[utoipa::path(get, path = "/api/v1/incidents/{incident}/trails", tag = "reads",
    params(("incident" = i64, Path), ("from" = Option<i64>, Query, description = "unix ms"), ("to" = Option<i64>, Query, description = "unix ms")),
    responses((status = 200, description = "`{responders:[{id, points:[...]}]}`")))]
pub async fn trails(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
    Query(range): Query<Range>,
) -> ApiResult<Json<Value>> {
    caller.require_reader_of(incident)?;
    lookup::incident_exists(&app.store, incident).await?;
    let points = app.store.tracks(incident, range.from, range.to).await?;
    let responders: Vec<Value> = by_responder(points)
        .into_iter()
        .map(|(id, points)| json!({"id": id, "points": points}))
        .collect();
    Ok(Json(json!({"responders": responders})))
}

#[utoipa::path(get, path = "/api/v1/incidents/{incident}/responders/{responder}/path", tag = "reads",
    params(("incident" = i64, Path), ("responder" = String, Path)),
    responses((status = 200, description = "`{id, points:[{seq,t,x,y,z,level,heading}]}`: the best particle's whole history")))]
pub async fn path(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((incident, responder)): Path<(i64, String)>,
) -> ApiResult<Json<Value>> {
    caller.require_reader_of(incident)?;
    let meta = lookup::responder(&app.store, incident, &responder).await?;
    if !app.trackers.holds(incident) {
        let holder = app.store.lease_holder(incident).await?;
        return Err(ApiError::unavailable(format!(
            "incident {incident} is tracked by server `{}`: its path is there",
            holder.as_deref().unwrap_or("(none yet)")
        )));
    }
    let tracker = app
        .trackers
        .get(incident, &meta.id)
        .ok_or_else(|| ApiError::not_found(format!("responder `{responder}` has no messages yet")))?;
    let points = tracker.path().await.map_err(|e| ApiError::unavailable(e.to_string()))?;
    Ok(Json(json!({"id": responder, "points": points})))
}

#[utoipa::path(get, path = "/api/v1/incidents/{incident}/export.geojson", tag = "exports", params(("incident" = i64, Path)),
    responses((status = 200, description = "GeoJSON FeatureCollection of trails")))]
pub async fn export_geojson(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
) -> ApiResult<Response> {
    export(&app, &caller, incident, Export::Geojson).await
}

#[utoipa::path(get, path = "/api/v1/incidents/{incident}/export.csv", tag = "exports", params(("incident" = i64, Path)),
    responses((status = 200, description = "CSV, one row per fused estimate")))]
pub async fn export_csv(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
) -> ApiResult<Response> {
    export(&app, &caller, incident, Export::Csv).await
}

#[utoipa::path(get, path = "/api/v1/incidents/{incident}/cot", tag = "exports", params(("incident" = i64, Path)),
    responses((status = 200, description = "CoT events, one per line"), (status = 422, description = "incident not geo-referenced")))]
pub async fn export_cot(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
) -> ApiResult<Response> {
    export(&app, &caller, incident, Export::Cot).await
}

/// The formats of the export endpoints.
enum Export {
    Geojson,
    Csv,
    Cot,
}

/// One export of an incident the caller may read, with its content type.
async fn export(app: &AppState, caller: &Caller, incident: i64, format: Export) -> ApiResult<Response> {
    caller.require_reader_of(incident)?;
    lookup::incident_exists(&app.store, incident).await?;
    let (content_type, body) = match format {
        Export::Geojson => {
            let points = app.store.tracks(incident, None, None).await?;
            let g = app.store.georef(incident).await?;
            (
                "application/geo+json",
                geojson(incident, points, g.as_ref()).to_string().into_bytes(),
            )
        }
        Export::Csv => {
            let points = app.store.tracks(incident, None, None).await?;
            ("text/csv", csv(&points).map_err(|e| ApiError::internal(e.to_string()))?)
        }
        Export::Cot => {
            let stale = app.config.tak.as_ref().map_or(30.0, |t| t.stale_s);
            let body = cot_events(&app.store, incident, stale)
                .await
                .map_err(|e| ApiError::unprocessable(e.to_string()))?;
            ("application/xml", body.into_bytes())
        }
    };
    Ok(([(header::CONTENT_TYPE, content_type)], body).into_response())
}
