//! The Lantern operations-centre service: field units post NavShoe messages once a second, one
//! FootSLAM filter per responder fuses them, and every open viewer is pushed the fused positions.
//!
//! The flow of a message: handler ([`ingest`]) -> store ([`commit`] into [`store::messages`]) ->
//! tracker ([`tracker`]) -> hub ([`hub`]) -> socket ([`live`]). Nothing calls back up the chain.
//!
//! Layout, one file per concept:
//!
//! | concept | file |
//! |---|---|
//! | configuration (TOML, `LANTERN_*` overrides), roles of tokens | [`config`], [`role`] |
//! | the shared state of the handlers (state only) | [`state`] |
//! | **storage**: every SQL statement, SQLite or PostgreSQL | [`store`] (`store/mod.rs`: pools, migrations `migrations/{sqlite,postgres}`) |
//! | messages, estimates, incidents + responders, buildings + priors (cache) + assets, tokens, jobs (with live progress), incident events, leases | `store/`[`messages`](store::messages), [`estimates`](store::estimates), [`incidents`](store::incidents), [`buildings`](store::buildings), [`tokens`](store::tokens), [`jobs`](store::jobs), [`events`](store::events), [`leases`](store::leases) |
//! | a message's `seq` in a signed 64-bit column | [`seq`] |
//! | bearer tokens -> callers, per-token rate limits; the request extractor | [`auth`], [`caller`] |
//! | per-address rate limits, media types, security headers; CORS | [`address_limits`], [`guard`], [`cors`] |
//! | problem-details errors; "must exist" lookups (404) | [`error`], [`lookup`] |
//! | POST messages: parse, admit (why not fused), group commit | [`ingest`], [`admit`], [`commit`] |
//! | one lane (lock, last accepted message) per responder | [`lanes`] |
//! | trackers: the filter thread and its queue | [`tracker`] (`tracker/mod.rs`) |
//! | a tracker's start (profile, prior, levels, seed); rebuild from the store; `/readyz` progress; the estimate writer | `tracker/`[`start`](tracker::start), [`replay`](tracker::replay), [`readiness`](tracker::readiness), [`writer`](tracker::writer) |
//! | several servers on PostgreSQL: leases, take-over, feed, following | [`cluster`] |
//! | where a responder is: `Fix`, `TrackPoint`, `ResponderState` | [`position`] |
//! | per-incident live state and broadcast; the websocket | [`hub`], [`live`] |
//! | positions, trails, paths, GeoJSON/CSV/CoT exports | [`reads`] |
//! | Cursor on Target; the TAK push; alarms to acknowledge | [`cot`], [`tak`], [`alarms`] |
//! | operator resources: incidents, buildings (plans), point clouds, the prior job, jobs | [`incidents`], [`buildings`], [`plan_limits`], [`prior_job`], [`jobs`] |
//! | a building's clouds: the API, the merge job, each cloud's frame (through WGS84) | [`pointclouds`], [`pointcloud`], [`cloud_frame`] |
//! | the admin's stored tokens | [`tokens`] |
//! | health, readiness, metrics, OpenAPI | [`observe`] |
//! | HTTPS in the server (certificates reloaded) | [`tls`] |
//! | Rerun recordings (cargo feature `rerun`) | `rerun/` |
//!
//! No file imports one that imports it back (`scripts/import_cycles.py server/src`).
//!
//! [`serve`] is the one entry point: it runs until its shutdown future resolves, then stops
//! taking requests, lets the trackers fuse what is queued, flushes the estimates and closes the
//! database.

pub mod address_limits;
pub mod admit;
pub mod alarms;
pub mod auth;
pub mod buildings;
pub mod caller;
pub mod cloud_frame;
pub mod cluster;
pub mod commit;
pub mod config;
pub mod cors;
pub mod cot;
pub mod error;
pub mod guard;
pub mod hub;
pub mod incidents;
pub mod ingest;
pub mod jobs;
pub mod lanes;
pub mod live;
pub mod lookup;
pub mod observe;
pub mod plan_limits;
pub mod pointcloud;
pub mod pointclouds;
pub mod position;
pub mod prior_job;
pub mod reads;
#[cfg(feature = "rerun")]
pub mod rerun;
pub mod role;
pub mod seq;
pub mod state;
pub mod store;
pub mod tak;
pub mod tls;
pub mod tokens;
pub mod tracker;

use std::future::Future;
use std::sync::Arc;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::routing::{delete, get, post, put};
use tokio::net::TcpListener;
use tokio::sync::{mpsc, watch};
use tower_http::services::ServeDir;
use tower_http::trace::TraceLayer;

pub use config::Config;
use state::AppState;

