//! Incident events a commander must acknowledge: the no-motion alarm (a unit that still reports
//! but has not moved for the configured time: the classic man-down). The server raises it
//! itself from the fused positions (a man-down alarm cannot wait for someone to have the viewer
//! open), stores it once per responder until it is acknowledged, lists it, sends it to the open
//! viewers, and sends it (and its acknowledgement) as a Cursor on Target emergency to the TAK
//! server.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::{Value, json};
use tokio::io::AsyncWriteExt;

use crate::auth::Caller;
use crate::config::{Tak, TakProtocol};
use crate::cot;
use crate::error::{ApiError, ApiResult};
use crate::hub::IncidentHub;
use crate::lookup;
use crate::position::ResponderState;
use crate::state::AppState;
use crate::store::events::{self, EventRow};
use crate::store::now_ms;

/// The kinds of event; the only one so far.
const NO_MOTION: &str = "no_motion";
/// A no-motion time beyond a day is a mistake, not an alarm.
const MAX_STILL_S: f64 = 86_400.0;
/// Moving less than this, metres on one floor, is not moving: a fused position wanders a little.
pub const MOVE_M: f64 = 1.0;
/// A unit still reports while its last message is at most this old, milliseconds (the board's
/// "late"): one that went silent is late or lost, not still.
pub const REPORTING_MS: i64 = 5_000;
/// How often the fused positions are looked at.
const WATCH_EVERY: Duration = Duration::from_secs(1);
/// `raised_by` of the alarms the server raises itself.
pub const RAISED_BY_SERVER: &str = "server";

/// `POST /incidents/{incident}/events`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewEvent {
    pub kind: String,
    pub responder: String,
    /// Seconds the responder has not moved.
    pub still_s: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub level: i32,
}

impl NewEvent {
    fn check(&self) -> ApiResult<()> {
        if self.kind != NO_MOTION {
            return Err(ApiError::bad_request(format!(
                "event: field `kind` = {:?} is not one of [\"{NO_MOTION}\"]",
                self.kind
            )));
        }
        for (name, v) in [("x", self.x), ("y", self.y), ("z", self.z)] {
            if !v.is_finite() {
                return Err(ApiError::bad_request(format!(
                    "event: field `{name}` is not a finite number"
                )));
            }
        }
        if !(self.still_s.is_finite() && self.still_s > 0.0 && self.still_s <= MAX_STILL_S) {
            return Err(ApiError::bad_request(format!(
                "event: field `still_s` = {} is outside (0, {MAX_STILL_S}]",
                self.still_s
            )));
        }
        Ok(())
    }
}

/// One stored event, as listed.
struct Event {
    id: i64,
    incident: i64,
    responder: String,
    callsign: String,
    kind: String,
    at: i64,
    still_s: f64,
    x: f64,
    y: f64,
    z: f64,
    level: i32,
    raised_by: String,
    acknowledged_at: Option<i64>,
    acknowledged_by: Option<String>,
}

impl Event {
    fn from_row(row: EventRow) -> Event {
        Event {
            id: row.id,
            incident: row.incident,
            responder: row.responder,
            callsign: row.callsign.unwrap_or_default(),
            kind: row.kind,
            at: row.at,
            still_s: row.still_s,
            x: row.x,
            y: row.y,
            z: row.z,
            level: row.level,
            raised_by: row.raised_by,
            acknowledged_at: row.acknowledged_at,
            acknowledged_by: row.acknowledged_by,
        }
    }

    fn json(&self) -> Value {
        json!({
            "id": self.id,
            "incident": self.incident,
            "responder": self.responder,
            "callsign": self.callsign,
            "kind": self.kind,
            "at": self.at,
            "still_s": self.still_s,
            "x": self.x,
            "y": self.y,
            "z": self.z,
            "level": self.level,
            "raised_by": self.raised_by,
            "acknowledged_at": self.acknowledged_at,
            "acknowledged_by": self.acknowledged_by,
        })
    }

