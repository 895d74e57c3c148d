//! Health, readiness, Prometheus metrics, the OpenAPI document, and the layer that turns every
//! plain-text error (unknown route, bad path parameter, body too large) into a JSON error body.

use std::sync::{Arc, OnceLock};

use axum::Json;
use axum::body::Body;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use metrics_exporter_prometheus::{PrometheusBuilder, PrometheusHandle};
use serde_json::{Value, json};
use utoipa::OpenApi;

use crate::error::ApiError;
use crate::state::AppState;
use crate::tracker::readiness::Stage;

/// The process-wide metrics recorder (installed once, shared by every server in the process).
pub fn recorder() -> PrometheusHandle {
    static HANDLE: OnceLock<PrometheusHandle> = OnceLock::new();
    HANDLE
        .get_or_init(|| {
            PrometheusBuilder::new()
                .set_buckets(&[
                    0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.15, 0.25, 0.5, 1.0, 2.5, 10.0, 60.0, 600.0,
                ])
                .expect("static buckets")
                .install_recorder()
                .expect("first metrics recorder of the process")
        })
        .clone()
}

#[utoipa::path(get, path = "/api/v1/health", tag = "observability", responses((status = 200, description = "`{\"status\":\"ok\"}`")))]
pub async fn health() -> Json<Value> {
    Json(json!({"status": "ok", "version": env!("CARGO_PKG_VERSION")}))
}

/// Ready once every stored message is back in its tracker; until then 503 saying how far.
pub async fn ready(State(app): State<Arc<AppState>>) -> Response {
    let p = app.replay.progress();
    let counts = json!({"replayed": p.done, "stored": p.total, "seconds": p.seconds});
    if p.ready() {
        let mut body = json!({"status": "ready"});
        body.as_object_mut()
            .expect("object")
            .extend(counts.as_object().cloned().unwrap_or_default());
        return Json(body).into_response();
    }
    let message = match &p.stage {
        Stage::Failed(e) => format!("replaying the stored messages failed: {e}"),
        Stage::Queueing => format!(
            "replaying stored messages: {} of {} read so far back in their trackers",
            p.done, p.total
        ),
        Stage::Queued => format!(
            "replaying stored messages: {} of {} back in their trackers",
            p.done, p.total
        ),
    };
    let mut response = ApiError::unavailable(message).with_fields(counts).into_response();
    response
        .headers_mut()
        .insert(header::RETRY_AFTER, header::HeaderValue::from_static("1"));
    response
}

pub async fn metrics(State(app): State<Arc<AppState>>) -> Response {
    record_memory(&app);
    (
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        app.metrics.render(),
    )
        .into_response()
}

/// The process's resident memory, bytes (`/proc/self/statm`; `None` where there is none).
pub fn resident_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    #[cfg(unix)]
    // SAFETY: sysconf only reads a constant of the system.
    let page = u64::try_from(unsafe { libc::sysconf(libc::_SC_PAGESIZE) }).ok()?;
    #[cfg(not(unix))]
    let page = 4096;
    Some(pages * page)
}

/// Sets the memory gauges: `lantern_filter_bytes` (the filters' own count, as of each one's last
/// update) and `lantern_resident_bytes` (what the process holds); returns both. Called when
/// `/metrics` is read and once a minute.
pub fn record_memory(app: &AppState) -> (usize, Option<u64>) {
    let filters = app.trackers.filter_bytes();
    metrics::gauge!("lantern_filter_bytes").set(filters as f64);
    metrics::gauge!("lantern_filter_particles").set(app.trackers.filter_particles() as f64);
    let resident = resident_bytes();
    if let Some(r) = resident {
        metrics::gauge!("lantern_resident_bytes").set(r as f64);
    }
    (filters, resident)
}

/// Logs the memory gauges once a minute while filters run, until `stop` turns true.
pub async fn log_memory(app: Arc<AppState>, mut stop: tokio::sync::watch::Receiver<bool>) {
    let mut every = tokio::time::interval(std::time::Duration::from_secs(60));
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = every.tick() => {}
            _ = stop.changed() => return,
        }
        let (filters, resident) = record_memory(&app);
        if filters > 0 {
            let mb = |b: f64| (b / 1048576.0).round();
            tracing::info!(
                filter_mb = mb(filters as f64),
                resident_mb = resident.map(|r| mb(r as f64)),
                "memory: the filters' own count and the process's resident set"
            );
        }
    }
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "Lantern operations-centre API",
        description = "See docs/api.md. Bearer tokens; roles field, commander, operator, admin."
    ),
    paths(
        health,
        crate::buildings::create,
        crate::buildings::list,
        crate::buildings::get,
        crate::buildings::plan,
        crate::buildings::prior_hexagons,
        crate::pointclouds::upload_pointcloud,
        crate::buildings::pointcloud_file,
        crate::pointclouds::list,
        crate::pointclouds::get,
        crate::pointclouds::add,
        crate::pointclouds::replace,
        crate::pointclouds::remove,
        crate::jobs::get_job,
        crate::tokens::create,
        crate::tokens::list,
        crate::tokens::revoke,
        crate::incidents::create,
        crate::incidents::list,
        crate::incidents::get,
        crate::incidents::create_responder,
        crate::incidents::list_responders,
        crate::ingest::post_messages,
        crate::reads::positions,
        crate::reads::trails,
        crate::reads::path,
        crate::reads::export_geojson,
        crate::reads::export_csv,
        crate::reads::export_cot,
        crate::live::websocket,
    ),
    components(schemas(
        crate::ingest::IngestReply,
        crate::store::jobs::JobView,
        crate::incidents::NewIncident,
        crate::incidents::NewResponder,
        crate::incidents::WirePose
    ))
)]
pub struct ApiDoc;

pub async fn openapi() -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        ApiDoc::openapi().to_json().unwrap_or_default(),
    )
        .into_response()
}

/// Wraps non-JSON error responses (axum's rejections, unknown routes) in our error body.
pub async fn json_errors(response: Response) -> Response {
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.contains("json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    let (_, body) = response.into_parts();
    let text = axum::body::to_bytes(Body::new(body), 64 << 10)
        .await
        .unwrap_or_default();
    let text = String::from_utf8_lossy(&text).trim().to_string();
    let code = match status {
        StatusCode::NOT_FOUND => "not_found",
        StatusCode::PAYLOAD_TOO_LARGE => "too_large",
        StatusCode::METHOD_NOT_ALLOWED => "method_not_allowed",
        StatusCode::UNSUPPORTED_MEDIA_TYPE => "unsupported_media_type",
        s if s.is_server_error() => "internal",
        _ => "bad_request",
    };
    let reason = status.canonical_reason().unwrap_or("error");
    let message = match (status, text.is_empty()) {
        (StatusCode::PAYLOAD_TOO_LARGE, _) => format!("request body too large: {text}"),
        (_, true) => reason.to_string(),
        (_, false) => text,
    };
    ApiError::new(status, code, message).into_response()
}
