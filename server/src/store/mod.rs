//! The service's storage: every SQL statement, on the embedded SQLite file or on a shared
//! PostgreSQL, behind one [`Store`] whose functions are grouped by table family.
//!
//! One SQL text serves both backends: parameters are written `$1, $2, ...` (PostgreSQL's form,
//! which SQLite also takes), upserts as `ON CONFLICT ... DO UPDATE` (both), ids come back with
//! `RETURNING`. A statement's body is written once inside [`with_db!`], which compiles it for
//! each backend with that backend's own pool and row types, so there is no dynamic driver in
//! between. The schemas differ only in their DDL (`migrations/sqlite`, `migrations/postgres`).
//!
//! - [`messages`]: the acknowledged NavShoe messages, admitted and inserted by the group commit,
//!   read back for the trackers (replay, take-over, the feed from other servers) and the exports.
//! - [`estimates`]: the fused estimates the trackers write in batches; tracks and last positions.
//! - [`incidents`]: incidents and their responders.
//! - [`buildings`]: buildings, their priors (with the decoded-prior cache) and file assets.
//! - [`pointclouds`]: the clouds of a building, merged into its octree and reconstruction.
//! - [`tokens`], [`jobs`], [`events`]: stored API tokens, background jobs, incident events.
//! - [`leases`]: which server tracks which incident (PostgreSQL only: SQLite has one server).

pub mod buildings;
pub mod estimates;
pub mod events;
pub mod incidents;
pub mod jobs;
pub mod leases;
pub mod messages;
mod migrations;
pub mod pointclouds;
pub mod tokens;

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use sqlx::postgres::{PgConnectOptions, PgPool, PgPoolOptions};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous};

/// The pool of one backend.
#[derive(Clone, Debug)]
pub enum Db {
    Sqlite(SqlitePool),
    Postgres(PgPool),
}

/// The database the service stores in; cheap to clone (the pools are shared).
#[derive(Clone, Debug)]
pub struct Store {
    pub(crate) db: Db,
    /// SQLite: the connection for derived rows (the fused estimates, which a restart's replay
    /// writes again), which commits without a sync of its own (`open_sqlite_derived`).
    pub(crate) derived: Option<SqlitePool>,
}

/// Runs `$body` with `$pool` bound to the store's concrete pool: the same statement text and
/// code, compiled once per backend.
macro_rules! with_db {
    ($store:expr, $pool:ident => $body:expr) => {
        match &$store.db {
            $crate::store::Db::Sqlite($pool) => $body,
            $crate::store::Db::Postgres($pool) => $body,
        }
    };
}
pub(crate) use with_db;

/// `sqlx::FromRow` on both backends, the row read by `$body` (sqlx's derive needs its `macros`
/// feature, which builds a second SQLite and PostgreSQL driver for the compiler to run: minutes
/// of every build, for code this short).
macro_rules! from_row {
    ($name:ident, |$row:ident| $body:expr) => {
        impl<'r> sqlx::FromRow<'r, sqlx::sqlite::SqliteRow> for $name {
            fn from_row($row: &'r sqlx::sqlite::SqliteRow) -> sqlx::Result<Self> {
                use sqlx::Row as _;
                $body
            }
        }
        impl<'r> sqlx::FromRow<'r, sqlx::postgres::PgRow> for $name {
            fn from_row($row: &'r sqlx::postgres::PgRow) -> sqlx::Result<Self> {
                use sqlx::Row as _;
                $body
            }
        }
    };
}
pub(crate) use from_row;