    /// The CoT emergency: an alert while open, its cancellation once acknowledged.
    fn cot(&self, g: &floorplan::GeoReference, stale_s: f64) -> String {
        let (lat, lon, hae) = cot::to_wgs84(g, self.x, self.y, self.z);
        let (kind, emergency, when) = match self.acknowledged_at {
            None => ("b-a-o-tbl", r#"type="911 Alert""#, self.at),
            Some(at) => ("b-a-o-can", r#"cancel="true""#, at),
        };
        let time = cot::iso(when);
        let stale = cot::iso(when + (stale_s * 1000.0) as i64);
        let unit = format!("lantern-incident{}-{}", self.incident, self.responder);
        let callsign = if self.callsign.is_empty() {
            &self.responder
        } else {
            &self.callsign
        };
        format!(
            concat!(
                r#"<event version="2.0" uid="{unit}-alarm{id}" type="{kind}" how="m-g" time="{time}" start="{time}" stale="{stale}">"#,
                r#"<point lat="{lat:.7}" lon="{lon:.7}" hae="{hae:.2}" ce="9999999.0" le="9999999.0"/>"#,
                r#"<detail><emergency {emergency}>{callsign}</emergency>"#,
                r#"<link uid="{unit}" relation="p-p" type="a-f-G-U-C"/>"#,
                r#"<remarks>{callsign}: no motion for {still:.0} s (level {level})</remarks>"#,
                r#"<lantern incident="{incident}" responder="{responder}" event="{id}" kind="{event_kind}" level="{level}" x="{x:.2}" y="{y:.2}" z="{z:.2}"/>"#,
                r#"</detail></event>"#
            ),
            unit = cot::escape(&unit),
            id = self.id,
            kind = kind,
            time = time,
            stale = stale,
            lat = lat,
            lon = lon,
            hae = hae,
            emergency = emergency,
            callsign = cot::escape(callsign),
            still = self.still_s,
            level = self.level,
            incident = self.incident,
            responder = cot::escape(&self.responder),
            event_kind = cot::escape(&self.kind),
            x = self.x,
            y = self.y,
            z = self.z,
        )
    }
}

async fn load(app: &AppState, incident: i64, event: i64) -> ApiResult<Event> {
    let row = app.store.event(incident, event).await?;
    row.map(Event::from_row)
        .ok_or_else(|| ApiError::not_found(format!("incident {incident} has no event {event}")))
}

/// `POST /api/v1/incidents/{incident}/events` (commander): raises an alarm. A responder has at
/// most one open alarm of a kind: raising it again (another viewer, a reload) returns that one
/// with 200; a new one is 201.
pub async fn raise(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
    body: String,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_reader_of(incident)?;
    lookup::incident_exists(&app.store, incident).await?;
    let new: NewEvent = serde_json::from_str(&body).map_err(|e| ApiError::bad_request(format!("event: {e}")))?;
    new.check()?;
    if app.store.responder(incident, &new.responder).await?.is_none() {
        return Err(ApiError::unprocessable(format!(
            "event: field `responder`: incident {incident} has no responder `{}`",
            new.responder
        )));
    }
    let (id, created) = app
        .store
        .raise_event(&events::NewEvent {
            incident,
            responder: &new.responder,
            kind: &new.kind,
            still_s: new.still_s,
            position: [new.x, new.y, new.z],
            level: new.level,
            raised_by: &caller.name,
        })
        .await?;
    let status = if created { StatusCode::CREATED } else { StatusCode::OK };
    let event = load(&app, incident, id).await?;
    if status == StatusCode::CREATED {
        tracing::warn!(incident, responder = %event.responder, still_s = event.still_s, "no-motion alarm raised");
        send(&app, &event).await;
        announce(&app.hubs.get(incident), &event);
    }
    Ok((status, Json(event.json())))
}

/// `POST /api/v1/incidents/{incident}/events/{event}/acknowledge` (commander). Acknowledging an
/// acknowledged event changes nothing and returns it.
pub async fn acknowledge(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((incident, event)): Path<(i64, i64)>,
) -> ApiResult<Json<Value>> {
    caller.require_reader_of(incident)?;
    load(&app, incident, event).await?;
    let changed = app.store.acknowledge_event(incident, event, &caller.name).await?;
    let event = load(&app, incident, event).await?;
    if changed {
        tracing::info!(incident, responder = %event.responder, by = %caller.name, "no-motion alarm acknowledged");
        send(&app, &event).await;
        announce(&app.hubs.get(incident), &event);
    }
    Ok(Json(event.json()))
}

async fn all(app: &AppState, incident: i64) -> ApiResult<Vec<Event>> {
    Ok(app
        .store
        .events(incident)
        .await?
        .into_iter()
        .map(Event::from_row)
        .collect())
}

/// `GET /api/v1/incidents/{incident}/events` (commander): all events, oldest first.
pub async fn list(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
) -> ApiResult<Json<Vec<Value>>> {
    caller.require_reader_of(incident)?;
    lookup::incident_exists(&app.store, incident).await?;
    Ok(Json(all(&app, incident).await?.iter().map(Event::json).collect()))
}

/// `GET /api/v1/incidents/{incident}/events.cot` (commander): each event as CoT, one per line
/// (422 without a geo-reference, as the position export).
pub async fn list_cot(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path(incident): Path<i64>,
) -> ApiResult<Response> {
    caller.require_reader_of(incident)?;
    lookup::incident_exists(&app.store, incident).await?;
    let Some(g) = app.store.georef(incident).await? else {
        return Err(ApiError::unprocessable(format!(
            "incident {incident}: neither it nor its building has a geo-reference"
        )));
    };
    let stale = stale_s(&app);
    let mut body = String::new();
    for event in all(&app, incident).await? {
        body.push_str(&event.cot(&g, stale));
        body.push('\n');
    }
    Ok(([(header::CONTENT_TYPE, "application/xml")], body).into_response())
}

fn stale_s(app: &AppState) -> f64 {
    app.config.tak.as_ref().map_or(30.0, |t| t.stale_s)
}

/// Sends the event to the configured TAK server at once (best effort, in the background: an
/// unreachable TAK server must not hold up the commander's acknowledgement).
async fn send(app: &AppState, event: &Event) {
    let Some(tak) = app.config.tak.clone() else { return };
    let g = match app.store.georef(event.incident).await {
        Ok(Some(g)) => g,
        _ => return,
    };
    let text = event.cot(&g, tak.stale_s);
    tokio::spawn(async move {
        match deliver(&tak, &text).await {
            Ok(()) => metrics::counter!("lantern_tak_events_total").increment(1),
            Err(e) => tracing::warn!(address = %tak.address, "TAK alarm push failed: {e}"),
        }
    });
}

/// The event to every viewer of the incident, on its live stream.
fn announce(hub: &IncidentHub, event: &Event) {
    hub.announce_event(event.id, json!({"type": "event", "event": event.json()}).to_string());
}

/// Where one unit has stood, and since when (its own clock, seconds): the first fused point of
/// the run of points within [`MOVE_M`] of it on its floor.
#[derive(Debug)]
struct Stillness {
    level: i32,
    x: f64,
    y: f64,
    since_t: f64,
    last_t: f64,
    /// The unit's open no-motion alarm.
    open: Option<i64>,
}

impl Stillness {
    fn at(p: &[f64; 5]) -> Stillness {
        Stillness {
            level: p[3] as i32,
            x: p[0],
            y: p[1],
            since_t: p[4],
            last_t: p[4],
            open: None,
        }
    }

    /// Takes the points of a trail (`[x, y, z, level, t]`, oldest first) not taken yet: those
    /// after the last taken. A trail whose newest point is older than that comes from a unit whose
    /// clock went back (restarted): it starts again from the first point of the new clock.
    fn take(&mut self, trail: &[[f64; 5]]) {
        // Only the clock's last run: points before a step back in time are another clock's.
        let run = trail.windows(2).rposition(|w| w[1][4] < w[0][4]).map_or(0, |i| i + 1);
        let trail = &trail[run..];
        let Some(newest) = trail.last() else { return };
        if newest[4] < self.last_t {
            *self = Stillness {
                open: self.open,
                ..Stillness::at(&trail[0])
            };
        }
        for p in trail {
            if p[4] <= self.last_t {
                continue;
            }
            if p[3] as i32 != self.level || (p[0] - self.x).hypot(p[1] - self.y) > MOVE_M {
                (self.level, self.x, self.y, self.since_t) = (p[3] as i32, p[0], p[1], p[4]);
            }
            self.last_t = p[4];
        }
    }

    /// Seconds the unit has not moved.
    fn still_s(&self) -> f64 {
        self.last_t - self.since_t
    }

    /// Acknowledged: standing still counts again from the last point.
    fn restart(&mut self) {
        self.since_t = self.last_t;
    }
}

/// Looks at every incident's fused positions once a second and raises the no-motion alarm of a
/// unit that reports and has not moved for `alarms.no_motion_s`, whether a viewer is open or not.
/// Runs until `stop` changes; does nothing with `no_motion_s = 0`.
pub async fn watch(app: Arc<AppState>, mut stop: tokio::sync::watch::Receiver<bool>) {
    let threshold = app.config.alarms.no_motion_s;
    if threshold <= 0.0 {
        return;
    }
    let mut units: HashMap<(i64, String), Stillness> = HashMap::new();
    let mut every = tokio::time::interval(WATCH_EVERY);
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = every.tick() => {}
            _ = stop.changed() => return,
        }
        for hub in app.hubs.all() {
            for state in hub.states() {
                let Some(first) = state.trail.front() else { continue };
                let unit = units
                    .entry((hub.incident, state.id.clone()))
                    .or_insert_with(|| Stillness::at(first));
                let trail: Vec<[f64; 5]> = state.trail.iter().copied().collect();
                unit.take(&trail);
                if let Err(e) = check(&app, &hub, unit, &state, threshold).await {
                    tracing::warn!(incident = hub.incident, responder = %state.id, "no-motion check: {e}");
                }
            }
        }
    }
}

