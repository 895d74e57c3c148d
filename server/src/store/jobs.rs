//! The `jobs` table and the progress of the running jobs: state changes are stored; progress in
//! between is kept in memory and merged into a job's view.
//!
//! Every job names its holder (the server running it) and an expiry on the database's clock,
//! renewed with the incident leases (`crate::cluster`). A job is never left `running` by a server
//! that stopped: SQLite's one server fails the ones it left at its next start; on a shared
//! PostgreSQL a server fails its own at a stop or a restart, and the others fail those whose holder
//! stopped renewing them (a kill -9, a cut from the database) once their expiry has passed. Only
//! the holder records a job's end, so a job failed that way stays failed.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use serde::Serialize;
use serde_json::Value;

use super::{Store, row_struct, with_db};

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

row_struct! {
    struct Row {
        kind: String,
        state: String,
        progress: f64,
        message: String,
        result: Option<String>,
    }
}

/// The stored jobs and the live progress of those running here; cheap to clone.
#[derive(Clone)]
pub struct Jobs {
    store: Store,
    /// This server's name, the holder of the jobs it runs.
    holder: String,
    /// How long a job stays this server's without a renewal, milliseconds (`cluster.lease_ms`).
    lease_ms: i64,
    progress: Arc<Mutex<HashMap<i64, f64>>>,
}

row_struct! {
    /// A job whose holder stopped renewing it.
    #[derive(Debug, PartialEq)]
    pub struct Abandoned {
        pub id: i64,
        pub holder: Option<String>,
    }
}

impl Jobs {
    pub fn new(store: Store, holder: String, lease_ms: u64) -> Jobs {
        Jobs {
            store,
            holder,
            lease_ms: i64::try_from(lease_ms).unwrap_or(i64::MAX / 2),
            progress: Arc::default(),
        }
    }

    /// At start: the jobs an earlier run of this server left unfinished, failed. On SQLite
    /// every queued or running job is this server's; on a shared database only those it holds
    /// (a server restarted under its configured `cluster.server_id`; the others are another
    /// server's until their expiry).
    pub async fn fail_interrupted(&self) -> sqlx::Result<u64> {
        self.fail_held("interrupted by a server restart").await
    }

    /// At a stop: this server's unfinished jobs failed, so that nobody waits for their expiry.
    pub async fn fail_stopped(&self) -> sqlx::Result<u64> {
        let reason = format!("interrupted: its server `{}` stopped", self.holder);
        self.fail_held(&reason).await
    }

    async fn fail_held(&self, reason: &str) -> sqlx::Result<u64> {
        let now = self.store.clock_ms().await?;
        let shared = self.store.is_shared();
        let sql = "UPDATE jobs SET state = 'failed', message = $1, updated_at = $2 \
                   WHERE state IN ('queued', 'running') AND (holder = $3 OR NOT $4)";
        let failed = with_db!(self.store, pool => {
            sqlx::query(sql).bind(reason).bind(now).bind(&self.holder).bind(shared).execute(pool).await?.rows_affected()
        });
        Ok(failed)
    }

    /// Extends the expiry of every unfinished job this server holds (with its lease round).
    pub async fn renew(&self) -> sqlx::Result<()> {
        let expires = self.store.clock_ms().await?.saturating_add(self.lease_ms);
        let sql = "UPDATE jobs SET expires_at = $1 WHERE holder = $2 AND state IN ('queued', 'running')";
        with_db!(self.store, pool => {
            sqlx::query(sql).bind(expires).bind(&self.holder).execute(pool).await?;
        });
        Ok(())
    }

    /// Fails every unfinished job of another server whose expiry has passed, naming its holder;
    /// returns them. Two servers may look at once: a job is failed by the first (the update
    /// checks the state again).
    pub async fn fail_abandoned(&self) -> sqlx::Result<Vec<Abandoned>> {
        let now = self.store.clock_ms().await?;
        let select = "SELECT id, holder FROM jobs WHERE state IN ('queued', 'running') AND COALESCE(expires_at, 0) < $1 \
                      AND (holder IS NULL OR holder <> $2) ORDER BY id";
        let update = "UPDATE jobs SET state = 'failed', message = $1, updated_at = $2 \
                      WHERE id = $3 AND state IN ('queued', 'running') AND COALESCE(expires_at, 0) < $2";
        with_db!(self.store, pool => {
            let candidates: Vec<Abandoned> = sqlx::query_as(select).bind(now).bind(&self.holder).fetch_all(pool).await?;
            let mut failed = Vec::with_capacity(candidates.len());
            for job in candidates {
                let reason = format!(
                    "interrupted: its server `{}` stopped (no renewal for {} ms); start the job again",
                    job.holder.as_deref().unwrap_or("unknown"),
                    self.lease_ms
                );
                let done = sqlx::query(update).bind(&reason).bind(now).bind(job.id).execute(pool).await?;
                if done.rows_affected() == 1 {
                    failed.push(job);
                }
            }
            Ok(failed)
        })
    }

