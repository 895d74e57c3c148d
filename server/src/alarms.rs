//! Incident events a commander must acknowledge: the no-motion alarm (a unit that still reports
//! but has not moved for the configured time: the classic man-down). The viewer that sees it
//! raises it; the server stores it once per responder until it is acknowledged, lists it, and
//! sends it (and its acknowledgement) as a Cursor on Target emergency to the TAK server.

use std::sync::Arc;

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
use crate::lookup;
use crate::state::AppState;
use crate::store::events::{self, EventRow};

/// The kinds of event; the only one so far.
const NO_MOTION: &str = "no_motion";
/// A no-motion time beyond a day is a mistake, not an alarm.
const MAX_STILL_S: f64 = 86_400.0;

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
