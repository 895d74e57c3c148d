//! One FootSLAM filter per responder, each on its own thread, fed through a bounded queue.
//!
//! Messages reach a tracker in the order they were committed (ingest holds the responder's lock
//! from commit to enqueue). A full queue makes the poster wait: back-pressure, never an
//! unbounded buffer. Every estimate goes to the live hub at once and to the estimate writer,
//! which stores it in SQLite in batches. On shutdown the queues are closed, the threads fuse what
//! is queued and exit, then the writer flushes.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use footslam::{Estimate, FootSlam, NavShoeMessage, PathPoint, PriorMap};
use tokio::sync::{mpsc, oneshot};

use crate::live::IncidentHub;

/// A message as stored: what the unit sent and when the server acknowledged it.
#[derive(Clone, Debug)]
pub struct StoredMessage {
    pub message: NavShoeMessage,
    pub received_at: i64,
}

/// What a tracker thread is asked to do.
pub enum Command {
    Fuse(Vec<StoredMessage>),
    Path(oneshot::Sender<Vec<PathPoint>>),
    LearnedMap(oneshot::Sender<PriorMap>),
}

/// One estimate on its way to the `estimates` table.
pub struct EstimateRow {
    pub incident: i64,
    pub responder: String,
    pub at: i64,
    pub estimate: Estimate,
}

/// The sending side of one responder's tracker.
pub struct Tracker {
    queue: mpsc::Sender<Command>,
    capacity: usize,
}

impl Tracker {
    /// Enqueues a command, waiting while the queue is full.
    pub async fn send(&self, command: Command) -> anyhow::Result<()> {
        self.queue
            .send(command)
            .await
            .map_err(|_| anyhow::anyhow!("tracker has stopped"))?;
        metrics::gauge!("lantern_tracker_queue_depth_max").set(self.depth() as f64);
        Ok(())
    }

    /// Commands waiting in the queue.
    pub fn depth(&self) -> usize {
        self.capacity - self.queue.capacity()
    }

    /// The non-real-time path of the best particle.
    pub async fn path(&self) -> anyhow::Result<Vec<PathPoint>> {
        let (tx, rx) = oneshot::channel();
        self.send(Command::Path(tx)).await?;
        Ok(rx.await?)
    }

    /// What this responder has walked, as a prior for the others (FeetSLAM).
    pub async fn learned_map(&self) -> anyhow::Result<PriorMap> {
        let (tx, rx) = oneshot::channel();
        self.send(Command::LearnedMap(tx)).await?;
        Ok(rx.await?)
    }
}

/// Everything a new tracker thread needs.
pub struct Spawn {
    pub incident: i64,
    pub responder: String,
    pub slam: FootSlam,
    pub hub: Arc<IncidentHub>,
    pub writer: mpsc::Sender<EstimateRow>,
    pub queue: usize,
}

/// The running tracker threads, by (incident, responder).
#[derive(Default)]
pub struct Trackers {
    running: Mutex<HashMap<(i64, String), Arc<Tracker>>>,
    threads: Mutex<Vec<JoinHandle<()>>>,
}

impl Trackers {
    pub fn get(&self, incident: i64, responder: &str) -> Option<Arc<Tracker>> {
        self.running
            .lock()
            .expect("trackers lock")
            .get(&(incident, responder.to_string()))
            .cloned()
    }

    /// The trackers of one incident, by responder id.
    pub fn of_incident(&self, incident: i64) -> Vec<(String, Arc<Tracker>)> {
        let running = self.running.lock().expect("trackers lock");
        running
            .iter()
            .filter(|((i, _), _)| *i == incident)
            .map(|((_, r), t)| (r.clone(), t.clone()))
            .collect()
    }