/// A struct whose fields are the columns of the same names, read with [`from_row!`].
macro_rules! row_struct {
    (
        $(#[$attr:meta])*
        $vis:vis struct $name:ident { $($(#[$fattr:meta])* $fvis:vis $field:ident: $ty:ty),* $(,)? }
    ) => {
        $(#[$attr])*
        $vis struct $name { $($(#[$fattr])* $fvis $field: $ty),* }
        $crate::store::from_row!($name, |row| Ok(Self { $($field: row.try_get(stringify!($field))?),* }));
    };
}
pub(crate) use row_struct;

/// Where `database` points: a PostgreSQL URL, else a SQLite file.
#[derive(Clone, Debug, PartialEq)]
pub enum Location {
    Sqlite(std::path::PathBuf),
    Postgres(String),
}

impl Location {
    /// `postgres://...` or `postgresql://...` is a PostgreSQL server; `sqlite://PATH` or any
    /// other text is the path of a SQLite file.
    pub fn of(database: &Path) -> Location {
        let text = database.to_string_lossy();
        if text.starts_with("postgres://") || text.starts_with("postgresql://") {
            Location::Postgres(text.into_owned())
        } else if let Some(path) = text.strip_prefix("sqlite://") {
            Location::Sqlite(path.into())
        } else {
            Location::Sqlite(database.to_path_buf())
        }
    }
}

impl Store {
    /// Opens the database `database` names (creating a SQLite file and its folder if needed)
    /// and brings its schema up to date.
    pub async fn open(database: &Path) -> anyhow::Result<Store> {
        let (db, derived) = match Location::of(database) {
            Location::Sqlite(path) => {
                let pool = open_sqlite(&path).await?;
                (Db::Sqlite(pool), Some(open_sqlite_derived(&path).await?))
            }
            Location::Postgres(url) => (Db::Postgres(open_postgres(&url).await?), None),
        };
        Ok(Store { db, derived })
    }

    /// Whether several servers may share this database (PostgreSQL): incidents then go by lease.
    pub fn is_shared(&self) -> bool {
        matches!(self.db, Db::Postgres(_))
    }

    /// `sqlite` or `postgres`, for logs and benchmarks.
    pub fn backend(&self) -> &'static str {
        match self.db {
            Db::Sqlite(_) => "sqlite",
            Db::Postgres(_) => "postgres",
        }
    }

    pub async fn close(&self) {
        with_db!(self, pool => pool.close().await)
    }
}

/// Pages of write-ahead log after which a commit of the acknowledged messages copies it into the
/// database (a checkpoint, with a sync of the database file). The derived connection does that at
/// SQLite's default of 1,000 pages, every few seconds under load, off the path of a post; this
/// larger bound only keeps the log bounded when no estimates are written.
const MESSAGES_CHECKPOINT_PAGES: &str = "16000";

/// The SQLite file: WAL journal with `synchronous = FULL`, so a message is on disk when its
/// transaction commits, which is before the 2xx goes out.
pub async fn open_sqlite(path: &Path) -> anyhow::Result<SqlitePool> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("creating {}: {e}", dir.display()))?;
    }
    let options = SqliteConnectOptions::from_str(&format!("sqlite://{}", path.display()))?
        .create_if_missing(true)
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Full)
        .pragma("wal_autocheckpoint", MESSAGES_CHECKPOINT_PAGES)
        .foreign_keys(true)
        .busy_timeout(Duration::from_secs(10));
    let pool = SqlitePoolOptions::new()
        .max_connections(4)
        .connect_with(options)
        .await?;
    migrations::sqlite().run(&pool).await?;
    Ok(pool)
}

/// One connection to the same SQLite file for derived rows, with `synchronous = NORMAL`: in WAL
/// mode its commits are not synced by themselves (the next sync of a message commit covers them;
/// a power cut may lose the last ones, which the replay writes again), so the estimates written
/// four times a second take the write lock for a moment instead of a sync of the disk each, and
/// the acknowledged messages' commits wait for none of them. It also runs the checkpoints.
async fn open_sqlite_derived(path: &Path) -> anyhow::Result<SqlitePool> {
    let options = SqliteConnectOptions::from_str(&format!("sqlite://{}", path.display()))?
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Normal)
        .foreign_keys(true)
        .busy_timeout(Duration::from_secs(10));
    Ok(SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(options)
        .await?)
}

/// A PostgreSQL database (it must exist; the schema is created in it). PostgreSQL's default
/// `synchronous_commit = on` makes a commit durable before it returns, as SQLite's FULL does.
pub async fn open_postgres(url: &str) -> anyhow::Result<PgPool> {
    let options = PgConnectOptions::from_str(url).map_err(|e| anyhow::anyhow!("database URL: {e}"))?;
    let pool = PgPoolOptions::new()
        .max_connections(8)
        .acquire_timeout(Duration::from_secs(10))
        .connect_with(options)
        .await
        .map_err(|e| anyhow::anyhow!("connecting to PostgreSQL: {e}"))?;
    // Several servers may start at once: the migrator takes PostgreSQL's advisory lock.
    migrations::postgres().run(&pool).await?;
    Ok(pool)
}

/// Unix time in milliseconds, the server clock used for `received_at` and `last_message_at`.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

/// Whether an insert failed on a unique key (an id that is taken).
pub fn is_unique_violation(e: &sqlx::Error) -> bool {
    matches!(e, sqlx::Error::Database(d) if d.is_unique_violation())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_postgres_url_is_not_taken_for_a_file() {
        let of = |s: &str| Location::of(Path::new(s));
        assert_eq!(
            of("postgres://lantern@db/lantern"),
            Location::Postgres("postgres://lantern@db/lantern".into())
        );
        assert_eq!(
            of("postgresql:///lantern?host=/run/postgresql"),
            Location::Postgres("postgresql:///lantern?host=/run/postgresql".into())
        );
        assert_eq!(of("data/lantern.db"), Location::Sqlite("data/lantern.db".into()));
        assert_eq!(of("sqlite://data/x.db"), Location::Sqlite("data/x.db".into()));
    }
}