/// Raises the unit's alarm when it is due; notices its acknowledgement.
async fn check(
    app: &AppState,
    hub: &IncidentHub,
    unit: &mut Stillness,
    state: &ResponderState,
    threshold: f64,
) -> Result<(), ApiError> {
    if let Some(open) = unit.open {
        let acknowledged = app
            .store
            .event(hub.incident, open)
            .await?
            .is_none_or(|e| e.acknowledged_at.is_some());
        if acknowledged {
            unit.open = None;
            unit.restart();
        }
        return Ok(());
    }
    let reporting = state.last_message_at.is_some_and(|at| now_ms() - at <= REPORTING_MS);
    if !reporting || unit.still_s() < threshold {
        return Ok(());
    }
    let (id, created) = app
        .store
        .raise_event(&events::NewEvent {
            incident: hub.incident,
            responder: &state.id,
            kind: NO_MOTION,
            still_s: (unit.still_s() * 10.0).round() / 10.0,
            position: [state.fix.x, state.fix.y, state.fix.z],
            level: state.fix.level,
            raised_by: RAISED_BY_SERVER,
        })
        .await?;
    unit.open = Some(id);
    if created {
        let event = load(app, hub.incident, id).await?;
        tracing::warn!(incident = hub.incident, responder = %event.responder, still_s = event.still_s, "no-motion alarm raised");
        send(app, &event).await;
        announce(hub, &event);
    }
    Ok(())
}

