//! The live picture of each incident: every responder's latest fused state, and a broadcast
//! channel of updates that websocket clients follow.
//!
//! A client first gets a snapshot, then one update per fused message. The channel holds a
//! bounded number of updates (`live.channel`): a client that falls further behind is not
//! buffered for, it gets a fresh snapshot instead; one that does not take a frame within
//! `live.send_timeout_ms` is disconnected. Trackers never wait for clients.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::{Arc, Mutex, RwLock};
use std::time::Duration;

use axum::extract::ws::{Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::response::Response;
use serde::Serialize;
use tokio::sync::broadcast;

use crate::auth::Caller;
use crate::error::ApiResult;
use crate::registry::ResponderMeta;
use crate::state::AppState;

/// One responder as the viewer shows it (`docs/api.md`, `ResponderState`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ResponderState {
    pub id: String,
    pub callsign: String,
    pub team: String,
    /// Last fused message; `None` before the first.
    pub seq: Option<u64>,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub level: i32,
    pub heading: f64,
    pub radius95: f64,
    pub converged: bool,
    /// Unix ms (server clock) of the last fused message.
    pub last_message_at: Option<i64>,
    /// The last `live.trail` points, oldest first: `[x, y, z, level, t]`.
    pub trail: VecDeque<[f64; 5]>,
}

impl ResponderState {
    /// Before any message: at the start pose, not converged.
    pub fn at_start(meta: &ResponderMeta) -> ResponderState {
        ResponderState {
            id: meta.id.clone(),
            callsign: meta.callsign.clone(),
            team: meta.team.clone(),
            seq: None,
            t: 0.0,
            x: meta.start.x,
            y: meta.start.y,
            z: meta.start.z,
            level: meta.start.level,
            heading: meta.start.heading,
            radius95: 0.0,
            converged: false,
            last_message_at: None,
            trail: VecDeque::new(),
        }
    }
}

/// One incident's live picture.
pub struct IncidentHub {
    pub incident: i64,
    updates: broadcast::Sender<Utf8Bytes>,
    states: RwLock<BTreeMap<String, ResponderState>>,
    trail: usize,
}

impl IncidentHub {
    fn new(incident: i64, channel: usize, trail: usize) -> IncidentHub {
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

    /// Records a fused estimate and sends the update to every client (never waits).
    pub fn publish(&self, responder: &str, e: &footslam::Estimate, received_at: i64) {
        let frame = {
            let mut states = self.states.write().expect("live states lock");
            let Some(s) = states.get_mut(responder) else { return };
            (s.seq, s.t, s.x, s.y, s.z, s.level, s.heading) = (Some(e.seq), e.t, e.x, e.y, e.z, e.level, e.heading);
            (s.radius95, s.converged, s.last_message_at) = (e.radius95, e.converged, Some(received_at));
            s.trail.push_back([e.x, e.y, e.z, f64::from(e.level), e.t]);
            while s.trail.len() > self.trail {
                s.trail.pop_front();
            }
            serde_json::json!({"type": "update", "responder": s}).to_string()
        };
        // No receivers is fine: nobody is watching.
        let _ = self.updates.send(Utf8Bytes::from(frame));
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
        let frame = serde_json::json!({"type": "snapshot", "incident": self.incident, "responders": self.states()});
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

/// `GET /api/v1/incidents/{incident}/live`: the websocket.
#[utoipa::path(get, path = "/api/v1/incidents/{incident}/live", tag = "live",
    params(("incident" = i64, Path, description = "incident id")),
    responses((status = 101, description = "websocket: snapshot, then updates"), (status = 403, description = "not a reader")))]
pub async fn websocket(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
    upgrade: WebSocketUpgrade,
) -> ApiResult<Response> {
    caller.require_reader_of(incident)?;
    crate::registry::incident_exists(&app, incident).await?;
    let hub = app.hubs.get(incident);
    let timeout = Duration::from_millis(app.config.live.send_timeout_ms);
    Ok(upgrade.on_upgrade(move |socket| follow(socket, hub, timeout)))
}

/// Serves one client until it leaves, stops reading, or the server shuts down.
async fn follow(mut socket: WebSocket, hub: Arc<IncidentHub>, timeout: Duration) {
    // Subscribe before the snapshot so no update falls between the two.
    let mut updates = hub.updates.subscribe();
    let clients = metrics::gauge!("lantern_live_clients");
    clients.increment(1.0);
    let mut next = hub.snapshot_frame();
    'client: loop {
        match tokio::time::timeout(timeout, socket.send(Message::Text(next))).await {
            Ok(Ok(())) => {}
            Ok(Err(_)) => break,
            Err(_) => {
                metrics::counter!("lantern_live_dropped_total").increment(1);
                tracing::info!(
                    incident = hub.incident,
                    "live client did not read for {timeout:?}: disconnected"
                );
                break;
            }
        }
        next = loop {
            tokio::select! {
                update = updates.recv() => match update {
                    Ok(frame) => break frame,
                    // Too far behind: the missed updates are gone, a snapshot replaces them.
                    Err(broadcast::error::RecvError::Lagged(missed)) => {
                        metrics::counter!("lantern_live_resnapshots_total").increment(1);
                        tracing::debug!(incident = hub.incident, missed, "live client lagged: fresh snapshot");
                        break hub.snapshot_frame();
                    }
                    Err(broadcast::error::RecvError::Closed) => break 'client,
                },
                incoming = socket.recv() => match incoming {
                    Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break 'client,
                    Some(Ok(_)) => {}
                },
            }
        };
    }
    clients.decrement(1.0);
}
