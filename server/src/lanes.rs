//! One lane per responder: an async lock held from admission to enqueue, so that its tracker is
//! handed messages in the order they were committed, and what the server knows of the responder
//! between posts.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use footslam::NavShoeMessage;

use crate::store::incidents::ResponderMeta;

/// What ingest and the tracker feed know of one responder, under its lock.
#[derive(Default)]
pub struct Lane {
    /// `last` has been read from the store.
    pub loaded: bool,
    /// The last accepted message: the next one is checked against it.
    pub last: Option<NavShoeMessage>,
    /// The responder as stored, once read.
    pub responder: Option<ResponderMeta>,
    /// On a shared database: the last seq handed to this server's tracker from the store
    /// (`None`: nothing yet, the next feed starts from the first stored message).
    pub handed: Option<u64>,
}

/// A lane behind its async lock.
pub type LaneLock = Arc<tokio::sync::Mutex<Lane>>;

/// A lane per (incident, responder).
#[derive(Default)]
pub struct Lanes {
    lanes: Mutex<HashMap<(i64, String), LaneLock>>,
}

impl Lanes {
    pub fn get(&self, incident: i64, responder: &str) -> LaneLock {
        let mut lanes = self.lanes.lock().expect("lanes lock");
        lanes.entry((incident, responder.to_string())).or_default().clone()
    }

    /// The lanes of one incident.
    pub fn of_incident(&self, incident: i64) -> Vec<LaneLock> {
        let lanes = self.lanes.lock().expect("lanes lock");
        lanes
            .iter()
            .filter(|((i, _), _)| *i == incident)
            .map(|(_, lane)| lane.clone())
            .collect()
    }
}
