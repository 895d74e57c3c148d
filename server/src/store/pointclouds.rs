//! The `pointclouds` table: every cloud a building keeps (an aerial envelope, indoor scans,
//! stereo sequences), with its source, how its file is read, its geo-reference and its own
//! transform, and `buildings.plan_from`, which says whether the plan is reconstructed from them.
//!
//! A cloud is `checking` from its upload until its file has been read whole; only `ready` clouds
//! go into the merged cloud, so a file that turns out bad never disturbs the others.

use super::{Store, now_ms, row_struct, with_db};

row_struct! {
    /// A cloud as stored; `georef` and `transform` are JSON text.
    #[derive(Clone, Debug)]
    pub struct PointCloudRow {
        pub id: i64,
        pub building: String,
        pub source: String,
        pub format: String,
        pub scale: f64,
        pub up: String,
        pub georef: Option<String>,
        pub transform: String,
        pub path: String,
        pub bytes: i64,
        pub points: Option<i64>,
        pub state: String,
        pub is_default: bool,
        pub created_at: i64,
        pub updated_at: i64,
    }
}

/// What an upload says about a cloud.
#[derive(Clone, Debug)]
pub struct NewPointCloud {
    pub building: String,
    pub source: String,
    pub format: String,
    pub scale: f64,
    pub up: String,
    pub georef: Option<String>,
    pub transform: String,
    pub path: String,
    pub bytes: u64,
}

macro_rules! cloud {
    () => {
        "SELECT id, building, source, format, scale, up, georef, transform, path, bytes, points, state, is_default,
                created_at, updated_at FROM pointclouds"
    };
}

fn bytes_sql(bytes: u64) -> i64 {
    i64::try_from(bytes).unwrap_or(i64::MAX)
}

impl Store {
    /// Records an uploaded cloud as `checking`; its id.
    pub async fn insert_pointcloud(&self, cloud: &NewPointCloud, is_default: bool) -> sqlx::Result<i64> {
        let sql = "INSERT INTO pointclouds (building, source, format, scale, up, georef, transform, path, bytes,
                   points, state, is_default, created_at, updated_at)
                   VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, NULL, 'checking', $10, $11, $11) RETURNING id";
        let now = now_ms();
        with_db!(self, pool => {
            sqlx::query_scalar(sql)
                .bind(&cloud.building)
                .bind(&cloud.source)
                .bind(&cloud.format)
                .bind(cloud.scale)
                .bind(&cloud.up)
                .bind(&cloud.georef)
                .bind(&cloud.transform)
                .bind(&cloud.path)
                .bind(bytes_sql(cloud.bytes))
                .bind(is_default)
                .bind(now)
                .fetch_one(pool)
                .await
        })
    }

    /// The building's clouds, oldest first (`ready` and `checking`).
    pub async fn pointclouds(&self, building: &str) -> sqlx::Result<Vec<PointCloudRow>> {
        let sql = concat!(cloud!(), " WHERE building = $1 ORDER BY id");
        with_db!(self, pool => sqlx::query_as(sql).bind(building).fetch_all(pool).await)
    }

    pub async fn pointcloud(&self, building: &str, id: i64) -> sqlx::Result<Option<PointCloudRow>> {
        let sql = concat!(cloud!(), " WHERE building = $1 AND id = $2");
        with_db!(self, pool => sqlx::query_as(sql).bind(building).bind(id).fetch_optional(pool).await)
    }

    /// The cloud `PUT .../pointcloud` replaces: the one marked default, else the oldest.
    pub async fn default_pointcloud(&self, building: &str) -> sqlx::Result<Option<PointCloudRow>> {
        let sql = concat!(cloud!(), " WHERE building = $1 ORDER BY is_default DESC, id LIMIT 1");
        with_db!(self, pool => sqlx::query_as(sql).bind(building).fetch_optional(pool).await)
    }

    /// A `checking` cloud whose file was read whole: `ready`, with its point count.
    pub async fn pointcloud_ready(&self, id: i64, points: u64) -> sqlx::Result<()> {
        let sql = "UPDATE pointclouds SET state = 'ready', points = $2, updated_at = $3 WHERE id = $1";
        with_db!(self, pool => {
            sqlx::query(sql).bind(id).bind(bytes_sql(points)).bind(now_ms()).execute(pool).await?;
        });
        Ok(())
    }

    /// Puts a new file (already read whole) and its description in place of cloud `id`; it
    /// keeps its id, its default mark and its creation time. Whether the row was there.
    pub async fn replace_pointcloud(&self, id: i64, cloud: &NewPointCloud, points: u64) -> sqlx::Result<bool> {
        let sql = "UPDATE pointclouds SET source = $2, format = $3, scale = $4, up = $5, georef = $6, transform = $7,
                   path = $8, bytes = $9, points = $10, state = 'ready', updated_at = $11
                   WHERE id = $1 AND building = $12";
        let done = with_db!(self, pool => {
            sqlx::query(sql)
                .bind(id)
                .bind(&cloud.source)
                .bind(&cloud.format)
                .bind(cloud.scale)
                .bind(&cloud.up)
                .bind(&cloud.georef)
                .bind(&cloud.transform)
                .bind(&cloud.path)
                .bind(bytes_sql(cloud.bytes))
                .bind(bytes_sql(points))
                .bind(now_ms())
                .bind(&cloud.building)
                .execute(pool)
                .await?
                .rows_affected()
        });
        Ok(done == 1)
    }

    /// Removes cloud `id` of the building; whether it was there.
    pub async fn delete_pointcloud(&self, building: &str, id: i64) -> sqlx::Result<bool> {
        let sql = "DELETE FROM pointclouds WHERE building = $1 AND id = $2";
        let done = with_db!(self, pool => {
            sqlx::query(sql).bind(building).bind(id).execute(pool).await?.rows_affected()
        });
        Ok(done == 1)
    }

    /// `upload` for a plan posted, `pointclouds` for one reconstructed from the building's clouds.
    pub async fn plan_from(&self, building: &str) -> sqlx::Result<Option<String>> {
        let sql = "SELECT plan_from FROM buildings WHERE id = $1";
        with_db!(self, pool => sqlx::query_scalar(sql).bind(building).fetch_optional(pool).await)
    }

    /// Puts a plan reconstructed from the building's clouds in place of its plan (name, levels
    /// and geo-reference with it) and marks it so.
    pub async fn put_reconstructed_plan(&self, building: &str, plan: &floorplan::FloorPlan) -> sqlx::Result<()> {
        let levels = serde_json::to_string(&plan.levels).map_err(|e| sqlx::Error::Decode(e.to_string().into()))?;
        let georef = plan
            .georef
            .as_ref()
            .map(|g| serde_json::to_string(g).unwrap_or_default());
        let sql = "UPDATE buildings SET name = $2, plan = $3, levels = $4, georef = $5, plan_from = 'pointclouds'
                   WHERE id = $1";
        let text = plan.to_geojson_string();
        with_db!(self, pool => {
            sqlx::query(sql)
                .bind(building)
                .bind(&plan.name)
                .bind(&text)
                .bind(&levels)
                .bind(&georef)
                .execute(pool)
                .await?;
        });
        Ok(())
    }

    /// Forgets the building's octree (its last cloud was removed).
    pub async fn delete_asset(&self, building: &str, name: &str) -> sqlx::Result<()> {
        let sql = "DELETE FROM assets WHERE building = $1 AND name = $2";
        with_db!(self, pool => {
            sqlx::query(sql).bind(building).bind(name).execute(pool).await?;
        });
        Ok(())
    }
}
