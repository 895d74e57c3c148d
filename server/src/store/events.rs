//! The `incident_events` table: events a commander must acknowledge (the no-motion alarm), at
//! most one open per responder and kind.

use super::{Store, now_ms, row_struct, with_db};

row_struct! {
    /// One stored event with its responder's callsign.
    #[derive(Clone, Debug, PartialEq)]
    pub struct EventRow {
        pub id: i64,
        pub incident: i64,
        pub responder: String,
        pub callsign: Option<String>,
        pub kind: String,
        pub at: i64,
        pub still_s: f64,
        pub x: f64,
        pub y: f64,
        pub z: f64,
        pub level: i32,
        pub raised_by: String,
        pub acknowledged_at: Option<i64>,
        pub acknowledged_by: Option<String>,
    }
}

/// A new event's fields.
pub struct NewEvent<'a> {
    pub incident: i64,
    pub responder: &'a str,
    pub kind: &'a str,
    pub still_s: f64,
    pub position: [f64; 3],
    pub level: i32,
    pub raised_by: &'a str,
}

macro_rules! select {
    () => {
        "SELECT e.id, e.incident, e.responder, r.callsign, e.kind, e.at, e.still_s, e.x, e.y, e.z, e.level, \
                      e.raised_by, e.acknowledged_at, e.acknowledged_by FROM incident_events e \
                      LEFT JOIN responders r ON r.incident = e.incident AND r.id = e.responder"
    };
}

impl Store {
    /// Raises an event unless one of its kind is open for the responder: the event's id and
    /// whether it is new.
    pub async fn raise_event(&self, new: &NewEvent<'_>) -> sqlx::Result<(i64, bool)> {
        let open = "SELECT id FROM incident_events WHERE incident = $1 AND responder = $2 AND kind = $3 \
                    AND acknowledged_at IS NULL";
        let insert = "INSERT INTO incident_events (incident, responder, kind, at, still_s, x, y, z, level, raised_by) \
                      VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10) RETURNING id";
        let [x, y, z] = new.position;
        with_db!(self, pool => {
            let mut tx = pool.begin().await?;
            let found: Option<i64> = sqlx::query_scalar(open)
                .bind(new.incident)
                .bind(new.responder)
                .bind(new.kind)
                .fetch_optional(&mut *tx)
                .await?;
            let raised = match found {
                Some(id) => (id, false),
                None => {
                    let id: i64 = sqlx::query_scalar(insert)
                        .bind(new.incident)
                        .bind(new.responder)
                        .bind(new.kind)
                        .bind(now_ms())
                        .bind(new.still_s)
                        .bind(x)
                        .bind(y)
                        .bind(z)
                        .bind(new.level)
                        .bind(new.raised_by)
                        .fetch_one(&mut *tx)
                        .await?;
                    (id, true)
                }
            };
            tx.commit().await?;
            Ok(raised)
        })
    }

    /// Acknowledges an open event; whether it was open.
    pub async fn acknowledge_event(&self, incident: i64, event: i64, by: &str) -> sqlx::Result<bool> {
        let sql = "UPDATE incident_events SET acknowledged_at = $1, acknowledged_by = $2 \
                   WHERE incident = $3 AND id = $4 AND acknowledged_at IS NULL";
        let changed = with_db!(self, pool => {
            sqlx::query(sql)
                .bind(now_ms())
                .bind(by)
                .bind(incident)
                .bind(event)
                .execute(pool)
                .await?
                .rows_affected()
        });
        Ok(changed > 0)
    }

    pub async fn event(&self, incident: i64, event: i64) -> sqlx::Result<Option<EventRow>> {
        let sql = concat!(select!(), " WHERE e.incident = $1 AND e.id = $2");
        with_db!(self, pool => sqlx::query_as(sql).bind(incident).bind(event).fetch_optional(pool).await)
    }

    /// Every event of an incident, oldest first.
    pub async fn events(&self, incident: i64) -> sqlx::Result<Vec<EventRow>> {
        let sql = concat!(select!(), " WHERE e.incident = $1 ORDER BY e.id");
        with_db!(self, pool => sqlx::query_as(sql).bind(incident).fetch_all(pool).await)
    }
}
