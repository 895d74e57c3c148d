//! Background jobs (prior builds, point-cloud processing) and their progress.
//!
//! State changes are written to SQLite; progress in between is kept in memory and merged into
//! `GET /api/v1/jobs/{id}`. A job that was running when the server stopped is marked failed at
//! the next start.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use axum::Json;
use axum::extract::{Path, State};
use serde::Serialize;
use serde_json::Value;
use sqlx::Row;

use crate::auth::Caller;
use crate::db::now_ms;
use crate::error::{ApiError, ApiResult};
use crate::state::AppState;

#[derive(Clone, Debug, Serialize, PartialEq, utoipa::ToSchema)]
pub struct JobView {
    pub id: i64,
    pub kind: String,
    /// queued | running | done | failed
    pub state: String,
    /// 0..1
    pub progress: f64,
    pub message: String,
    #[schema(value_type = Object)]
    pub result: Option<Value>,
}

pub struct Jobs {
    pool: sqlx::SqlitePool,
    progress: Mutex<HashMap<i64, f64>>,
}

impl Jobs {
    pub fn new(pool: sqlx::SqlitePool) -> Jobs {
        Jobs {
            pool,
            progress: Mutex::new(HashMap::new()),
        }
    }

    /// Jobs cut off by a stop are not silently "running" forever.
    pub async fn fail_interrupted(&self) -> sqlx::Result<()> {
        sqlx::query("UPDATE jobs SET state = 'failed', message = 'interrupted by a server restart', updated_at = ? WHERE state IN ('queued', 'running')")
            .bind(now_ms())
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    pub async fn create(&self, kind: &str, message: &str) -> sqlx::Result<i64> {
        let now = now_ms();
        let row = sqlx::query("INSERT INTO jobs (kind, state, progress, message, created_at, updated_at) VALUES (?, 'queued', 0, ?, ?, ?) RETURNING id")
            .bind(kind)
            .bind(message)
            .bind(now)
            .bind(now)
            .fetch_one(&self.pool)
            .await?;
        Ok(row.get(0))
    }

    pub async fn running(&self, id: i64, message: &str) -> sqlx::Result<()> {
        self.set_progress(id, 0.0);
        sqlx::query("UPDATE jobs SET state = 'running', message = ?, updated_at = ? WHERE id = ?")
            .bind(message)
            .bind(now_ms())
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Progress from a pipeline callback (any thread); not written to the database.
    pub fn set_progress(&self, id: i64, fraction: f64) {
        self.progress
            .lock()
            .expect("job progress lock")
            .insert(id, fraction.clamp(0.0, 1.0));
    }

    pub async fn done(&self, id: i64, message: &str, result: Value) -> sqlx::Result<()> {
        self.finish(id, "done", 1.0, message, Some(result)).await
    }

    pub async fn failed(&self, id: i64, message: &str) -> sqlx::Result<()> {
        let progress = self
            .progress
            .lock()
            .expect("job progress lock")
            .get(&id)
            .copied()
            .unwrap_or(0.0);
        self.finish(id, "failed", progress, message, None).await
    }

    async fn finish(
        &self,
        id: i64,
        state: &str,
        progress: f64,
        message: &str,
        result: Option<Value>,
    ) -> sqlx::Result<()> {
        sqlx::query("UPDATE jobs SET state = ?, progress = ?, message = ?, result = ?, updated_at = ? WHERE id = ?")
            .bind(state)
            .bind(progress)
            .bind(message)
            .bind(result.map(|r| r.to_string()))
            .bind(now_ms())
            .bind(id)
            .execute(&self.pool)
            .await?;
        self.progress.lock().expect("job progress lock").remove(&id);
        Ok(())
    }

    pub async fn get(&self, id: i64) -> ApiResult<JobView> {
        let row = sqlx::query("SELECT * FROM jobs WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?;
        let row = row.ok_or_else(|| ApiError::not_found(format!("job {id} does not exist")))?;
        let state: String = row.get("state");
        let live = self.progress.lock().expect("job progress lock").get(&id).copied();
        let result: Option<String> = row.get("result");
        Ok(JobView {
            id,
            kind: row.get("kind"),
            progress: live.filter(|_| state == "running").unwrap_or(row.get("progress")),
            state,
            message: row.get("message"),
            result: result.and_then(|r| serde_json::from_str(&r).ok()),
        })
    }
}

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
    Ok(Json(app.jobs.get(job).await?))
}
