//! The state every handler shares: the configuration, the store and the service's live parts
//! (tokens, hubs, trackers, jobs, lanes). Only state: what is done with it is in the files of
//! the parts.

use metrics_exporter_prometheus::PrometheusHandle;

use crate::address_limits::AddressLimits;
use crate::auth::Tokens;
use crate::commit::Committer;
use crate::config::Config;
use crate::hub::Hubs;
use crate::lanes::Lanes;
use crate::store::Store;
use crate::store::buildings::PriorCache;
use crate::store::jobs::Jobs;
use crate::tracker::Trackers;
use crate::tracker::readiness::Replay;
use crate::tracker::writer::EstimateWriter;

pub struct AppState {
    pub config: Config,
    pub store: Store,
    /// This server's name in the incident leases (a shared database).
    pub server_id: String,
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
    pub lanes: Lanes,
    /// The trackers' way to the estimate writer.
    pub writer: EstimateWriter,
    /// The trackers' rebuild from the stored messages at start (`/readyz`).
    pub replay: Replay,
}

impl AppState {
    pub fn new(
        config: Config,
        store: Store,
        metrics: PrometheusHandle,
        writer: EstimateWriter,
    ) -> anyhow::Result<AppState> {
        let tokens = Tokens::new(&config.tokens, &config.limits)?;
        let server_id = config.cluster.server_id.clone().unwrap_or_else(default_server_id);
        Ok(AppState {
            hubs: Hubs::new(config.live.channel, config.live.trail),
            tokens,
            address_limits: AddressLimits::new(&config.limits),
            trackers: Trackers::new(config.trackers.workers, store.is_shared()),
            priors: PriorCache::default(),
            profiles: crate::config::builtin_filter_file()?,
            jobs: Jobs::new(store.clone(), server_id.clone(), config.cluster.lease_ms),
            metrics,
            tracker_start: tokio::sync::Mutex::new(()),
            lanes: Lanes::default(),
            writer,
            replay: Replay::default(),
            committer: Committer::start(store.clone()),
            server_id,
            store,
            config,
        })
    }
}

/// Host name, process id and a random suffix: unique among the servers on one database.
fn default_server_id() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "lantern".into());
    let suffix: u16 = rand::RngExt::random(&mut rand::rng());
    format!("{host}-{}-{suffix:04x}", std::process::id())
}
