//! The `estimates` table: the fused real-time estimate after each fused message, written by
//! the trackers' batched writer and read for trails, exports, CoT and the servers that follow
//! an incident tracked elsewhere. Estimates are derived data: a tracker rebuilt from the
//! messages writes the same rows again.

use std::collections::HashSet;

use super::{Store, from_row, row_struct, with_db};
use crate::position::{Fix, TrackPoint};
use crate::seq;

/// One estimate on its way to the table.
pub struct EstimateRow {
    pub incident: i64,
    pub responder: String,
    /// `received_at` of the message it fused.
    pub at: i64,
    pub estimate: footslam::Estimate,
}

row_struct! {
    struct Row {
        responder: String,
        seq: i64,
        at: i64,
        t: f64,
        x: f64,
        y: f64,
        z: f64,
        level: i32,
        heading: f64,
        radius95: f64,
        converged: bool,
    }
}

impl Row {
    fn point(self) -> TrackPoint {
        TrackPoint {
            responder: self.responder,
            seq: seq::from_sql(self.seq),
            at: self.at,
            fix: Fix {
                t: self.t,
                x: self.x,
                y: self.y,
                z: self.z,
                level: self.level,
                heading: self.heading,
                radius95: self.radius95,
                converged: self.converged,
            },
        }
    }
}

/// A responder's last estimate with the names a CoT report carries.
struct LastRow {
    row: Row,
    callsign: String,
    team: String,
}

from_row!(LastRow, |row| Ok(Self {
    row: sqlx::FromRow::from_row(row)?,
    callsign: row.try_get("callsign")?,
    team: row.try_get("team")?,
}));

/// The last stored position of a responder, for Cursor on Target.
pub struct LastPosition {
    pub point: TrackPoint,
    pub callsign: String,
    pub team: String,
}

macro_rules! columns {
    () => {
        "responder, seq, at, t, x, y, z, level, heading, radius95, converged"
    };
}

impl Store {
    /// Stores a batch of estimates in one transaction; a seq stored before is replaced.
    pub async fn insert_estimates(&self, batch: &[EstimateRow]) -> sqlx::Result<()> {
        // One row per key: an upsert may not touch a row twice in one statement (PostgreSQL).
        let mut seen = HashSet::new();
        let mut rows: Vec<&EstimateRow> = batch
            .iter()
            .rev()
            .filter(|r| seen.insert((r.incident, r.responder.as_str(), r.estimate.seq)))
            .collect();
        rows.reverse();
        let derived = self.derived.as_ref().map(|pool| Store {
            db: super::Db::Sqlite(pool.clone()),
            derived: None,
        });
        with_db!(derived.as_ref().unwrap_or(self), pool => {
            let mut tx = pool.begin().await?;
            // 12 columns per row; SQLite allows 32766 bound values per statement.
            for chunk in rows.chunks(1000) {
                let mut query = sqlx::QueryBuilder::new(
                    "INSERT INTO estimates (incident, responder, seq, at, t, x, y, z, level, heading, radius95, converged) ",
                );
                query.push_values(chunk, |mut b, row| {
                    let e = &row.estimate;
                    b.push_bind(row.incident)
                        .push_bind(&row.responder)
                        .push_bind(seq::to_sql(e.seq))
                        .push_bind(row.at)
                        .push_bind(e.t)
                        .push_bind(e.x)
                        .push_bind(e.y)
                        .push_bind(e.z)
                        .push_bind(e.level)
                        .push_bind(e.heading)
                        .push_bind(e.radius95)
                        .push_bind(e.converged);
                });
                query.push(
                    " ON CONFLICT (incident, responder, seq) DO UPDATE SET at = excluded.at, t = excluded.t, \
                     x = excluded.x, y = excluded.y, z = excluded.z, level = excluded.level, heading = excluded.heading, \
                     radius95 = excluded.radius95, converged = excluded.converged",
                );
                query.build().execute(&mut *tx).await?;
            }
            tx.commit().await
        })
    }

    /// Stored estimates of an incident with `from <= at <= to` (unix ms), by responder then seq.
    pub async fn tracks(&self, incident: i64, from: Option<i64>, to: Option<i64>) -> sqlx::Result<Vec<TrackPoint>> {
        let sql = concat!(
            "SELECT ",
            columns!(),
            " FROM estimates WHERE incident = $1 AND at >= $2 AND at <= $3 ORDER BY responder, seq"
        );
        let rows: Vec<Row> = with_db!(self, pool => {
            sqlx::query_as(sql)
                .bind(incident)
                .bind(from.unwrap_or(i64::MIN))
                .bind(to.unwrap_or(i64::MAX))
                .fetch_all(pool)
                .await?
        });
        Ok(rows.into_iter().map(Row::point).collect())
    }

    /// A responder's estimates after seq `after`, oldest first, at most `limit`; with `None`
    /// the last `limit` (a follower's first look).
    pub async fn estimates_after(
        &self,
        incident: i64,
        responder: &str,
        after: Option<u64>,
        limit: i64,
    ) -> sqlx::Result<Vec<TrackPoint>> {
        let rows: Vec<Row> = match after {
            Some(u64::MAX) => Vec::new(),
            Some(after) => {
                let sql = concat!(
                    "SELECT ",
                    columns!(),
                    " FROM estimates WHERE incident = $1 AND responder = $2 AND seq > $3
                     ORDER BY seq LIMIT $4"
                );
                with_db!(self, pool => {
                    sqlx::query_as(sql)
                        .bind(incident)
                        .bind(responder)
                        .bind(seq::to_sql(after))
                        .bind(limit)
                        .fetch_all(pool)
                        .await?
                })
            }
            None => {
                let sql = concat!(
                    "SELECT ",
                    columns!(),
                    " FROM estimates WHERE incident = $1 AND responder = $2 ORDER BY seq DESC LIMIT $3"
                );
                let mut rows: Vec<Row> = with_db!(self, pool => {
                    sqlx::query_as(sql).bind(incident).bind(responder).bind(limit).fetch_all(pool).await?
                });
                rows.reverse();
                rows
            }
        };
        Ok(rows.into_iter().map(Row::point).collect())
    }

    /// The last stored estimate of every responder of an incident, by responder.
    pub async fn last_positions(&self, incident: i64) -> sqlx::Result<Vec<LastPosition>> {
        let sql = "SELECT e.responder, e.seq, e.at, e.t, e.x, e.y, e.z, e.level, e.heading, e.radius95, e.converged,
                    r.callsign, r.team
             FROM estimates e JOIN responders r ON r.incident = e.incident AND r.id = e.responder
             WHERE e.incident = $1
               AND e.seq = (SELECT MAX(seq) FROM estimates WHERE incident = e.incident AND responder = e.responder)
             ORDER BY e.responder";
        let rows: Vec<LastRow> = with_db!(self, pool => sqlx::query_as(sql).bind(incident).fetch_all(pool).await?);
        Ok(rows
            .into_iter()
            .map(|r| LastPosition {
                point: r.row.point(),
                callsign: r.callsign,
                team: r.team,
            })
            .collect())
    }
}
