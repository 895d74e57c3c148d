//! The schema's migrations (the files under `migrations/`), built into the binary so that a
//! server needs nothing beside it to create or upgrade its database.
//!
//! sqlx's `migrate!` would embed them too, but it comes with sqlx's macros, which build a second
//! SQLite and PostgreSQL driver for the compiler to run (minutes of every build). The lists below
//! are checked against the folders by a test, so a new file cannot be left out.

use sqlx::SqlStr;
use sqlx::migrate::{Migration, MigrationType, Migrator};

/// One migration: version, description (the file name's, as sqlx writes it), SQL.
type File = (i64, &'static str, &'static str);

const SQLITE: &[File] = &[
    (1, "init", include_str!("../../../migrations/sqlite/0001_init.sql")),
    (2, "tokens", include_str!("../../../migrations/sqlite/0002_tokens.sql")),
    (
        3,
        "seq order and skipped",
        include_str!("../../../migrations/sqlite/0003_seq_order_and_skipped.sql"),
    ),
    (
        4,
        "incident events",
        include_str!("../../../migrations/sqlite/0004_incident_events.sql"),
    ),
    (
        5,
        "pointclouds",
        include_str!("../../../migrations/sqlite/0005_pointclouds.sql"),
    ),
    (
        6,
        "job holders",
        include_str!("../../../migrations/sqlite/0006_job_holders.sql"),
    ),
];

const POSTGRES: &[File] = &[
    (1, "init", include_str!("../../../migrations/postgres/0001_init.sql")),
    (
        2,
        "pointclouds",
        include_str!("../../../migrations/postgres/0002_pointclouds.sql"),
    ),
    (
        3,
        "job holders",
        include_str!("../../../migrations/postgres/0003_job_holders.sql"),
    ),
];

pub fn sqlite() -> Migrator {
    migrator(SQLITE)
}

pub fn postgres() -> Migrator {
    migrator(POSTGRES)
}

/// The checksums are those `migrate!` computed (SHA-384 of the SQL), so databases made by
/// earlier builds upgrade as before.
fn migrator(files: &[File]) -> Migrator {
    Migrator::with_migrations(
        files
            .iter()
            .map(|&(version, description, sql)| {
                let no_tx = sql.starts_with("-- no-transaction");
                Migration::new(
                    version,
                    description.into(),
                    MigrationType::Simple,
                    SqlStr::from_static(sql),
                    no_tx,
                )
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every `NNNN_name.sql` of the folder, as (version, description) in order.
    fn folder(backend: &str) -> Vec<(i64, String)> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../migrations")
            .join(backend);
        let mut files: Vec<(i64, String)> = std::fs::read_dir(&dir)
            .expect("the migrations folder")
            .map(|e| e.expect("a folder entry").file_name().to_string_lossy().into_owned())
            .filter_map(|name| {
                let stem = name.strip_suffix(".sql")?;
                let (version, description) = stem.split_once('_')?;
                Some((version.parse().ok()?, description.replace('_', " ")))
            })
            .collect();
        files.sort();
        files
    }

    fn listed(files: &[File]) -> Vec<(i64, String)> {
        files.iter().map(|&(v, d, _)| (v, d.to_string())).collect()
    }

    #[test]
    fn every_migration_file_is_built_in() {
        assert_eq!(listed(SQLITE), folder("sqlite"));
        assert_eq!(listed(POSTGRES), folder("postgres"));
    }

    #[test]
    fn the_checksums_are_sha384_of_the_sql_as_migrate_made_them() {
        use sha2::{Digest, Sha384};
        let m = sqlite();
        let first = &m.migrations[0];
        assert_eq!(&*first.checksum, &Sha384::digest(SQLITE[0].2.as_bytes())[..]);
        assert!(m.migrations.iter().all(|m| !m.no_tx));
    }
}
