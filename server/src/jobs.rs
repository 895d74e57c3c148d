//! Background jobs (prior builds, point-cloud processing): running one and recording its
//! outcome, and `GET /api/v1/jobs/{id}`. The jobs and their progress are `crate::store::jobs`.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, State};
use serde_json::Value;

use crate::auth::Caller;
use crate::error::{ApiError, ApiResult};
use crate::state::AppState;
use crate::store::jobs::JobView;

/// Runs `work` as job `id`, recording its outcome; `work` returns (message, result).
pub async fn run_job<F>(app: Arc<AppState>, id: i64, start_message: &str, work: F)
where
    F: std::future::Future<Output = Result<(String, Value), String>> + Send + 'static,
{
    if let Err(e) = app.jobs.running(id, start_message).await {
        tracing::error!(job = id, "marking running: {e}");
    }
    let outcome = work.await;
    let stored = match outcome {
        Ok((message, result)) => app.jobs.done(id, &message, result).await,
        Err(message) => {
            tracing::warn!(job = id, "job failed: {message}");
            app.jobs.failed(id, &message).await
        }
    };
    if let Err(e) = stored {
        tracing::error!(job = id, "recording the job's end: {e}");
    }
}

#[utoipa::path(get, path = "/api/v1/jobs/{job}", tag = "jobs", params(("job" = i64, Path)),
    responses((status = 200, body = JobView), (status = 404, description = "no such job")))]
pub async fn get_job(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(job): Path<i64>,
) -> ApiResult<Json<JobView>> {
    caller.require_reader()?;
    let view = app.jobs.get(job).await?;
    Ok(Json(view.ok_or_else(|| {
        ApiError::not_found(format!("job {job} does not exist"))
    })?))
}