    /// Starts the thread of one responder's filter.
    pub fn spawn(&self, s: Spawn) -> anyhow::Result<Arc<Tracker>> {
        let (queue, commands) = mpsc::channel(s.queue);
        let tracker = Arc::new(Tracker {
            queue,
            capacity: s.queue,
        });
        let name = format!("tracker-{}-{}", s.incident, s.responder);
        let key = (s.incident, s.responder.clone());
        let thread = std::thread::Builder::new().name(name).spawn(move || run(s, commands))?;
        self.running.lock().expect("trackers lock").insert(key, tracker.clone());
        self.threads.lock().expect("trackers lock").push(thread);
        Ok(tracker)
    }

    /// Closes every queue and waits until each thread has fused what was queued.
    pub fn drain(&self) {
        self.running.lock().expect("trackers lock").clear();
        let threads: Vec<_> = std::mem::take(&mut *self.threads.lock().expect("trackers lock"));
        for thread in threads {
            if thread.join().is_err() {
                tracing::error!("a tracker thread panicked");
            }
        }
    }
}

/// The tracker thread: fuse messages in queue order, answer path and map requests.
fn run(mut s: Spawn, mut commands: mpsc::Receiver<Command>) {
    let mut last_seq: Option<u64> = None;
    let latency = metrics::histogram!("lantern_tracker_update_seconds");
    while let Some(command) = commands.blocking_recv() {
        match command {
            Command::Fuse(messages) => {
                for stored in messages {
                    // A message older than the last fused one came late: it is stored, not fused.
                    if last_seq.is_some_and(|last| stored.message.seq <= last) {
                        metrics::counter!("lantern_messages_late_total").increment(1);
                        continue;
                    }
                    let started = Instant::now();
                    let result = s.slam.update(&stored.message);
                    latency.record(started.elapsed().as_secs_f64());
                    match result {
                        Ok(estimate) => {
                            last_seq = Some(estimate.seq);
                            s.hub.publish(&s.responder, &estimate, stored.received_at);
                            let row = EstimateRow {
                                incident: s.incident,
                                responder: s.responder.clone(),
                                at: stored.received_at,
                                estimate,
                            };
                            if s.writer.blocking_send(row).is_err() {
                                tracing::error!("estimate writer has stopped");
                            }
                        }
                        Err(e) => {
                            metrics::counter!("lantern_messages_rejected_total").increment(1);
                            tracing::warn!(incident = s.incident, responder = %s.responder, seq = stored.message.seq, "not fused: {e}");
                        }
                    }
                }
            }
            Command::Path(reply) => {
                let _ = reply.send(s.slam.path());
            }
            Command::LearnedMap(reply) => {
                let _ = reply.send(s.slam.learned_map());
            }
        }
    }
}

/// Stores estimates in batches (one transaction per batch) until every sender is gone.
pub async fn write_estimates(pool: sqlx::SqlitePool, mut rows: mpsc::Receiver<EstimateRow>) {
    let mut batch = Vec::with_capacity(512);
    while rows.recv_many(&mut batch, 512).await > 0 {
        if let Err(e) = insert_estimates(&pool, &batch).await {
            tracing::error!("storing {} estimates: {e}", batch.len());
        }
        batch.clear();
    }
}

async fn insert_estimates(pool: &sqlx::SqlitePool, batch: &[EstimateRow]) -> sqlx::Result<()> {
    let mut tx = pool.begin().await?;
    // 12 columns per row; SQLite allows 32766 bound values per statement.
    for chunk in batch.chunks(1000) {
        let mut query = sqlx::QueryBuilder::new(
            "INSERT OR REPLACE INTO estimates (incident, responder, seq, at, t, x, y, z, level, heading, radius95, converged) ",
        );
        query.push_values(chunk, |mut b, row| {
            let e = &row.estimate;
            b.push_bind(row.incident)
                .push_bind(&row.responder)
                .push_bind(e.seq as i64)
                .push_bind(row.at)
                .push_bind(e.t)
                .push_bind(e.x)
                .push_bind(e.y)
                .push_bind(e.z)
                .push_bind(e.level)
                .push_bind(e.heading)
                .push_bind(e.radius95)
                .push_bind(e.converged);
        });
        query.build().execute(&mut *tx).await?;
    }
    tx.commit().await
}
