//! Trackers rebuilt from the stored messages: every responder's at start, an incident's when
//! this server takes over its lease, and on a shared database the messages other servers
//! stored. Same seed and same order (the stored fused messages in seq order): same positions.

use std::sync::Arc;

use super::Command;
use super::start;
use crate::lanes::Lane;
use crate::state::AppState;
use crate::store::incidents::ResponderMeta;

/// Messages read and queued at a time.
const CHUNK: i64 = 1000;

/// How the handed messages count.
#[derive(Clone, Copy, PartialEq)]
pub enum Handing {
    /// A rebuild: each message counts towards readiness (`/readyz`).
    Replay,
    /// New messages, as a post's.
    Fuse,
}

/// At start: every tracked responder's tracker, fed its stored messages; progress in
/// `app.replay`. On a shared database no incident is tracked yet: leases bring them.
pub async fn replay_all(app: &Arc<AppState>) -> anyhow::Result<usize> {
    let mut replayed = 0;
    for meta in app.store.responders(None).await? {
        app.hubs.get(meta.incident).register(&meta);
        if !app.trackers.holds(meta.incident) || app.store.is_shared() {
            continue;
        }
        let lane = app.lanes.get(meta.incident, &meta.id);
        let mut lane = lane.lock().await;
        replayed += feed(app, &meta, &mut lane, Handing::Replay).await?;
    }
    Ok(replayed)
}

/// Hands the responder's tracker (started if it has messages and is not running) every stored
/// fused message after the last one handed to it (`lane.handed`); the caller holds the lane.
/// Returns how many.
pub async fn feed(
    app: &Arc<AppState>,
    meta: &ResponderMeta,
    lane: &mut Lane,
    handing: Handing,
) -> anyhow::Result<usize> {
    let mut handed = 0;
    loop {
        if !app.trackers.holds(meta.incident) {
            return Ok(handed);
        }
        let batch = app
            .store
            .fusable_after(meta.incident, &meta.id, lane.handed, CHUNK)
            .await?;
        let Some(last) = batch.last().map(|m| m.message.seq) else {
            return Ok(handed);
        };
        let tracker = start::tracker(app, meta).await.map_err(|e| anyhow::anyhow!("{e}"))?;
        let n = batch.len();
        let command = match handing {
            Handing::Replay => {
                app.replay.add_total(n);
                Command::Replay(batch)
            }
            Handing::Fuse => Command::Fuse(batch, std::time::Instant::now()),
        };
        tracker.send(command).await?;
        lane.handed = Some(last);
        handed += n;
        if (n as i64) < CHUNK {
            return Ok(handed);
        }
    }
}
