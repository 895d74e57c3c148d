//! The `buildings`, `priors` and `assets` tables: floor plans as uploaded, their prior maps (blobs
//! in the prior crate's format, decoded once into [`PriorCache`]) and the files on disk that
//! belong to a building (uploaded point clouds, Potree octrees).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use footslam::{Levels, PriorMap};

use super::{Store, now_ms, row_struct, with_db};

row_struct! {
    /// A building as stored; `levels` and `georef` are JSON text.
    #[derive(Clone, Debug)]
    pub struct BuildingRow {
        pub id: String,
        pub name: String,
        pub plan: String,
        pub levels: String,
        pub georef: Option<String>,
    }
}

macro_rules! building {
    () => {
        "SELECT id, name, plan, levels, georef FROM buildings"
    };
}

fn decode(what: String) -> sqlx::Error {
    sqlx::Error::Decode(what.into())
}

impl Store {
    /// Stores a building with its plan text; a unique violation means the id is taken.
    pub async fn insert_building(&self, id: &str, plan: &floorplan::FloorPlan, text: &str) -> sqlx::Result<()> {
        let levels = serde_json::to_string(&plan.levels).map_err(|e| decode(e.to_string()))?;
        let georef = plan
            .georef
            .as_ref()
            .map(|g| serde_json::to_string(g).unwrap_or_default());
        let sql = "INSERT INTO buildings (id, name, plan, levels, georef, created_at) VALUES ($1, $2, $3, $4, $5, $6)";
        with_db!(self, pool => {
            sqlx::query(sql)
                .bind(id)
                .bind(&plan.name)
                .bind(text)
                .bind(&levels)
                .bind(&georef)
                .bind(now_ms())
                .execute(pool)
                .await?;
        });
        Ok(())
    }

    pub async fn building(&self, id: &str) -> sqlx::Result<Option<BuildingRow>> {
        let sql = concat!(building!(), " WHERE id = $1");
        with_db!(self, pool => sqlx::query_as(sql).bind(id).fetch_optional(pool).await)
    }

    pub async fn buildings(&self) -> sqlx::Result<Vec<BuildingRow>> {
        let sql = concat!(building!(), " ORDER BY id");
        with_db!(self, pool => sqlx::query_as(sql).fetch_all(pool).await)
    }

    /// The kinds of prior a building has (`plan`, ...), sorted.
    pub async fn prior_kinds(&self, building: &str) -> sqlx::Result<Vec<String>> {
        let sql = "SELECT kind FROM priors WHERE building = $1 ORDER BY kind";
        with_db!(self, pool => sqlx::query_scalar(sql).bind(building).fetch_all(pool).await)
    }

    /// The building's own prior, if it is built: its kind (`plan` for a plan as uploaded, `scan`
    /// for one reconstructed from the building's scan) and its blob.
    pub async fn building_prior(&self, building: &str) -> sqlx::Result<Option<(String, Vec<u8>)>> {
        let sql =
            "SELECT kind, data FROM priors WHERE building = $1 AND kind IN ('plan', 'scan') ORDER BY kind LIMIT 1";
        with_db!(self, pool => sqlx::query_as(sql).bind(building).fetch_optional(pool).await)
    }

    /// A prior blob of a building, if it is built.
    pub async fn prior_data(&self, building: &str, kind: &str) -> sqlx::Result<Option<Vec<u8>>> {
        let sql = "SELECT data FROM priors WHERE building = $1 AND kind = $2";
        with_db!(self, pool => sqlx::query_scalar(sql).bind(building).bind(kind).fetch_optional(pool).await)
    }

    /// Stores (or replaces) a prior blob.
    pub async fn put_prior(&self, building: &str, kind: &str, data: &[u8]) -> sqlx::Result<()> {
        let sql = "INSERT INTO priors (building, kind, data, created_at) VALUES ($1, $2, $3, $4)
                   ON CONFLICT (building, kind) DO UPDATE SET data = excluded.data, created_at = excluded.created_at";
        with_db!(self, pool => {
            sqlx::query(sql).bind(building).bind(kind).bind(data).bind(now_ms()).execute(pool).await?;
        });
        Ok(())
    }

