//! The state every handler shares.

use std::collections::HashMap;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use metrics_exporter_prometheus::PrometheusHandle;
use tokio::sync::mpsc;

use crate::auth::Tokens;
use crate::commit::Committer;
use crate::config::Config;
use crate::error::{ApiError, ApiResult};
use crate::jobs::Jobs;
use crate::live::Hubs;
use crate::registry::PriorCache;
use crate::tracker::{EstimateRow, Trackers};

/// A per-responder async lock, by (incident, responder).
type IngestLocks = Mutex<HashMap<(i64, String), Arc<tokio::sync::Mutex<()>>>>;

pub struct AppState {
    pub config: Config,
    pub pool: sqlx::SqlitePool,
    /// Group commit of ingested messages.
    pub committer: Committer,
    pub tokens: Tokens,
    pub hubs: Hubs,
    pub trackers: Trackers,
    pub priors: PriorCache,
    /// The filter profiles per sensor grade and prior kind (the built-in config/filter.toml).
    pub profiles: footslam::FilterFile,
    pub jobs: Jobs,
    pub metrics: PrometheusHandle,
    /// Serialises tracker creation (two first messages must not start two filters).
    pub tracker_start: tokio::sync::Mutex<()>,
    /// One lock per responder held from commit to enqueue, so trackers see commit order.
    ingest_locks: IngestLocks,
    /// Taken away at shutdown so the writer ends once the trackers are gone.
    writer: Mutex<Option<mpsc::Sender<EstimateRow>>>,
    /// Set once stored messages have been handed to the trackers.
    pub ready: AtomicBool,
}

impl AppState {
    pub fn new(
        config: Config,
        pool: sqlx::SqlitePool,
        metrics: PrometheusHandle,
        writer: mpsc::Sender<EstimateRow>,
    ) -> anyhow::Result<AppState> {
        let tokens = Tokens::new(&config.tokens, &config.limits)?;
        Ok(AppState {
            hubs: Hubs::new(config.live.channel, config.live.trail),
            tokens,
            trackers: Trackers::new(config.trackers.workers),
            priors: PriorCache::default(),
            profiles: crate::config::builtin_filter_file()?,
            jobs: Jobs::new(pool.clone()),
            metrics,
            tracker_start: tokio::sync::Mutex::new(()),
            ingest_locks: Mutex::new(HashMap::new()),
            writer: Mutex::new(Some(writer)),
            ready: AtomicBool::new(false),
            committer: Committer::start(pool.clone()),
            pool,
            config,
        })
    }

    pub fn ingest_lock(&self, incident: i64, responder: &str) -> Arc<tokio::sync::Mutex<()>> {
        let mut locks = self.ingest_locks.lock().expect("ingest locks");
        locks.entry((incident, responder.to_string())).or_default().clone()
    }

    pub fn estimate_writer(&self) -> ApiResult<mpsc::Sender<EstimateRow>> {
        let writer = self.writer.lock().expect("writer lock");
        writer
            .clone()
            .ok_or_else(|| ApiError::unavailable("the server is shutting down".into()))
    }

    /// Drops the state's own writer handle (the trackers hold the others).
    pub fn close_writer(&self) {
        self.writer.lock().expect("writer lock").take();
    }
}
