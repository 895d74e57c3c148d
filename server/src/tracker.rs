//! One FootSLAM filter per responder, each on its own thread, fed through a bounded queue.
//!
//! Messages reach a tracker in the order they were committed (ingest holds the responder's lock
//! from commit to enqueue). A full queue makes the poster wait: back-pressure, never an
//! unbounded buffer. Every estimate goes to the live hub at once and to the estimate writer,
//! which stores it in SQLite in batches. On shutdown the queues are closed, the threads fuse what
//! is queued and exit, then the writer flushes.
//!
//! Each update first takes a permit of one first-come-first-served gate with as many permits as
//! there are cores (`trackers.workers`): with a hundred threads all runnable, the kernel would
//! share the cores among them and every update in a burst would finish late; through the gate
//! each update runs alone on its core and finishes after the ones that came before it.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use footslam::{Estimate, FootSlam, NavShoeMessage, PathPoint, PriorMap};
use tokio::sync::{Semaphore, mpsc, oneshot};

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
    /// Stored messages fused again at start: each one counts towards readiness.
    Replay(Vec<StoredMessage>),
    Path(oneshot::Sender<Vec<PathPoint>>),
    LearnedMap(oneshot::Sender<PriorMap>),
    /// Start (Some) or stop (None) streaming this filter to a Rerun viewer (feature `rerun`).
    #[cfg(feature = "rerun")]
    Rerun(Option<crate::rerun::live::Start>),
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
    /// Where replayed messages are counted (`crate::replay`).
    pub replayed: Arc<AtomicUsize>,
}

/// The running tracker threads, by (incident, responder), and the gate they share.
pub struct Trackers {
    running: Mutex<HashMap<(i64, String), Arc<Tracker>>>,
    threads: Mutex<Vec<JoinHandle<()>>>,
    gate: Arc<Semaphore>,
    /// The sum of every running filter's `FootSlam::memory_bytes()` (gauge `lantern_filter_bytes`).
    filter_bytes: Arc<AtomicUsize>,
}

impl Trackers {
    /// `workers` filter updates at a time; 0 means one per core.
    pub fn new(workers: usize) -> Trackers {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let workers = if workers == 0 { cores } else { workers };
        Trackers {
            running: Mutex::default(),
            threads: Mutex::default(),
            gate: Arc::new(Semaphore::new(workers)),
            filter_bytes: Arc::default(),
        }
    }

    /// The memory the running filters hold by their own count, bytes (as of their last update).
    pub fn filter_bytes(&self) -> usize {
        self.filter_bytes.load(Ordering::Relaxed)
    }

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

