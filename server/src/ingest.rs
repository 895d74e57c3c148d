//! `POST /api/v1/incidents/{incident}/responders/{responder}/messages`: one NavShoe message or a
//! batch (a unit catching up after a radio gap).
//!
//! Steps: check the token may post for this responder; parse and validate every message (the
//! engine's field rules, naming the message and the field: 400); decide against the stored ones
//! which are duplicates, which the filter takes and which it would refuse, and why
//! (`crate::admit`); commit the new ones to SQLite in one transaction (posts arriving together
//! share one transaction, `crate::commit`); only then hand the accepted ones, in seq order, to
//! the responder's tracker and answer 200 with what became of each.

use std::collections::HashMap;
use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::{Path, State};
use footslam::{InputError, NavShoeMessage, Stairs};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sqlx::Row;

use crate::admit::{self, Admission, Rejected, Skip};
use crate::auth::Caller;
use crate::commit::Post;
use crate::db::now_ms;
use crate::error::{ApiError, ApiResult};
use crate::registry::{self, stairs_from_str, stairs_str};
use crate::seq;
use crate::state::AppState;
use crate::tracker::{Command, StoredMessage};

/// A message on the wire: as `footslam::NavShoeMessage`, with unknown fields refused.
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
    let tracker = match app.trackers.get(incident, &responder) {
        Some(tracker) => tracker,
        None => registry::tracker(&app, &registry::responder(&app, incident, &responder).await?).await?,
    };

    // Admit, commit, then enqueue, under the responder's lock: the tracker sees commit order.
    let lane = app.ingest_lane(incident, &responder);
    let mut lane = lane.lock().await;
    if !lane.loaded {
        lane.last = last_accepted(&app.pool, incident, &responder).await?;
        lane.loaded = true;
    }
    let received_at = now_ms();
    let post = Post {
        incident,
        responder: responder.clone(),
        messages,
        last: lane.last.clone(),
        rules: app.admission_rules(),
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
    if !fused.is_empty() {
        tracker
            .send(Command::Fuse(fused))
            .await
            .map_err(|e| ApiError::unavailable(e.to_string()))?;
    }
    Ok(Json(reply))
}

/// The last accepted (not skipped) message of a responder, as stored.
pub async fn last_accepted(
    pool: &sqlx::SqlitePool,
    incident: i64,
    responder: &str,
) -> sqlx::Result<Option<NavShoeMessage>> {
    let row = sqlx::query(
        "SELECT seq, t, x, y, z, heading, stairs FROM messages
         WHERE incident = ? AND responder = ? AND skipped IS NULL ORDER BY seq DESC LIMIT 1",
    )
    .bind(incident)
    .bind(responder)
    .fetch_optional(pool)
    .await?;
    Ok(row.as_ref().map(message_from_row))
}

/// A message from a row with the columns `seq, t, x, y, z, heading, stairs`.
pub fn message_from_row(r: &sqlx::sqlite::SqliteRow) -> NavShoeMessage {
    NavShoeMessage {
        seq: seq::from_sql(r.get("seq")),
        t: r.get("t"),
        x: r.get("x"),
        y: r.get("y"),
        z: r.get("z"),
        heading: r.get("heading"),
        stairs: stairs_from_str(r.get("stairs")),
    }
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
        validate(&message).map_err(|e| ApiError::bad_request(format!("{at} (seq {}): {e}", message.seq)))?;
        messages.push(message);
    }
    Ok(messages)
}

/// The engine's field rules that do not depend on the filter's state.
pub fn validate(m: &NavShoeMessage) -> Result<(), InputError> {
    for (field, value) in [("t", m.t), ("x", m.x), ("y", m.y), ("z", m.z), ("heading", m.heading)] {
        if !value.is_finite() {
            return Err(InputError::NonFinite { field });
        }
    }
    if m.heading.abs() > std::f64::consts::PI {
        return Err(InputError::HeadingOutOfRange { value: m.heading });
    }
    Ok(())
}

/// Admits the post's messages against what is stored and inserts them in the caller's
/// transaction (`crate::commit` commits it). A post of seq jumps only stores nothing.
pub async fn insert(tx: &mut sqlx::SqliteConnection, post: &Post) -> sqlx::Result<Admission> {
    // The stored messages with this post's seqs: duplicates, or a counter that started again.
    let mut stored = HashMap::new();
    // SQLite allows 32766 bound values per statement.
    for chunk in post.messages.chunks(1000) {
        let mut query =
            sqlx::QueryBuilder::new("SELECT seq, t, x, y, z, heading, stairs FROM messages WHERE incident = ");
        query
            .push_bind(post.incident)
            .push(" AND responder = ")
            .push_bind(&post.responder);
        query.push(" AND seq IN (");
        let mut seqs = query.separated(", ");
        for m in chunk {
            seqs.push_bind(seq::to_sql(m.seq));
        }
        seqs.push_unseparated(")");
        for row in query.build().fetch_all(&mut *tx).await? {
            let m = message_from_row(&row);
            stored.insert(m.seq, m);
        }
    }
    let admission = admit::admit(post.last.as_ref(), post.messages.clone(), &stored, post.rules);
    if admission.only_seq_jumps() {
        return Ok(admission);
    }
    // 11 values per row.
    for chunk in admission.store.chunks(1000) {
        let mut query = sqlx::QueryBuilder::new(
            "INSERT INTO messages (incident, responder, seq, t, x, y, z, heading, stairs, received_at, skipped) ",
        );
        query.push_values(chunk, |mut b, (m, skipped)| {
            b.push_bind(post.incident)
                .push_bind(&post.responder)
                .push_bind(seq::to_sql(m.seq))
                .push_bind(m.t)
                .push_bind(m.x)
                .push_bind(m.y)
                .push_bind(m.z)
                .push_bind(m.heading)
                .push_bind(stairs_str(m.stairs))
                .push_bind(post.received_at)
                .push_bind(skipped.map(Skip::code));
        });
        query.build().execute(&mut *tx).await?;
    }
    Ok(admission)
}