/// All routes of the API and the static viewer.
pub fn router(app: Arc<AppState>) -> Router {
    let api = Router::new()
        .route("/api/v1/health", get(observe::health))
        .route("/healthz", get(observe::health))
        .route("/readyz", get(observe::ready))
        .route("/metrics", get(observe::metrics))
        .route("/api/v1/openapi.json", get(observe::openapi))
        .route("/api/v1/buildings", post(buildings::create).get(buildings::list))
        .route("/api/v1/buildings/{building}", get(buildings::get))
        .route("/api/v1/buildings/{building}/plan", get(buildings::plan))
        .route(
            "/api/v1/buildings/{building}/prior/hexagons",
            get(buildings::prior_hexagons),
        )
        .route(
            "/api/v1/buildings/{building}/pointcloud",
            put(pointclouds::upload_pointcloud),
        )
        .route(
            "/api/v1/buildings/{building}/pointcloud/{file}",
            get(buildings::pointcloud_file),
        )
        .route(
            "/api/v1/buildings/{building}/pointclouds",
            get(pointclouds::list).post(pointclouds::add),
        )
        .route(
            "/api/v1/buildings/{building}/pointclouds/{id}",
            get(pointclouds::get)
                .put(pointclouds::replace)
                .delete(pointclouds::remove),
        )
        .route("/api/v1/jobs/{job}", get(jobs::get_job))
        .route("/api/v1/tokens", post(tokens::create).get(tokens::list))
        .route("/api/v1/tokens/{id}", delete(tokens::revoke))
        .route("/api/v1/incidents", post(incidents::create).get(incidents::list))
        .route("/api/v1/incidents/{incident}", get(incidents::get))
        .route(
            "/api/v1/incidents/{incident}/responders",
            post(incidents::create_responder).get(incidents::list_responders),
        )
        .route(
            "/api/v1/incidents/{incident}/responders/{responder}/messages",
            post(ingest::post_messages),
        )
        .route(
            "/api/v1/incidents/{incident}/responders/{responder}/path",
            get(reads::path),
        )
        .route("/api/v1/incidents/{incident}/positions", get(reads::positions))
        .route("/api/v1/incidents/{incident}/trails", get(reads::trails))
        .route(
            "/api/v1/incidents/{incident}/export.geojson",
            get(reads::export_geojson),
        )
        .route("/api/v1/incidents/{incident}/export.csv", get(reads::export_csv))
        .route("/api/v1/incidents/{incident}/cot", get(reads::export_cot))
        .route("/api/v1/incidents/{incident}/live", get(live::websocket))
        .route(
            "/api/v1/incidents/{incident}/events",
            post(alarms::raise).get(alarms::list),
        )
        .route("/api/v1/incidents/{incident}/events.cot", get(alarms::list_cot))
        .route(
            "/api/v1/incidents/{incident}/events/{event}/acknowledge",
            post(alarms::acknowledge),
        );
    #[cfg(feature = "rerun")]
    let api = api.route(
        "/api/v1/incidents/{incident}/responders/{responder}/rerun",
        post(rerun::live::start).delete(rerun::live::stop),
    );
    let cors = cors::layer(&app.config.cors_origins).unwrap_or_else(|e| {
        // `Config::check` refuses bad origins at start; a router built without it gets no CORS.
        tracing::error!("CORS off: {e}");
        None
    });
    let router = api
        .fallback_service(ServeDir::new(&app.config.web_dir))
        .layer(axum::middleware::from_fn(guard::require_json))
        .layer(axum::middleware::map_response(observe::json_errors))
        .layer(DefaultBodyLimit::max(app.config.limits.body_bytes))
        .layer(axum::middleware::from_fn_with_state(
            app.clone(),
            guard::limit_addresses,
        ))
        .layer(axum::middleware::from_fn(guard::security_headers))
        .layer(TraceLayer::new_for_http());
    let router = match cors {
        Some(cors) => router.layer(cors),
        None => router,
    };
    router.with_state(app)
}

