//! The `jobs` table and the progress of the running jobs: state changes are stored; progress in
//! between is kept in memory and merged into a job's view. A job that was running when the
//! server stopped is marked failed at the next start.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use serde::Serialize;
use serde_json::Value;

use super::{Store, now_ms, with_db};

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

#[derive(sqlx::FromRow)]
struct Row {
    kind: String,
    state: String,
    progress: f64,
    message: String,
    result: Option<String>,
}

/// The stored jobs and the live progress of those running here; cheap to clone.
#[derive(Clone)]
pub struct Jobs {
    store: Store,
    progress: Arc<Mutex<HashMap<i64, f64>>>,
}

impl Jobs {
    pub fn new(store: Store) -> Jobs {
        Jobs {
            store,
            progress: Arc::default(),
        }
    }

    /// Jobs cut off by a stop are not silently "running" forever. Only for a database of one
    /// server: on a shared one another server may be running them.
    pub async fn fail_interrupted(&self) -> sqlx::Result<()> {
        let sql = "UPDATE jobs SET state = 'failed', message = 'interrupted by a server restart', updated_at = $1 \
                   WHERE state IN ('queued', 'running')";
        with_db!(self.store, pool => { sqlx::query(sql).bind(now_ms()).execute(pool).await?; });
        Ok(())
    }

    pub async fn create(&self, kind: &str, message: &str) -> sqlx::Result<i64> {
        let now = now_ms();
        let sql = "INSERT INTO jobs (kind, state, progress, message, created_at, updated_at) \
                   VALUES ($1, 'queued', 0, $2, $3, $4) RETURNING id";
        with_db!(self.store, pool => {
            sqlx::query_scalar(sql).bind(kind).bind(message).bind(now).bind(now).fetch_one(pool).await
        })
    }

    pub async fn running(&self, id: i64, message: &str) -> sqlx::Result<()> {
        self.set_progress(id, 0.0);
        let sql = "UPDATE jobs SET state = 'running', message = $1, updated_at = $2 WHERE id = $3";
        with_db!(self.store, pool => { sqlx::query(sql).bind(message).bind(now_ms()).bind(id).execute(pool).await?; });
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
        let sql = "UPDATE jobs SET state = $1, progress = $2, message = $3, result = $4, updated_at = $5 WHERE id = $6";
        let result = result.map(|r| r.to_string());
        with_db!(self.store, pool => {
            sqlx::query(sql)
                .bind(state)
                .bind(progress)
                .bind(message)
                .bind(&result)
                .bind(now_ms())
                .bind(id)
                .execute(pool)
                .await?;
        });
        self.progress.lock().expect("job progress lock").remove(&id);
        Ok(())
    }

    /// A job's view, with the live progress of a running one; `None` if there is no such job.
    pub async fn get(&self, id: i64) -> sqlx::Result<Option<JobView>> {
        let sql = "SELECT kind, state, progress, message, result FROM jobs WHERE id = $1";
        let row: Option<Row> = with_db!(self.store, pool => sqlx::query_as(sql).bind(id).fetch_optional(pool).await?);
        let Some(row) = row else { return Ok(None) };
        let live = self.progress.lock().expect("job progress lock").get(&id).copied();
        Ok(Some(JobView {
            id,
            kind: row.kind,
            progress: live.filter(|_| row.state == "running").unwrap_or(row.progress),
            state: row.state,
            message: row.message,
            result: row.result.and_then(|r| serde_json::from_str(&r).ok()),
        }))
    }
}
