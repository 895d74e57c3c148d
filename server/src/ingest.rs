//! `POST /api/v1/incidents/{incident}/responders/{responder}/messages`: one NavShoe message or a
//! batch (a unit catching up after a radio gap).
//!
//! Steps: check the token may post for this responder; parse and validate every message
//! (`navshoe_message::check_fields`, the rule the engine applies too, naming the message and the
//! field: 400); decide against the stored ones which are duplicates, which the filter takes and
//! which it would refuse, and why (`crate::admit`); commit the new ones in one transaction (posts
//! arriving together share one transaction, `crate::commit`, into `crate::store::messages`); only
//! then hand the accepted ones, in seq order, to the responder's tracker and answer 200 with what
//! became of each.
//!
//! On a shared database a server that does not hold the incident's lease stores the messages
//! and answers the same; the holder's tracker reads them from the store (`crate::cluster`).
//! The holder itself hands its tracker what the store holds after the last message it handed,
//! which includes what other servers stored in between.

use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::{Path, State};
use navshoe_message::{NavShoeMessage, Stairs, check_fields};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::admit::{Rejected, Rules};
use crate::auth::Caller;
use crate::error::{ApiError, ApiResult};
use crate::lookup;
use crate::state::AppState;
use crate::store::messages::{Post, StoredMessage};
use crate::store::now_ms;
use crate::tracker::replay::{Handing, feed};
use crate::tracker::{Command, start};

/// A message on the wire: as `navshoe_message::NavShoeMessage`, with unknown fields refused.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WireMessage {
    seq: u64,
    t: f64,
    x: f64,
    y: f64,
    z: f64,
    heading: f64,
    #[serde(default)]
    stairs: Stairs,
}

#[derive(Serialize, Deserialize, Debug, PartialEq, utoipa::ToSchema)]
pub struct IngestReply {
    /// Messages stored now and taken by the filter (fused, or merged into a fused step).
    pub accepted: usize,
    /// Of the accepted, those merged into the next fused step of a long catch-up batch.
    pub merged: usize,
    /// Messages whose seq was already stored with the same content (a retry after a lost
    /// acknowledgement).
    pub duplicates: usize,
    /// Messages the filter will not fuse, each with its seq and why (stored for the record,
    /// except a reused seq).
    pub rejected: Vec<Rejected>,
    /// The last accepted seq of this responder: the next message must come after it.
    pub last_seq: Option<u64>,
}

#[utoipa::path(post, path = "/api/v1/incidents/{incident}/responders/{responder}/messages", tag = "ingest",
    params(("incident" = i64, Path), ("responder" = String, Path)),
    request_body(content = String, description = "one NavShoe message object or an array of them", content_type = "application/json"),
    responses((status = 200, body = IngestReply), (status = 400, description = "malformed or invalid message, naming the field"),
        (status = 403, description = "token not allowed to post for this responder"), (status = 404, description = "no such responder"),
        (status = 409, description = "every new message's seq is more than `limits.seq_jump` ahead of the last accepted one"),
        (status = 413, description = "more messages than `limits.batch_messages`"),
        (status = 503, description = "stored messages are still being handed back to the trackers")))]