    /// Records (or replaces) a file of a building.
    pub async fn put_asset(&self, building: &str, name: &str, path: &std::path::Path, bytes: u64) -> sqlx::Result<()> {
        let sql = "INSERT INTO assets (building, name, path, bytes, created_at) VALUES ($1, $2, $3, $4, $5)
                   ON CONFLICT (building, name) DO UPDATE SET path = excluded.path, bytes = excluded.bytes,
                   created_at = excluded.created_at";
        let bytes = i64::try_from(bytes).unwrap_or(i64::MAX);
        with_db!(self, pool => {
            sqlx::query(sql)
                .bind(building)
                .bind(name)
                .bind(path.display().to_string())
                .bind(bytes)
                .bind(now_ms())
                .execute(pool)
                .await?;
        });
        Ok(())
    }

    pub async fn has_asset(&self, building: &str, name: &str) -> sqlx::Result<bool> {
        let sql = "SELECT name FROM assets WHERE building = $1 AND name = $2";
        let found: Option<String> =
            with_db!(self, pool => sqlx::query_scalar(sql).bind(building).bind(name).fetch_optional(pool).await?);
        Ok(found.is_some())
    }

    /// The building's levels as stored with its plan, for the filter; `None` without a building
    /// or levels.
    pub async fn building_levels(&self, building: &str) -> sqlx::Result<Option<Levels>> {
        let sql = "SELECT levels FROM buildings WHERE id = $1";
        let text: Option<String> =
            with_db!(self, pool => sqlx::query_scalar(sql).bind(building).fetch_optional(pool).await?);
        let Some(text) = text else { return Ok(None) };
        let plan: Vec<floorplan::Level> =
            serde_json::from_str(&text).map_err(|e| decode(format!("stored levels of building `{building}`: {e}")))?;
        if plan.is_empty() {
            return Ok(None);
        }
        let levels = plan
            .iter()
            .map(|l| footslam::Level {
                level: l.level,
                elevation: l.elevation,
                height: l.height,
            })
            .collect();
        Levels::new(levels)
            .map(Some)
            .map_err(|e| decode(format!("levels of building `{building}`: {e}")))
    }
}

/// Where a building's prior came from, which picks the filter's profile (config/filter.toml).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PriorKind {
    /// Built from a floor plan as uploaded.
    Plan,
    /// Built from the plan reconstructed from the building's scan.
    Scan,
}

impl PriorKind {
    /// The name in the `priors` table and in the filter profiles.
    pub fn name(self) -> &'static str {
        match self {
            PriorKind::Plan => "plan",
            PriorKind::Scan => "scan",
        }
    }
}

/// A building's decoded prior and its kind.
#[derive(Clone, Debug)]
pub struct BuildingPrior {
    pub map: Arc<PriorMap>,
    pub kind: PriorKind,
}

/// Decoded priors of buildings, read once from the store. A building without a prior is not
/// remembered: its prior may be built meanwhile (here or by another server).
#[derive(Default)]
pub struct PriorCache {
    by_building: Mutex<HashMap<String, BuildingPrior>>,
}

impl PriorCache {
    pub fn forget(&self, building: &str) {
        self.by_building.lock().expect("prior cache lock").remove(building);
    }

    pub async fn get(&self, store: &Store, building: &str) -> sqlx::Result<Option<BuildingPrior>> {
        if let Some(cached) = self.by_building.lock().expect("prior cache lock").get(building) {
            return Ok(Some(cached.clone()));
        }
        let Some((kind, bytes)) = store.building_prior(building).await? else {
            return Ok(None);
        };
        let kind = if kind == PriorKind::Scan.name() {
            PriorKind::Scan
        } else {
            PriorKind::Plan
        };
        let file = prior::format::read_prior(&bytes)
            .map_err(|e| decode(format!("stored prior of building `{building}`: {e}")))?;
        let prior = BuildingPrior {
            map: Arc::new(file.map),
            kind,
        };
        self.by_building
            .lock()
            .expect("prior cache lock")
            .insert(building.to_string(), prior.clone());
        Ok(Some(prior))
    }
}
