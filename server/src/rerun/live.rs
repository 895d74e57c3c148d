//! Streaming one responder's filter to a Rerun viewer, on an operator's request.
//!
//! `POST /api/v1/incidents/{incident}/responders/{responder}/rerun` connects (gRPC,
//! `connect_grpc_opts`) to the viewer address configured as `rerun_address` (the server never
//! connects to an address a client names) and hands the stream to the responder's tracker
//! thread, which from its next message on records what the running filter does: the same
//! entities as `lantern track --rerun` ([`super::filter`]). `DELETE` on the same path stops it.
//! The stream is best-effort: a failed log call ends it with a warning, the filter goes on.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde_json::{Value, json};

use super::stream::{Start, connect};
use crate::auth::Caller;
use crate::error::{ApiError, ApiResult};
use crate::lookup;
use crate::state::AppState;
use crate::tracker::Command;

#[utoipa::path(post, path = "/api/v1/incidents/{incident}/responders/{responder}/rerun", tag = "incidents",
    params(("incident" = i64, Path), ("responder" = String, Path)),
    responses((status = 202, description = "`{\"streaming\": true, \"address\"}`"),
        (status = 409, description = "no `rerun_address` configured")))]
pub async fn start(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((incident, responder)): Path<(i64, String)>,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_operator()?;
    let address = app.config.rerun_address.clone().ok_or_else(|| {
        ApiError::conflict("no Rerun viewer is configured: set `rerun_address` in the server config".into())
    })?;
    let meta = lookup::responder(&app.store, incident, &responder).await?;
    let stream = connect(&address, incident, &responder).map_err(|e| ApiError::unprocessable(e.to_string()))?;
    let tracker = crate::tracker::start::tracker(&app, &meta).await?;
    let start = Start {
        stream,
        start: meta.start.clone(),
    };
    tracker
        .send(Command::Rerun(Some(start)))
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    tracing::info!(incident, responder = %responder, %address, "streaming the filter to Rerun");
    Ok((
        StatusCode::ACCEPTED,
        Json(json!({"streaming": true, "address": address})),
    ))
}

#[utoipa::path(delete, path = "/api/v1/incidents/{incident}/responders/{responder}/rerun", tag = "incidents",
    params(("incident" = i64, Path), ("responder" = String, Path)),
    responses((status = 200, description = "`{\"streaming\": false}`")))]
pub async fn stop(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((incident, responder)): Path<(i64, String)>,
) -> ApiResult<Json<Value>> {
    caller.require_operator()?;
    lookup::responder(&app.store, incident, &responder).await?;
    if let Some(tracker) = app.trackers.get(incident, &responder) {
        tracker
            .send(Command::Rerun(None))
            .await
            .map_err(|e| ApiError::internal(e.to_string()))?;
    }
    Ok(Json(json!({"streaming": false})))
}