pub async fn post_messages(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((incident, responder)): Path<(i64, String)>,
    body: Bytes,
) -> ApiResult<Json<IngestReply>> {
    caller.require_poster(incident, &responder)?;
    let messages = parse(&body, app.config.limits.batch_messages)?;
    // New messages queue behind the stored ones: not before the replay is queued.
    app.replay.queued().await?;
    // A running tracker means the responder exists: no database read on the common path.
    let holds = app.trackers.holds(incident);
    let tracker = match app.trackers.get(incident, &responder) {
        Some(tracker) => Some(tracker),
        None if holds && !app.store.is_shared() => {
            Some(start::tracker(&app, &lookup::responder(&app.store, incident, &responder).await?).await?)
        }
        None => None,
    };

    // Admit, commit, then enqueue, under the responder's lock: the tracker sees commit order.
    let lane = app.lanes.get(incident, &responder);
    let waited = std::time::Instant::now();
    let mut lane = lane.lock().await;
    metrics::histogram!("lantern_ingest_lane_wait_seconds").record(waited.elapsed().as_secs_f64());
    if tracker.is_none() && lane.responder.is_none() {
        lane.responder = Some(lookup::responder(&app.store, incident, &responder).await?);
    }
    if !lane.loaded {
        lane.last = app.store.last_accepted(incident, &responder).await?;
        lane.loaded = true;
    }
    let received_at = now_ms();
    let post = Post {
        incident,
        responder: responder.clone(),
        messages,
        last: lane.last.clone(),
        rules: Rules::of(&app.config),
        received_at,
    };
    let admission = app.committer.store(post).await?;
    if admission.only_seq_jumps() {
        return Err(ApiError::conflict(
            admission.rejected[0]
                .message
                .replace("{incident}", &incident.to_string()),
        ));
    }
    lane.last = admission.last.clone();
    let (accepted, merged) = (admission.accepted(), admission.merged());
    let fused: Vec<StoredMessage> = admission
        .fused()
        .map(|m| StoredMessage {
            message: m.clone(),
            received_at,
        })
        .collect();
    let rejected = admission
        .rejected
        .into_iter()
        .map(|r| Rejected {
            message: r.message.replace("{incident}", &incident.to_string()),
            ..r
        })
        .collect::<Vec<_>>();
    let reply = IngestReply {
        accepted,
        merged,
        duplicates: admission.duplicates,
        rejected,
        last_seq: lane.last.as_ref().map(|m| m.seq),
    };
    metrics::counter!("lantern_messages_total").increment(reply.accepted as u64);
    metrics::counter!("lantern_messages_duplicate_total").increment(reply.duplicates as u64);
    metrics::counter!("lantern_messages_rejected_total").increment(reply.rejected.len() as u64);
    if fused.is_empty() || !holds {
        return Ok(Json(reply));
    }
    if app.store.is_shared() {
        // What the store holds after the last handed message: this post's, and any stored
        // through other servers since.
        let meta = match &lane.responder {
            Some(meta) => meta.clone(),
            None => lookup::responder(&app.store, incident, &responder).await?,
        };
        feed(&app, &meta, &mut lane, Handing::Fuse)
            .await
            .map_err(|e| ApiError::unavailable(format!("{e:#}")))?;
    } else if let Some(tracker) = tracker {
        tracker
            .send(Command::Fuse(fused, std::time::Instant::now()))
            .await
            .map_err(|e| ApiError::unavailable(e.to_string()))?;
    }
    Ok(Json(reply))
}

/// One object or an array of objects; every problem names the message index and the field.
fn parse(body: &[u8], limit: usize) -> ApiResult<Vec<NavShoeMessage>> {
    let value: Value =
        serde_json::from_slice(body).map_err(|e| ApiError::bad_request(format!("body is not JSON: {e}")))?;
    let (items, batch) = match value {
        Value::Array(items) => (items, true),
        Value::Object(_) => (vec![value], false),
        _ => {
            return Err(ApiError::bad_request(
                "body must be a message object or an array of messages".into(),
            ));
        }
    };
    if items.len() > limit {
        return Err(ApiError::too_large(format!(
            "batch of {} messages exceeds the limit of {limit}",
            items.len()
        )));
    }
    let mut messages = Vec::with_capacity(items.len());
    for (i, item) in items.into_iter().enumerate() {
        let at = if batch {
            format!("message[{i}]")
        } else {
            "message".to_string()
        };
        let wire: WireMessage =
            serde_json::from_value(item).map_err(|e| ApiError::bad_request(format!("{at}: {e}")))?;
        let message = NavShoeMessage {
            seq: wire.seq,
            t: wire.t,
            x: wire.x,
            y: wire.y,
            z: wire.z,
            heading: wire.heading,
            stairs: wire.stairs,
        };
        check_fields(&message).map_err(|e| ApiError::bad_request(format!("{at} (seq {}): {e}", message.seq)))?;
        messages.push(message);
    }
    Ok(messages)
}
