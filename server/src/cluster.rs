//! Several servers on one PostgreSQL: each incident is tracked by the one server that holds its
//! lease (`store::leases`), and every server answers reads and the live stream of any incident.
//!
//! One loop per server, every `cluster.poll_ms`:
//! - every `cluster.renew_ms` it takes or renews the lease of every incident it can (a free or
//!   expired lease is taken by whoever asks first). An incident newly held is taken over: its
//!   trackers are rebuilt from the stored messages. An incident whose lease went to another
//!   server (this one could not renew in time) is let go: its trackers stop.
//! - for each incident it holds, it hands the trackers the messages stored since the last
//!   look (a post to another server is stored there, never lost, and fused here).
//! - for each incident it does not hold, it publishes the stored estimates newer than its hub's
//!   to the hub, so the live stream and positions follow the holder's trackers.
//!
//! The same round renews the expiry of the background jobs this server runs and fails, naming
//! their holder, the jobs of a server that stopped renewing them (`store::jobs`).
//!
//! At shutdown the server gives up its leases and fails its unfinished jobs (`crate::serve`), so
//! the others take over at once instead of after `cluster.lease_ms`.

use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::watch;

use crate::hub::IncidentHub;
use crate::state::AppState;
use crate::tracker::replay::{Handing, feed};

/// Runs until `stop` turns true (`crate::serve` releases the leases once the trackers are
/// drained).
pub async fn run(app: Arc<AppState>, mut stop: watch::Receiver<bool>) {
    let cluster = app.config.cluster.clone();
    let mut tick = tokio::time::interval(Duration::from_millis(cluster.poll_ms.max(10)));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let renew = Duration::from_millis(cluster.renew_ms);
    let mut renewed: Option<Instant> = None;
    let mut last_round: Option<Instant> = None;
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = stop.changed() => break,
        }
        if last_round.is_none_or(|t| t.elapsed() >= renew) {
            last_round = Some(Instant::now());
            match leases(&app).await {
                Ok(()) => renewed = Some(Instant::now()),
                Err(e) => tracing::warn!("renewing the incident leases: {e:#}"),
            }
            // Not renewed for a whole lease: another server may hold them by now.
            let lapsed = renewed.is_none_or(|t| t.elapsed() >= Duration::from_millis(cluster.lease_ms));
            if lapsed {
                for incident in app.trackers.held() {
                    let_go(&app, incident).await;
                }
            }
        }
        for incident in app.trackers.held() {
            if let Err(e) = feed_incident(&app, incident, Handing::Fuse).await {
                tracing::warn!(incident, "reading the stored messages: {e:#}");
            }
        }
        for hub in app.hubs.all() {
            if !app.trackers.holds(hub.incident)
                && let Err(e) = follow(&app, &hub).await
            {
                tracing::warn!(incident = hub.incident, "following the stored estimates: {e:#}");
            }
        }
    }
}

/// One round of leases: take what is free, renew what is held, let go of what was lost; the
/// same for the background jobs (renew this server's, fail those whose holder is gone).
async fn leases(app: &Arc<AppState>) -> anyhow::Result<()> {
    app.jobs.renew().await?;
    for job in app.jobs.fail_abandoned().await? {
        tracing::warn!(
            job = job.id,
            holder = job.holder.as_deref().unwrap_or("unknown"),
            "a job's server stopped renewing it: marked failed"
        );
        metrics::counter!("lantern_jobs_abandoned_total").increment(1);
    }
    let lease_ms = i64::try_from(app.config.cluster.lease_ms).unwrap_or(i64::MAX);
    for incident in app.store.incident_ids().await? {
        let holds = app.store.hold_lease(incident, &app.server_id, lease_ms).await?;
        match (holds, app.trackers.holds(incident)) {
            (true, false) => take_over(app, incident).await?,
            (false, true) => {
                tracing::warn!(
                    incident,
                    "the incident's lease went to another server: tracking stopped"
                );
                let_go(app, incident).await;
            }
            _ => {}
        }
    }
    Ok(())
}

/// Tracks an incident from now on: its trackers rebuilt from the stored messages.
async fn take_over(app: &Arc<AppState>, incident: i64) -> anyhow::Result<()> {
    let started = Instant::now();
    app.trackers.take(incident);
    let replayed = feed_incident(app, incident, Handing::Replay).await?;
    tracing::info!(
        incident,
        server = %app.server_id,
        replayed,
        seconds = started.elapsed().as_secs_f64(),
        "incident taken: trackers rebuilt from the stored messages"
    );
    metrics::counter!("lantern_incidents_taken_total").increment(1);
    Ok(())
}

/// Stops tracking an incident; a later take-over starts again from the first stored message.
async fn let_go(app: &Arc<AppState>, incident: i64) {
    app.trackers.release(incident);
    for lane in app.lanes.of_incident(incident) {
        lane.lock().await.handed = None;
    }
}

/// Hands every responder's tracker of a held incident what was stored since; registers the
/// responders registered through other servers. Returns the messages handed.
async fn feed_incident(app: &Arc<AppState>, incident: i64, handing: Handing) -> anyhow::Result<usize> {
    let hub = app.hubs.get(incident);
    let mut handed = 0;
    for meta in app.store.responders(Some(incident)).await? {
        hub.register(&meta);
        let lane = app.lanes.get(incident, &meta.id);
        let mut lane = lane.lock().await;
        handed += feed(app, &meta, &mut lane, handing).await?;
    }
    Ok(handed)
}

/// Publishes the estimates the holder stored since the hub's last ones.
async fn follow(app: &AppState, hub: &IncidentHub) -> anyhow::Result<()> {
    let trail = i64::try_from(app.config.live.trail).unwrap_or(i64::MAX).max(1);
    for meta in app.store.responders(Some(hub.incident)).await? {
        hub.register(&meta);
        let after = hub.seq_of(&meta.id);
        let limit = if after.is_some() { 10_000 } else { trail };
        for p in app.store.estimates_after(hub.incident, &meta.id, after, limit).await? {
            hub.publish_fix(&meta.id, p.seq, p.fix, p.at);
        }
    }
    Ok(())
}
