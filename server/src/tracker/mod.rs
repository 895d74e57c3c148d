//! One FootSLAM filter per responder, each on its own thread, fed through a bounded queue.
//!
//! Messages reach a tracker in the order they were committed (ingest holds the responder's lock
//! from commit to enqueue). A full queue makes the poster wait: back-pressure, never an
//! unbounded buffer. Every estimate goes to the live hub at once and to the estimate writer
//! (`writer`), which stores it in batches. On shutdown the queues are closed, the threads fuse
//! what is queued and exit, then the writer flushes.
//!
//! Beside the thread: `start` builds a responder's filter (profile, prior, levels, seed),
//! `replay` rebuilds trackers from the stored messages (at start, and on a shared database at
//! take-over and for messages stored by other servers), `readiness` counts the replay for
//! `/readyz`.
//!
//! Each update first takes a permit of one first-come-first-served gate with as many permits as
//! there are cores (`trackers.workers`): with a hundred threads all runnable, the kernel would
//! share the cores among them and every update in a burst would finish late; through the gate
//! each update runs alone on its core and finishes after the ones that came before it.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use footslam::{FootSlam, PathPoint, PriorMap};
use tokio::sync::{Semaphore, mpsc, oneshot};

use crate::hub::IncidentHub;
use crate::store::estimates::EstimateRow;
use crate::store::messages::StoredMessage;

pub mod readiness;
pub mod replay;
pub mod start;
pub mod writer;

/// What a tracker thread is asked to do.
pub enum Command {
    /// New messages, and when they were queued (the time they waited is
    /// `lantern_tracker_queue_seconds`).
    Fuse(Vec<StoredMessage>, Instant),
    /// Stored messages fused again at start: each one counts towards readiness.
    Replay(Vec<StoredMessage>),
    Path(oneshot::Sender<Vec<PathPoint>>),
    LearnedMap(oneshot::Sender<PriorMap>),
    /// Start (Some) or stop (None) streaming this filter to a Rerun viewer (feature `rerun`).
    #[cfg(feature = "rerun")]
    Rerun(Option<crate::rerun::stream::Start>),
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
    /// Where replayed messages are counted (`readiness`).
    pub replayed: Arc<AtomicUsize>,
}

/// The running tracker threads, by (incident, responder), and the gate they share.
pub struct Trackers {
    running: Mutex<HashMap<(i64, String), Arc<Tracker>>>,
    /// The incidents this server tracks: every one (`None`, a database of its own), or those
    /// whose lease it holds on a shared database.
    held: Option<Mutex<HashSet<i64>>>,
    threads: Mutex<Vec<JoinHandle<()>>>,
    gate: Arc<Semaphore>,
    /// The sum of every running filter's `FootSlam::memory_bytes()` (gauge `lantern_filter_bytes`).
    filter_bytes: Arc<AtomicUsize>,
    /// The sum of every running filter's particles (gauge `lantern_filter_particles`): with the
    /// adaptive count, what the responders' clouds need now.
    filter_particles: Arc<AtomicUsize>,
}

impl Trackers {
    /// `workers` filter updates at a time; 0 means one per core. `shared`: incidents are
    /// tracked only once taken ([`Trackers::take`]).
    pub fn new(workers: usize, shared: bool) -> Trackers {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let workers = if workers == 0 { cores } else { workers };
        Trackers {
            running: Mutex::default(),
            held: shared.then(Mutex::default),
            threads: Mutex::default(),
            gate: Arc::new(Semaphore::new(workers)),
            filter_bytes: Arc::default(),
            filter_particles: Arc::default(),
        }
    }

    /// The memory the running filters hold by their own count, bytes (as of their last update).
    pub fn filter_bytes(&self) -> usize {
        self.filter_bytes.load(Ordering::Relaxed)
    }

    /// The particles of the running filters together (as of their last update).
    pub fn filter_particles(&self) -> usize {
        self.filter_particles.load(Ordering::Relaxed)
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

    /// Whether this server tracks `incident`.
    pub fn holds(&self, incident: i64) -> bool {
        self.held
            .as_ref()
            .is_none_or(|held| held.lock().expect("held lock").contains(&incident))
    }

    /// The incidents taken on a shared database (none on a database of one server's own).
    pub fn held(&self) -> Vec<i64> {
        let Some(held) = &self.held else { return Vec::new() };
        let mut out: Vec<i64> = held.lock().expect("held lock").iter().copied().collect();
        out.sort_unstable();
        out
    }

    /// Starts tracking `incident` (its lease was taken); false if it was tracked already.
    pub fn take(&self, incident: i64) -> bool {
        self.held
            .as_ref()
            .is_some_and(|held| held.lock().expect("held lock").insert(incident))
    }

    /// Stops tracking `incident` (its lease was lost): its trackers' queues close and their
    /// threads end once they have fused what was queued.
    pub fn release(&self, incident: i64) {
        if let Some(held) = &self.held {
            held.lock().expect("held lock").remove(&incident);
        }
        self.running
            .lock()
            .expect("trackers lock")
            .retain(|(i, _), _| *i != incident);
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
        let particles = FilterShare {
            total: self.filter_particles.clone(),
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
            .spawn(move || run(s, gate, memory, particles, commands))?;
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

/// One filter's share of a sum over the running filters ([`Trackers::filter_bytes`],
/// [`Trackers::filter_particles`]): what it added last, taken back at exit.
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
fn run(
    mut s: Spawn,
    gate: Gate,
    mut memory: FilterShare,
    mut particles: FilterShare,
    mut commands: mpsc::Receiver<Command>,
) {
    memory.set(s.slam.memory_bytes());
    particles.set(s.slam.particle_count());
    let mut last_seq: Option<u64> = None;
    let latency = metrics::histogram!("lantern_tracker_update_seconds");
    let waiting = metrics::histogram!("lantern_tracker_wait_seconds");
    let in_queue = metrics::histogram!("lantern_tracker_queue_seconds");
    let publishing = metrics::histogram!("lantern_hub_publish_seconds");
    let received_to_published = metrics::histogram!("lantern_received_to_published_seconds");
    #[cfg(feature = "rerun")]
    let mut live = crate::rerun::stream::Live::new(&s.responder);
    while let Some(command) = commands.blocking_recv() {
        match command {
            command @ (Command::Fuse(..) | Command::Replay(_)) => {
                let (messages, replayed) = match command {
                    Command::Replay(messages) => (messages, Some(s.replayed.clone())),
                    Command::Fuse(messages, queued) => {
                        in_queue.record(queued.elapsed().as_secs_f64());
                        (messages, None)
                    }
                    _ => unreachable!("matched above"),
                };
                // Fixes fused as they come (not replayed after a restart) are timed to publication.
                let arriving = replayed.is_none();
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
                            let publish = Instant::now();
                            s.hub.publish(&s.responder, &estimate, stored.received_at);
                            publishing.record(publish.elapsed().as_secs_f64());
                            if arriving {
                                let ms = crate::store::now_ms() - stored.received_at;
                                received_to_published.record(ms.max(0) as f64 / 1e3);
                            }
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
                particles.set(s.slam.particle_count());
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