    /// Starts the thread of one responder's filter (from within the runtime).
    pub fn spawn(&self, s: Spawn) -> anyhow::Result<Arc<Tracker>> {
        // The thread waits for the gate's permits through the runtime's handle.
        let gate = Gate {
            permits: self.gate.clone(),
            runtime: tokio::runtime::Handle::try_current()?,
        };
        let memory = FilterShare {
            total: self.filter_bytes.clone(),
            own: 0,
        };
        let (queue, commands) = mpsc::channel(s.queue);
        let tracker = Arc::new(Tracker {
            queue,
            capacity: s.queue,
        });
        let name = format!("tracker-{}-{}", s.incident, s.responder);
        let key = (s.incident, s.responder.clone());
        let thread = std::thread::Builder::new()
            .name(name)
            .spawn(move || run(s, gate, memory, commands))?;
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

/// The cores, shared first come first served by the tracker threads.
struct Gate {
    permits: Arc<Semaphore>,
    runtime: tokio::runtime::Handle,
}

impl Gate {
    /// Blocks this (non-runtime) thread until a core is free; the permit frees it on drop.
    fn enter(&self) -> Option<tokio::sync::SemaphorePermit<'_>> {
        // The semaphore is never closed; `None` would only let the update run ungated.
        self.runtime.block_on(self.permits.acquire()).ok()
    }
}

/// One filter's share of [`Trackers::filter_bytes`]: what it added last, taken back at exit.
struct FilterShare {
    total: Arc<AtomicUsize>,
    own: usize,
}

impl FilterShare {
    /// Replaces this filter's share with `bytes`. The gauge is set from the sum when it is read
    /// (`observe::record_memory`), not on every update.
    fn set(&mut self, bytes: usize) {
        if bytes >= self.own {
            self.total.fetch_add(bytes - self.own, Ordering::Relaxed);
        } else {
            self.total.fetch_sub(self.own - bytes, Ordering::Relaxed);
        }
        self.own = bytes;
    }
}

impl Drop for FilterShare {
    fn drop(&mut self) {
        self.set(0);
    }
}

/// The tracker thread: fuse messages in queue order, answer path and map requests.
fn run(mut s: Spawn, gate: Gate, mut memory: FilterShare, mut commands: mpsc::Receiver<Command>) {
    memory.set(s.slam.memory_bytes());
    let mut last_seq: Option<u64> = None;
    let latency = metrics::histogram!("lantern_tracker_update_seconds");
    let waiting = metrics::histogram!("lantern_tracker_wait_seconds");
    #[cfg(feature = "rerun")]
    let mut live = crate::rerun::live::Live::new(&s.responder);
    while let Some(command) = commands.blocking_recv() {
        match command {
            command @ (Command::Fuse(_) | Command::Replay(_)) => {
                let (messages, replayed) = match command {
                    Command::Replay(messages) => (messages, Some(s.replayed.clone())),
                    Command::Fuse(messages) => (messages, None),
                    _ => unreachable!("matched above"),
                };
                for stored in messages {
                    // Counted when taken, fused or not: readiness waits for every one.
                    let _count = Counted(replayed.as_deref());
                    // A message older than the last fused one came late: it is stored, not fused.
                    if last_seq.is_some_and(|last| stored.message.seq <= last) {
                        metrics::counter!("lantern_messages_late_total").increment(1);
                        continue;
                    }
                    let queued = Instant::now();
                    let permit = gate.enter();
                    let started = Instant::now();
                    let result = s.slam.update(&stored.message);
                    drop(permit);
                    waiting.record((started - queued).as_secs_f64());
                    latency.record(started.elapsed().as_secs_f64());
                    #[cfg(feature = "rerun")]
                    live.record(&s.slam, &stored.message, &result);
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
                memory.set(s.slam.memory_bytes());
            }
            Command::Path(reply) => {
                let _permit = gate.enter();
                let _ = reply.send(s.slam.path());
            }
            Command::LearnedMap(reply) => {
                let _permit = gate.enter();
                let _ = reply.send(s.slam.learned_map());
            }
            #[cfg(feature = "rerun")]
            Command::Rerun(start) => live.set(start, &s.slam),
        }
    }
}

/// Adds one to a replay counter when dropped: after the message's update, whatever its outcome.
struct Counted<'a>(Option<&'a AtomicUsize>);

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        if let Some(counter) = self.0 {
            counter.fetch_add(1, Ordering::AcqRel);
        }
    }
}

/// How long the estimate writer gathers rows before one commit. Estimates are derived data
/// (a restart rebuilds them); one commit per `FLUSH` instead of one per fused message leaves
/// SQLite's single write lock, and the disk's syncs, to the acknowledged messages.
const FLUSH: Duration = Duration::from_millis(250);

/// Stores estimates in batches (one transaction per batch) until every sender is gone.
pub async fn write_estimates(pool: sqlx::SqlitePool, mut rows: mpsc::Receiver<EstimateRow>) {
    let mut batch = Vec::with_capacity(4096);
    while rows.recv_many(&mut batch, 4096).await > 0 {
        let gathering = tokio::time::sleep(FLUSH);
        tokio::pin!(gathering);
        // Gather until the interval is over, the batch is full or every sender is gone.
        while batch.len() < 4096 {
            let room = 4096 - batch.len();
            tokio::select! {
                _ = &mut gathering => break,
                n = rows.recv_many(&mut batch, room) => if n == 0 { break },
            }
        }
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
                .push_bind(crate::seq::to_sql(e.seq))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filters_shares_add_up_and_are_taken_back_at_exit() {
        let total = Arc::new(AtomicUsize::new(0));
        let share = || FilterShare {
            total: total.clone(),
            own: 0,
        };
        let (mut a, mut b) = (share(), share());
        a.set(100 << 20);
        b.set(50 << 20);
        assert_eq!(total.load(Ordering::Relaxed), 150 << 20);
        // A compaction shrinks one filter.
        a.set(30 << 20);
        assert_eq!(total.load(Ordering::Relaxed), 80 << 20);
        drop(b);
        assert_eq!(total.load(Ordering::Relaxed), 30 << 20);
        drop(a);
        assert_eq!(total.load(Ordering::Relaxed), 0);
    }
}
