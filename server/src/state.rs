//! The state every handler shares.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use metrics_exporter_prometheus::PrometheusHandle;
use tokio::sync::mpsc;

use crate::admit::Rules;
use crate::auth::Tokens;
use crate::commit::Committer;
use crate::config::Config;
use crate::error::{ApiError, ApiResult};
use crate::guard::AddressLimits;
use crate::jobs::Jobs;
use crate::live::Hubs;
use crate::registry::PriorCache;
use crate::replay::Replay;
use crate::tracker::{EstimateRow, Trackers};

/// What ingest knows of one responder between posts, under its lock.
#[derive(Default)]
pub struct Lane {
    /// `last` has been read from the store.
    pub loaded: bool,
    /// The last accepted message: the next one is checked against it.
    pub last: Option<footslam::NavShoeMessage>,
}

/// A per-responder async lock and its lane, by (incident, responder).
type IngestLanes = Mutex<HashMap<(i64, String), Arc<tokio::sync::Mutex<Lane>>>>;

pub struct AppState {
    pub config: Config,
    pub pool: sqlx::SqlitePool,
    /// Group commit of ingested messages.
    pub committer: Committer,
    pub tokens: Tokens,
    /// Rate limits per client address, before authentication.
    pub address_limits: AddressLimits,
    pub hubs: Hubs,
    pub trackers: Trackers,
    pub priors: PriorCache,
    /// The filter profiles per sensor grade and prior kind (the built-in config/filter.toml).
    pub profiles: footslam::FilterFile,
    pub jobs: Jobs,
    pub metrics: PrometheusHandle,
    /// Serialises tracker creation (two first messages must not start two filters).
    pub tracker_start: tokio::sync::Mutex<()>,
    /// One lock per responder held from admission to enqueue, so trackers see commit order.
    ingest_lanes: IngestLanes,
    /// Taken away at shutdown so the writer ends once the trackers are gone.
    writer: Mutex<Option<mpsc::Sender<EstimateRow>>>,
    /// The trackers' rebuild from the stored messages at start (`/readyz`).
    pub replay: Replay,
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
            address_limits: AddressLimits::new(&config.limits),
            trackers: Trackers::new(config.trackers.workers),
            priors: PriorCache::default(),
            profiles: crate::config::builtin_filter_file()?,
            jobs: Jobs::new(pool.clone()),
            metrics,
            tracker_start: tokio::sync::Mutex::new(()),
            ingest_lanes: Mutex::new(HashMap::new()),
            writer: Mutex::new(Some(writer)),
            replay: Replay::default(),
            committer: Committer::start(pool.clone()),
            pool,
            config,
        })
    }

    pub fn ingest_lane(&self, incident: i64, responder: &str) -> Arc<tokio::sync::Mutex<Lane>> {
        let mut lanes = self.ingest_lanes.lock().expect("ingest lanes");
        lanes.entry((incident, responder.to_string())).or_default().clone()
    }

    /// The bounds ingest admits messages by (`limits.*`, `trackers.catch_up`).
    pub fn admission_rules(&self) -> Rules {
        Rules {
            seq_jump: self.config.limits.seq_jump,
            catch_up: self.config.trackers.catch_up,
            extent_m: self.config.limits.message_extent_m,
        }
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