async fn deliver(tak: &Tak, event: &str) -> std::io::Result<()> {
    match tak.protocol {
        TakProtocol::Tcp => {
            let mut stream = tokio::net::TcpStream::connect(tak.address).await?;
            stream.write_all(format!("{event}\n").as_bytes()).await?;
            stream.shutdown().await
        }
        TakProtocol::Udp => {
            let bind = if tak.address.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
            let socket = tokio::net::UdpSocket::bind(bind).await?;
            socket.send_to(event.as_bytes(), tak.address).await.map(|_| ())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn event(acknowledged_at: Option<i64>) -> Event {
        Event {
            id: 4,
            incident: 7,
            responder: "r<1>".into(),
            callsign: "Engine & 7".into(),
            kind: NO_MOTION.into(),
            at: 1_700_000_000_000,
            still_s: 31.6,
            x: 0.0,
            y: 100.0,
            z: 3.0,
            level: 1,
            raised_by: "commander".into(),
            acknowledged_at,
            acknowledged_by: None,
        }
    }

    fn origin() -> floorplan::GeoReference {
        floorplan::GeoReference {
            lat: 48.0833,
            lon: 11.2789,
            height: 600.0,
            rotation_deg: 0.0,
        }
    }

    #[test]
    fn an_open_alarm_is_an_emergency_alert_at_the_unit() {
        let text = event(None).cot(&origin(), 30.0);
        assert!(text.contains(r#"type="b-a-o-tbl""#), "{text}");
        assert!(
            text.contains(r#"<emergency type="911 Alert">Engine &amp; 7</emergency>"#),
            "{text}"
        );
        assert!(text.contains(r#"uid="lantern-incident7-r&lt;1&gt;-alarm4""#), "{text}");
        assert!(text.contains("no motion for 32 s (level 1)"), "{text}");
        assert!(text.contains(r#"time="2023-11-14T22:13:20.000Z""#), "{text}");
        assert!(text.contains(r#"stale="2023-11-14T22:13:50.000Z""#), "{text}");
        // 100 m north of the origin.
        assert!(text.contains(r#"lat="48.0841"#), "{text}");
    }

    #[test]
    fn an_acknowledged_alarm_is_cancelled_at_its_acknowledgement() {
        let text = event(Some(1_700_000_060_000)).cot(&origin(), 30.0);
        assert!(text.contains(r#"type="b-a-o-can""#), "{text}");
        assert!(text.contains(r#"<emergency cancel="true">"#), "{text}");
        assert!(text.contains(r#"time="2023-11-14T22:14:20.000Z""#), "{text}");
    }

    /// A fix a second at (x, 0) on level 0, the unit's clock from `t0`.
    fn walk(t0: f64, xs: &[f64]) -> Vec<[f64; 5]> {
        xs.iter()
            .enumerate()
            .map(|(i, &x)| [x, 0.0, 0.0, 0.0, t0 + i as f64])
            .collect()
    }

    #[test]
    fn standing_still_counts_from_the_first_point_within_a_metre() {
        let trail = walk(10.0, &[0.0, 2.0, 4.0, 4.3, 4.6, 3.8, 4.9]);
        let mut unit = Stillness::at(&trail[0]);
        unit.take(&trail);
        // Still since t = 12 (x = 4); the wander stays within 1 m of it.
        assert_eq!(unit.still_s(), 4.0);
        // The same trail again (the next look, nothing new) changes nothing.
        unit.take(&trail);
        assert_eq!(unit.still_s(), 4.0);
        // A step 1.2 m away starts a new run.
        unit.take(&[[5.2, 0.0, 0.0, 0.0, 17.0]]);
        assert_eq!(unit.still_s(), 0.0);
    }

    #[test]
    fn another_floor_is_moving_and_an_acknowledgement_restarts_the_count() {
        let mut unit = Stillness::at(&[0.0, 0.0, 0.0, 0.0, 0.0]);
        let mut trail = walk(0.0, &[0.0; 40]);
        unit.take(&trail);
        assert_eq!(unit.still_s(), 39.0);
        unit.restart();
        assert_eq!(unit.still_s(), 0.0);
        // The next look sees the old points again, then new ones: only the new ones count.
        unit.take(&trail);
        assert_eq!(unit.still_s(), 0.0);
        trail.extend(walk(40.0, &[0.0; 5]));
        unit.take(&trail);
        assert_eq!(unit.still_s(), 5.0);
        // Straight above, one floor up: not the same place.
        unit.take(&[[0.0, 0.0, 3.0, 1.0, 45.0]]);
        assert_eq!(unit.still_s(), 0.0);
    }

    #[test]
    fn a_clock_that_goes_back_starts_again() {
        let mut unit = Stillness::at(&[0.0, 0.0, 0.0, 0.0, 100.0]);
        let mut trail = walk(100.0, &[0.0; 20]);
        unit.take(&trail);
        unit.open = Some(3);
        // The trail holds the old clock's points, then the restarted clock's.
        trail.extend(walk(2.0, &[0.0; 3]));
        unit.take(&trail);
        assert_eq!(unit.still_s(), 2.0);
        assert_eq!(unit.open, Some(3), "the open alarm stays open");
        // Seen again: nothing new.
        unit.take(&trail);
        assert_eq!(unit.still_s(), 2.0);
    }

    #[test]
    fn a_bad_event_is_refused_naming_the_field() {
        let mut new = NewEvent {
            kind: "fire".into(),
            responder: "r1".into(),
            still_s: 30.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
            level: 0,
        };
        assert!(new.check().unwrap_err().message.contains("`kind`"));
        new.kind = NO_MOTION.into();
        new.still_s = f64::NAN;
        assert!(new.check().unwrap_err().message.contains("`still_s`"));
        new.still_s = 30.0;
        new.y = f64::INFINITY;
        assert!(new.check().unwrap_err().message.contains("`y`"));
    }
}
