//! The live picture of each incident: every responder's latest fused state, and a broadcast
//! channel of updates that websocket clients follow (`crate::live`). The trackers publish into
//! it; on a shared database a server that does not track an incident publishes what it reads
//! of the stored estimates (`crate::cluster`). Publishing never waits for a client.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex, RwLock};

use axum::extract::ws::Utf8Bytes;
use tokio::sync::broadcast;

use crate::position::{Fix, ResponderState};
use crate::store::incidents::ResponderMeta;

/// One update on the channel: what it is about (a responder's id, or `event:ID` for an incident
/// event; responder ids never hold a colon) and the frame.
#[derive(Clone)]
pub(crate) struct Update {
    pub(crate) responder: Arc<str>,
    pub(crate) frame: Utf8Bytes,
    /// When it was sent on the channel: to its write to a client is `lantern_live_send_seconds`.
    pub(crate) published: std::time::Instant,
}

/// One incident's live picture.
pub struct IncidentHub {
    pub incident: i64,
    updates: broadcast::Sender<Update>,
    states: RwLock<BTreeMap<String, ResponderState>>,
    trail: usize,
}

impl IncidentHub {
    pub(crate) fn new(incident: i64, channel: usize, trail: usize) -> IncidentHub {
        let (updates, _) = broadcast::channel(channel);
        IncidentHub {
            incident,
            updates,
            states: RwLock::new(BTreeMap::new()),
            trail,
        }
    }

    /// Adds a responder at its start pose (no-op if it is there).
    pub fn register(&self, meta: &ResponderMeta) {
        let mut states = self.states.write().expect("live states lock");
        states
            .entry(meta.id.clone())
            .or_insert_with(|| ResponderState::at_start(meta));
    }

    /// Records a fused estimate and sends the update to every client (never waits). The update
    /// goes out under the states lock: a snapshot holds either it or none of the later ones.
    pub fn publish(&self, responder: &str, e: &footslam::Estimate, received_at: i64) {
        self.publish_fix(responder, e.seq, Fix::from(e), received_at);
    }

    /// As [`IncidentHub::publish`], from a stored estimate.
    pub fn publish_fix(&self, responder: &str, seq: u64, fix: Fix, received_at: i64) {
        let mut states = self.states.write().expect("live states lock");
        let Some(s) = states.get_mut(responder) else { return };
        // A tracker rebuilt after a take-over fuses again what the hub already shows.
        if s.seq.is_some_and(|shown| seq <= shown) {
            return;
        }
        s.trail.push_back([fix.x, fix.y, fix.z, f64::from(fix.level), fix.t]);
        (s.seq, s.fix, s.last_message_at) = (Some(seq), fix, Some(received_at));
        while s.trail.len() > self.trail {
            s.trail.pop_front();
        }
        let frame = serde_json::json!({"type": "update", "responder": s}).to_string();
        // No receivers is fine: nobody is watching.
        let _ = self.updates.send(Update {
            responder: Arc::from(responder),
            frame: Utf8Bytes::from(frame),
            published: std::time::Instant::now(),
        });
    }

    /// Sends an incident event (`{"type":"event","event":{...}}`, raised or acknowledged) to every
    /// client. Of two waiting frames of one event a slow client gets only the newer.
    pub(crate) fn announce_event(&self, event: i64, frame: String) {
        let _ = self.updates.send(Update {
            responder: Arc::from(format!("event:{event}")),
            frame: Utf8Bytes::from(frame),
            published: std::time::Instant::now(),
        });
    }

    /// A new client's receiver and its first snapshot: the updates it will receive are all newer
    /// than the snapshot.
    pub(crate) fn subscribe(&self) -> (broadcast::Receiver<Update>, Utf8Bytes) {
        let states = self.states.read().expect("live states lock");
        (self.updates.subscribe(), self.snapshot_of(&states))
    }

    /// A fresh snapshot for a client that fell behind, its receiver moved past every update
    /// the snapshot covers; the number of updates skipped. `None` if the channel is closed.
    pub(crate) fn resnapshot(&self, updates: &mut broadcast::Receiver<Update>) -> Option<(Utf8Bytes, u64)> {
        let states = self.states.read().expect("live states lock");
        let mut skipped = 0;
        loop {
            match updates.try_recv() {
                Ok(_) => skipped += 1,
                Err(broadcast::error::TryRecvError::Lagged(n)) => skipped += n,
                Err(broadcast::error::TryRecvError::Empty) => break,
                Err(broadcast::error::TryRecvError::Closed) => return None,
            }
        }
        Some((self.snapshot_of(&states), skipped))
    }

    /// The last fused seq of a responder, if it has one.
    pub fn seq_of(&self, responder: &str) -> Option<u64> {
        self.states
            .read()
            .expect("live states lock")
            .get(responder)
            .and_then(|s| s.seq)
    }

    /// Every responder's current state, by id.
    pub fn states(&self) -> Vec<ResponderState> {
        self.states
            .read()
            .expect("live states lock")
            .values()
            .cloned()
            .collect()
    }

    pub fn snapshot_frame(&self) -> Utf8Bytes {
        self.snapshot_of(&self.states.read().expect("live states lock"))
    }

    fn snapshot_of(&self, states: &BTreeMap<String, ResponderState>) -> Utf8Bytes {
        let responders: Vec<&ResponderState> = states.values().collect();
        let frame = serde_json::json!({"type": "snapshot", "incident": self.incident, "responders": responders});
        Utf8Bytes::from(frame.to_string())
    }
}

/// The hubs of all incidents.
pub struct Hubs {
    hubs: Mutex<HashMap<i64, Arc<IncidentHub>>>,
    channel: usize,
    trail: usize,
}

impl Hubs {
    pub fn new(channel: usize, trail: usize) -> Hubs {
        Hubs {
            hubs: Mutex::new(HashMap::new()),
            channel,
            trail,
        }
    }

    pub fn get(&self, incident: i64) -> Arc<IncidentHub> {
        let mut hubs = self.hubs.lock().expect("hubs lock");
        hubs.entry(incident)
            .or_insert_with(|| Arc::new(IncidentHub::new(incident, self.channel, self.trail)))
            .clone()
    }

    pub fn all(&self) -> Vec<Arc<IncidentHub>> {
        self.hubs.lock().expect("hubs lock").values().cloned().collect()
    }
}
