//! The `incident_leases` table (PostgreSQL): which server tracks which incident. A lease names
//! its holder and expires unless renewed; an expired lease is taken by the next server that
//! asks. Times are the database's clock, so the servers' clocks need not agree.
//!
//! On SQLite there is one server, which holds every incident: no table, no statement.

use super::{Db, Store};

/// Milliseconds since the epoch on the database's clock.
macro_rules! db_now_ms {
    () => {
        "(EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::BIGINT"
    };
}

impl Store {
    /// The database's clock in milliseconds since the epoch (the server's own on SQLite, which
    /// has one server): the clock the leases and the jobs' expiries are read on.
    pub async fn clock_ms(&self) -> sqlx::Result<i64> {
        let Db::Postgres(pool) = &self.db else {
            return Ok(super::now_ms());
        };
        sqlx::query_scalar(concat!("SELECT ", db_now_ms!()))
            .fetch_one(pool)
            .await
    }

    /// Takes or renews `holder`'s lease of `incident` for `ttl_ms`: true if `holder` holds it now
    /// (it was free, expired, or already its own).
    pub async fn hold_lease(&self, incident: i64, holder: &str, ttl_ms: i64) -> sqlx::Result<bool> {
        let Db::Postgres(pool) = &self.db else { return Ok(true) };
        let sql = concat!(
            "INSERT INTO incident_leases (incident, holder, expires_at) VALUES ($1, $2, ",
            db_now_ms!(),
            " + $3)
             ON CONFLICT (incident) DO UPDATE SET holder = excluded.holder, expires_at = excluded.expires_at
             WHERE incident_leases.holder = excluded.holder OR incident_leases.expires_at < ",
            db_now_ms!(),
            "
             RETURNING holder"
        );
        let held: Option<String> = sqlx::query_scalar(sql)
            .bind(incident)
            .bind(holder)
            .bind(ttl_ms)
            .fetch_optional(pool)
            .await?;
        Ok(held.is_some())
    }

    /// Gives up every lease of `holder` (at shutdown: the others take over at once).
    pub async fn release_leases(&self, holder: &str) -> sqlx::Result<()> {
        let Db::Postgres(pool) = &self.db else { return Ok(()) };
        sqlx::query("DELETE FROM incident_leases WHERE holder = $1")
            .bind(holder)
            .execute(pool)
            .await?;
        Ok(())
    }

    /// The holder of an incident's lease while it is not expired.
    pub async fn lease_holder(&self, incident: i64) -> sqlx::Result<Option<String>> {
        let Db::Postgres(pool) = &self.db else { return Ok(None) };
        let sql = concat!(
            "SELECT holder FROM incident_leases WHERE incident = $1 AND expires_at >= ",
            db_now_ms!()
        );
        sqlx::query_scalar(sql).bind(incident).fetch_optional(pool).await
    }
}
