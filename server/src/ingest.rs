//! `POST /api/v1/incidents/{incident}/responders/{responder}/messages`: one NavShoe message or a
//! batch (a unit catching up after a radio gap).
//!
//! Steps: check the token may post for this responder; parse and validate every message (the
//! engine's field rules, naming the message and the field); commit the new ones to SQLite in one
//! transaction (the primary key makes a repeated seq a duplicate, not an error; posts arriving
//! together share one transaction, `crate::commit`); only then hand them, in seq order, to the
//! responder's tracker and answer 200.

use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::{Path, State};
use footslam::{InputError, NavShoeMessage, Stairs};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sqlx::Row;

use crate::auth::Caller;
use crate::db::now_ms;
use crate::error::{ApiError, ApiResult};
use crate::registry::{self, stairs_str};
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
    /// Messages stored now.
    pub accepted: usize,
    /// Messages whose seq was already stored (a retry after a lost acknowledgement).
    pub duplicates: usize,
    /// Highest seq stored for this responder.
    pub last_seq: Option<u64>,
}

#[utoipa::path(post, path = "/api/v1/incidents/{incident}/responders/{responder}/messages", tag = "ingest",
    params(("incident" = i64, Path), ("responder" = String, Path)),
    request_body(content = String, description = "one NavShoe message object or an array of them", content_type = "application/json"),
    responses((status = 200, body = IngestReply), (status = 400, description = "malformed or invalid message, naming the field"),
        (status = 403, description = "token not allowed to post for this responder"), (status = 404, description = "no such responder")))]
pub async fn post_messages(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    Path((incident, responder)): Path<(i64, String)>,
    body: Bytes,
) -> ApiResult<Json<IngestReply>> {
    caller.require_poster(incident, &responder)?;
    let messages = parse(&body, app.config.limits.batch_messages)?;
    // A running tracker means the responder exists: no database read on the common path.
    let tracker = match app.trackers.get(incident, &responder) {
        Some(tracker) => tracker,
        None => registry::tracker(&app, &registry::responder(&app, incident, &responder).await?).await?,
    };

    // Commit, then enqueue, under the responder's lock: the tracker sees commit order.
    let lock = app.ingest_lock(incident, &responder);
    let _held = lock.lock().await;
    let received_at = now_ms();
    let total = messages.len();
    let (mut accepted, last_seq) = app.committer.store(incident, &responder, messages, received_at).await?;
    accepted.sort_by_key(|m| m.message.seq);
    let reply = IngestReply {
        accepted: accepted.len(),
        duplicates: total - accepted.len(),
        last_seq,
    };
    metrics::counter!("lantern_messages_total").increment(accepted.len() as u64);
    metrics::counter!("lantern_messages_duplicate_total").increment(reply.duplicates as u64);
    if !accepted.is_empty() {
        tracker
            .send(Command::Fuse(accepted))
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

/// Inserts the messages in the caller's transaction (`crate::commit` commits it); returns those
/// that were new (a stored seq is ignored) and the highest seq stored for the responder.
pub async fn insert(
    tx: &mut sqlx::SqliteConnection,
    incident: i64,
    responder: &str,
    messages: &[NavShoeMessage],
    received_at: i64,
) -> sqlx::Result<(Vec<StoredMessage>, Option<u64>)> {
    let mut new_seqs = std::collections::HashSet::new();
    // 10 values per row; SQLite allows 32766 bound values per statement.
    for chunk in messages.chunks(1000) {
        let mut query = sqlx::QueryBuilder::new(
            "INSERT OR IGNORE INTO messages (incident, responder, seq, t, x, y, z, heading, stairs, received_at) ",
        );
        query.push_values(chunk, |mut b, m| {
            b.push_bind(incident)
                .push_bind(responder)
                .push_bind(m.seq as i64)
                .push_bind(m.t)
                .push_bind(m.x)
                .push_bind(m.y)
                .push_bind(m.z)
                .push_bind(m.heading)
                .push_bind(stairs_str(m.stairs))
                .push_bind(received_at);
        });
        query.push(" RETURNING seq");
        for row in query.build().fetch_all(&mut *tx).await? {
            new_seqs.insert(row.get::<i64, _>(0) as u64);
        }
    }
    let last_seq = sqlx::query("SELECT MAX(seq) FROM messages WHERE incident = ? AND responder = ?")
        .bind(incident)
        .bind(responder)
        .fetch_one(&mut *tx)
        .await?
        .get::<Option<i64>, _>(0)
        .map(|s| s as u64);
    // A seq repeated inside one batch is stored once and fused once.
    let mut accepted: Vec<StoredMessage> = Vec::with_capacity(new_seqs.len());
    for m in messages {
        if new_seqs.remove(&m.seq) {
            accepted.push(StoredMessage {
                message: m.clone(),
                received_at,
            });
        }
    }
    Ok((accepted, last_seq))
}
