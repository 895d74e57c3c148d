//! The `incidents` and `responders` tables: an incident (its building, geo-reference and default
//! entry pose) and the responders registered in it.

use footslam::StartPose;

use super::{Store, now_ms, row_struct, with_db};

/// A responder of an incident, as the tracker and the viewer need it.
#[derive(Clone, Debug)]
pub struct ResponderMeta {
    pub incident: i64,
    pub id: String,
    pub callsign: String,
    pub team: String,
    pub grade: String,
    pub start: StartPose,
}

row_struct! {
    /// An incident as stored; `start` and `georef` are JSON text.
    #[derive(Clone, Debug)]
    pub struct IncidentRow {
        pub id: i64,
        pub name: String,
        pub building: Option<String>,
        pub start: String,
        pub georef: Option<String>,
        pub created_at: i64,
    }
}

row_struct! {
    struct ResponderRow {
        incident: i64,
        id: String,
        callsign: String,
        team: String,
        grade: String,
        start: String,
        created_at: i64,
    }
}

impl ResponderRow {
    fn meta(self) -> sqlx::Result<(ResponderMeta, i64)> {
        let start = serde_json::from_str(&self.start)
            .map_err(|e| sqlx::Error::Decode(format!("stored start pose of responder `{}`: {e}", self.id).into()))?;
        let meta = ResponderMeta {
            incident: self.incident,
            id: self.id,
            callsign: self.callsign,
            team: self.team,
            grade: self.grade,
            start,
        };
        Ok((meta, self.created_at))
    }
}

macro_rules! incident {
    () => {
        "SELECT id, name, building, start, georef, created_at FROM incidents"
    };
}
macro_rules! responder {
    () => {
        "SELECT incident, id, callsign, team, grade, start, created_at FROM responders"
    };
}

impl Store {
    pub async fn insert_incident(
        &self,
        name: &str,
        building: Option<&str>,
        start: &StartPose,
        georef: Option<&floorplan::GeoReference>,
    ) -> sqlx::Result<i64> {
        let start = serde_json::to_string(start).unwrap_or_default();
        let georef = georef.map(|g| serde_json::to_string(g).unwrap_or_default());
        let sql = "INSERT INTO incidents (name, building, start, georef, created_at) VALUES ($1, $2, $3, $4, $5) RETURNING id";
        with_db!(self, pool => {
            sqlx::query_scalar(sql)
                .bind(name)
                .bind(building)
                .bind(&start)
                .bind(&georef)
                .bind(now_ms())
                .fetch_one(pool)
                .await
        })
    }

    pub async fn incident(&self, id: i64) -> sqlx::Result<Option<IncidentRow>> {
        let sql = concat!(incident!(), " WHERE id = $1");
        with_db!(self, pool => sqlx::query_as(sql).bind(id).fetch_optional(pool).await)
    }

    pub async fn incidents(&self) -> sqlx::Result<Vec<IncidentRow>> {
        let sql = concat!(incident!(), " ORDER BY id");
        with_db!(self, pool => sqlx::query_as(sql).fetch_all(pool).await)
    }

    pub async fn incident_ids(&self) -> sqlx::Result<Vec<i64>> {
        with_db!(self, pool => sqlx::query_scalar("SELECT id FROM incidents ORDER BY id").fetch_all(pool).await)
    }

    pub async fn incident_exists(&self, id: i64) -> sqlx::Result<bool> {
        let found: Option<i64> = with_db!(self, pool => {
            sqlx::query_scalar("SELECT id FROM incidents WHERE id = $1").bind(id).fetch_optional(pool).await?
        });
        Ok(found.is_some())
    }

    /// The incident's geo-reference, else its building's (JSON text); `None` for neither.
    pub async fn georef(&self, incident: i64) -> sqlx::Result<Option<floorplan::GeoReference>> {
        let sql =
            "SELECT i.georef, b.georef FROM incidents i LEFT JOIN buildings b ON b.id = i.building WHERE i.id = $1";
        let row: Option<(Option<String>, Option<String>)> =
            with_db!(self, pool => sqlx::query_as(sql).bind(incident).fetch_optional(pool).await?);
        let text = row.and_then(|(own, building)| own.or(building));
        Ok(text.and_then(|t| serde_json::from_str(&t).ok()))
    }

    /// Stores a responder; a unique violation means it exists.
    pub async fn insert_responder(&self, meta: &ResponderMeta) -> sqlx::Result<()> {
        let sql = "INSERT INTO responders (incident, id, callsign, team, grade, start, created_at) \
                   VALUES ($1, $2, $3, $4, $5, $6, $7)";
        let start = serde_json::to_string(&meta.start).unwrap_or_default();
        with_db!(self, pool => {
            sqlx::query(sql)
                .bind(meta.incident)
                .bind(&meta.id)
                .bind(&meta.callsign)
                .bind(&meta.team)
                .bind(&meta.grade)
                .bind(&start)
                .bind(now_ms())
                .execute(pool)
                .await?;
        });
        Ok(())
    }

    pub async fn responder(&self, incident: i64, id: &str) -> sqlx::Result<Option<ResponderMeta>> {
        let sql = concat!(responder!(), " WHERE incident = $1 AND id = $2");
        let row: Option<ResponderRow> =
            with_db!(self, pool => sqlx::query_as(sql).bind(incident).bind(id).fetch_optional(pool).await?);
        row.map(|r| r.meta().map(|(m, _)| m)).transpose()
    }

    /// The responders of one incident (by id), or of all (by incident, id).
    pub async fn responders(&self, incident: Option<i64>) -> sqlx::Result<Vec<ResponderMeta>> {
        Ok(self
            .responders_since(incident)
            .await?
            .into_iter()
            .map(|(m, _)| m)
            .collect())
    }

    /// As [`Store::responders`], each with the unix ms it was registered at.
    pub async fn responders_since(&self, incident: Option<i64>) -> sqlx::Result<Vec<(ResponderMeta, i64)>> {
        let rows: Vec<ResponderRow> = match incident {
            Some(i) => {
                let sql = concat!(responder!(), " WHERE incident = $1 ORDER BY id");
                with_db!(self, pool => sqlx::query_as(sql).bind(i).fetch_all(pool).await?)
            }
            None => {
                let sql = concat!(responder!(), " ORDER BY incident, id");
                with_db!(self, pool => sqlx::query_as(sql).fetch_all(pool).await?)
            }
        };
        rows.into_iter().map(ResponderRow::meta).collect()
    }
}