    /// A new job, queued, held by this server.
    pub async fn create(&self, kind: &str, message: &str) -> sqlx::Result<i64> {
        let now = self.store.clock_ms().await?;
        let sql = "INSERT INTO jobs (kind, state, progress, message, created_at, updated_at, holder, expires_at) \
                   VALUES ($1, 'queued', 0, $2, $3, $3, $4, $5) RETURNING id";
        let expires = now.saturating_add(self.lease_ms);
        with_db!(self.store, pool => {
            sqlx::query_scalar(sql).bind(kind).bind(message).bind(now).bind(&self.holder).bind(expires).fetch_one(pool).await
        })
    }

    pub async fn running(&self, id: i64, message: &str) -> sqlx::Result<()> {
        self.set_progress(id, 0.0);
        let sql = "UPDATE jobs SET state = 'running', message = $1, updated_at = $2 \
                   WHERE id = $3 AND holder = $4 AND state IN ('queued', 'running')";
        let now = self.store.clock_ms().await?;
        with_db!(self.store, pool => {
            sqlx::query(sql).bind(message).bind(now).bind(id).bind(&self.holder).execute(pool).await?;
        });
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
        // Only while it is still this server's: a job failed by another server (this one had
        // stopped renewing it) keeps the reason it was given.
        let sql = "UPDATE jobs SET state = $1, progress = $2, message = $3, result = $4, updated_at = $5 \
                   WHERE id = $6 AND holder = $7 AND state IN ('queued', 'running')";
        let result = result.map(|r| r.to_string());
        let now = self.store.clock_ms().await?;
        let recorded = with_db!(self.store, pool => {
            sqlx::query(sql)
                .bind(state)
                .bind(progress)
                .bind(message)
                .bind(&result)
                .bind(now)
                .bind(id)
                .bind(&self.holder)
                .execute(pool)
                .await?
                .rows_affected()
        });
        self.progress.lock().expect("job progress lock").remove(&id);
        if recorded == 0 {
            tracing::warn!(
                job = id,
                state,
                "the job was failed by another server meanwhile: its end is not recorded"
            );
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn an_expired_job_is_failed_by_another_holder_and_its_end_is_not_recorded_after() {
        let dir = tempfile::tempdir().expect("temp dir");
        let store = Store::open(&dir.path().join("jobs.db")).await.expect("store");
        // A lease of 0 ms: the job is expired as soon as it is created.
        let dead = Jobs::new(store.clone(), "dead".into(), 0);
        let live = Jobs::new(store.clone(), "live".into(), 60_000);
        let cut = dead.create("prior", "waiting").await.expect("create");
        dead.running(cut, "building").await.expect("running");
        let kept = live.create("prior", "waiting").await.expect("create");
        tokio::time::sleep(std::time::Duration::from_millis(5)).await;

        let abandoned = live.fail_abandoned().await.expect("fail abandoned");
        assert_eq!(
            abandoned,
            vec![Abandoned {
                id: cut,
                holder: Some("dead".into())
            }]
        );
        let view = live.get(cut).await.expect("get").expect("job");
        assert_eq!(view.state, "failed");
        assert!(view.message.contains("`dead`"), "{}", view.message);
        // The old holder's late end does not overwrite the reason.
        dead.done(cut, "built", serde_json::json!({})).await.expect("done");
        assert_eq!(live.get(cut).await.expect("get").expect("job").state, "failed");
        // A job within its expiry is left alone, and renewing keeps it so.
        live.renew().await.expect("renew");
        assert!(dead.fail_abandoned().await.expect("fail abandoned").is_empty());
        assert_eq!(live.get(kept).await.expect("get").expect("job").state, "queued");
        // At a restart (one server on SQLite) every unfinished job is failed.
        assert_eq!(live.fail_interrupted().await.expect("interrupted"), 1);
        assert_eq!(live.get(kept).await.expect("get").expect("job").state, "failed");
        store.close().await;
    }
}