/// Runs the service on `listener` until `shutdown` resolves, then drains and returns.
pub async fn serve(
    config: Config,
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    limit_malloc_arenas();
    let store = store::Store::open(&config.database).await?;
    // The estimate writer, fed by every tracker; bounded, so a slow disk slows the trackers.
    let (writer_tx, writer_rx) = mpsc::channel(8192);
    let writer = tokio::spawn(tracker::writer::write_estimates(store.clone(), writer_rx));
    let app = Arc::new(AppState::new(
        config.clone(),
        store.clone(),
        observe::recorder(),
        tracker::writer::EstimateWriter::new(writer_tx),
    )?);
    if store.is_shared() {
        tracing::info!(server = %app.server_id, "shared PostgreSQL database: incidents go by lease");
    }
    app.jobs.fail_interrupted().await?;
    if let Some(secret) = app.tokens.load(&store).await? {
        // Its only appearance in clear: the database keeps its digest. (Not `println!`: a closed
        // stdout must not stop the server.)
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "first admin token (shown once, stored hashed): {secret}");
        let _ = out.flush();
        tracing::warn!("no admin token was configured: generated `first-admin`, printed on stdout once");
    }

    // Trackers rebuilt from the stored messages while the server already answers (`/readyz`
    // says how far); new posts wait until the stored ones are queued.
    let replaying = {
        let app = app.clone();
        tokio::spawn(async move {
            match tracker::replay::replay_all(&app).await {
                Ok(replayed) => {
                    app.replay.set(tracker::readiness::Stage::Queued);
                    tracing::info!(replayed, "stored messages queued to the trackers");
                }
                Err(e) => {
                    tracing::error!("replaying the stored messages: {e:#}");
                    app.replay.set(tracker::readiness::Stage::Failed(format!("{e:#}")));
                }
            }
        })
    };

    let (stop_tx, stop_rx) = watch::channel(false);
    let memory_log = tokio::spawn(observe::log_memory(app.clone(), stop_rx.clone()));
    // The no-motion alarm, raised whether or not a viewer is open.
    let no_motion = tokio::spawn(alarms::watch(app.clone(), stop_rx.clone()));
    // Several servers on one database: the incident leases, take-over and following.
    let cluster = store
        .is_shared()
        .then(|| tokio::spawn(cluster::run(app.clone(), stop_rx.clone())));
    let tak = config
        .tak
        .clone()
        .map(|t| tokio::spawn(tak::push(app.clone(), t, stop_rx.clone())));

    let router = router(app.clone());
    match &config.tls {
        Some(tls) => {
            let certs = tls::Certificates::load(tls)?;
            let listener = tls::TlsListener::new(listener, certs.server_config()?)?;
            let watching = tokio::spawn(tls::watch_files(certs, stop_rx.clone()));
            let service = router.into_make_service_with_connect_info::<live::Peer>();
            axum::serve(listener, service).with_graceful_shutdown(shutdown).await?;
            watching.abort();
        }
        // Plain HTTP: only on a trusted network (docs/operations.md, "TLS").
        None => {
            let service = router.into_make_service_with_connect_info::<live::Peer>();
            axum::serve(listener, service).with_graceful_shutdown(shutdown).await?;
        }
    }

    // Shutdown: no more requests; stop pushing, drain the trackers, flush the estimates.
    tracing::info!("shutting down: draining trackers");
    replaying.abort();
    let _ = replaying.await;
    let _ = stop_tx.send(true);
    if let Some(t) = tak {
        let _ = t.await;
    }
    let _ = memory_log.await;
    let _ = no_motion.await;
    if let Some(c) = cluster {
        let _ = c.await;
    }
    let draining = app.clone();
    tokio::task::spawn_blocking(move || draining.trackers.drain()).await?;
    app.writer.close();
    let server_id = app.server_id.clone();
    let jobs = app.jobs.clone();
    drop(app);
    writer.await?;
    // The leases go once the estimates are stored: the other servers take over at once.
    if let Err(e) = store.release_leases(&server_id).await {
        tracing::warn!("releasing the incident leases: {e}");
    }
    if store.is_shared()
        && let Err(e) = jobs.fail_stopped().await
    {
        tracing::warn!("failing the jobs cut off by the stop: {e}");
    }
    store.close().await;
    tracing::info!("stopped");
    Ok(())
}

/// glibc gives threads that allocate at once their own heap ("arena"), up to eight per core, and
/// keeps each one's free memory: with ten responders the server held 1,070 MB resident against
/// 831 MB with one heap per core (`docs/benchmarks.md`, "Server load"). Only
/// `trackers.workers` filters run at a time, so one heap per core is enough. It also raises its
/// mmap threshold each time a large block is freed, after which the filters' growing stores come
/// from the heaps and their old copies stay resident: the soak's server held 587 MB after ten
/// minutes with it, 382 MB with both thresholds fixed at 128 KiB (filters' own 336 MB;
/// `docs/benchmarks.md`, "Soak").
fn limit_malloc_arenas() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const LARGE: i32 = 128 * 1024;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let arenas = i32::try_from(cores).unwrap_or(i32::MAX);
        // SAFETY: mallopt only sets an allocator parameter; glibc takes it at any time.
        unsafe {
            let _ = libc::mallopt(libc::M_ARENA_MAX, arenas);
            let _ = libc::mallopt(libc::M_MMAP_THRESHOLD, LARGE);
            let _ = libc::mallopt(libc::M_TRIM_THRESHOLD, LARGE);
        }
    }
}

/// Resolves on Ctrl-C or SIGTERM.
pub async fn stop_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}

/// Logs to stderr, as text or JSON lines; `RUST_LOG` filters (default `info`).
pub fn init_logging(json: bool) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info,sqlx=warn".into());
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = if json {
        builder.json().try_init()
    } else {
        builder.try_init()
    };
}

/// `lantern serve`: binds, prints the address, serves until Ctrl-C or SIGTERM.
pub fn run(config: Config) -> anyhow::Result<()> {
    init_logging(config.json_logs);
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    runtime.block_on(async move {
        let listener = TcpListener::bind(config.listen).await?;
        let addr = listener.local_addr()?;
        // Tests and scripts read this line to find the port.
        let scheme = if config.tls.is_some() { "https" } else { "http" };
        println!("lantern listening on {scheme}://{addr}");
        serve(config, listener, stop_signal()).await
    })
}
