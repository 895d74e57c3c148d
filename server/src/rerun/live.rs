//! Streaming one responder's filter to a Rerun viewer, on an operator's request.
//!
//! `POST /api/v1/incidents/{incident}/responders/{responder}/rerun` connects (gRPC,
//! `connect_grpc_opts`) to the viewer address configured as `rerun_address` (the server never
//! connects to an address a client names) and hands the stream to the responder's tracker
//! thread, which from its next message on records what the running filter does: the same
//! entities as `lantern track --rerun` ([`super::filter`]). `DELETE` on the same path stops it.
//! The stream is best-effort: a failed log call ends it with a warning, the filter goes on.

use std::sync::Arc;

use ::rerun::{RecordingStream, RecordingStreamBuilder};
use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use footslam::{Estimate, FootSlam, InputError, NavShoeMessage, StartPose};
use serde_json::{Value, json};

use super::filter::{FilterRecorder, RecorderOptions};
use crate::auth::Caller;
use crate::error::{ApiError, ApiResult};
use crate::registry;
use crate::state::AppState;
use crate::tracker::Command;

/// What the tracker thread is handed to start streaming.
pub struct Start {
    pub stream: RecordingStream,
    pub start: StartPose,
}

/// The tracker thread's side: the recorder while a stream is on.
#[derive(Default)]
pub struct Live {
    recorder: Option<FilterRecorder>,
    responder: String,
}

impl Live {
    pub fn new(responder: &str) -> Live {
        Live {
            recorder: None,
            responder: responder.to_string(),
        }
    }

    /// Starts (Some) or stops (None) streaming this tracker's filter.
    pub fn set(&mut self, start: Option<Start>, slam: &FootSlam) {
        if let Some(old) = self.recorder.take() {
            let _ = old.stream().flush_blocking();
        }
        self.recorder = start.map(|s| {
            // Every message: a responder sends one a second, the viewer wants to see each.
            FilterRecorder::new(s.stream, &s.start, slam.config(), RecorderOptions::default())
        });
    }

    pub fn is_on(&self) -> bool {
        self.recorder.is_some()
    }

    /// After each update: what the filter did with `m`.
    pub fn record(&mut self, slam: &FootSlam, m: &NavShoeMessage, result: &Result<Estimate, InputError>) {
        let Some(recorder) = &mut self.recorder else { return };
        if let Err(e) = recorder.message(slam, m, result) {
            tracing::warn!(responder = %self.responder, "Rerun stream ended: {e}");
            self.recorder = None;
        }
    }
}

/// A stream to the configured viewer, named after the responder.
pub fn connect(address: &str, incident: i64, responder: &str) -> anyhow::Result<RecordingStream> {
    RecordingStreamBuilder::new(super::APP_ID)
        .recording_name(format!("incident {incident}, responder {responder}"))
        .connect_grpc_opts(address)
        .map_err(|e| anyhow::anyhow!("Rerun viewer address `{address}`: {e}"))
}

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
    let meta = registry::responder(&app, incident, &responder).await?;
    let stream = connect(&address, incident, &responder).map_err(|e| ApiError::unprocessable(e.to_string()))?;
    let tracker = registry::tracker(&app, &meta).await?;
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
    registry::responder(&app, incident, &responder).await?;
    if let Some(tracker) = app.trackers.get(incident, &responder) {
        tracker
            .send(Command::Rerun(None))
            .await
            .map_err(|e| ApiError::internal(e.to_string()))?;
    }
    Ok(Json(json!({"streaming": false})))
}
