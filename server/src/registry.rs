//! Incidents and responders as stored, and the trackers built from them: at first message, and
//! at start by replaying every stored message (same seed, same order: same fused positions).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use footslam::{FilterConfig, FilterFile, FootSlam, Levels, PriorMap, Stairs, StartPose};
use sqlx::Row;

use crate::error::{ApiError, ApiResult};
use crate::state::AppState;
use crate::tracker::{Command, Spawn, StoredMessage, Tracker};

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

pub async fn incident_exists(app: &AppState, incident: i64) -> ApiResult<()> {
    let found = sqlx::query("SELECT 1 FROM incidents WHERE id = ?")
        .bind(incident)
        .fetch_optional(&app.pool)
        .await?;
    found
        .map(|_| ())
        .ok_or_else(|| ApiError::not_found(format!("incident {incident} does not exist")))
}

/// The building of an incident, if it has one.
pub async fn incident_building(app: &AppState, incident: i64) -> ApiResult<Option<String>> {
    let row = sqlx::query("SELECT building FROM incidents WHERE id = ?")
        .bind(incident)
        .fetch_optional(&app.pool)
        .await?;
    let row = row.ok_or_else(|| ApiError::not_found(format!("incident {incident} does not exist")))?;
    Ok(row.get("building"))
}

fn meta_from_row(row: &sqlx::sqlite::SqliteRow) -> ApiResult<ResponderMeta> {
    let start: String = row.get("start");
    let start = serde_json::from_str(&start).map_err(|e| ApiError::internal(format!("stored start pose: {e}")))?;
    Ok(ResponderMeta {
        incident: row.get("incident"),
        id: row.get("id"),
        callsign: row.get("callsign"),
        team: row.get("team"),
        grade: row.get("grade"),
        start,
    })
}

pub async fn responder(app: &AppState, incident: i64, id: &str) -> ApiResult<ResponderMeta> {
    let row = sqlx::query("SELECT * FROM responders WHERE incident = ? AND id = ?")
        .bind(incident)
        .bind(id)
        .fetch_optional(&app.pool)
        .await?;
    let row = row.ok_or_else(|| ApiError::not_found(format!("responder `{id}` is not in incident {incident}")))?;
    meta_from_row(&row)
}

pub async fn responders(app: &AppState, incident: Option<i64>) -> ApiResult<Vec<ResponderMeta>> {
    let rows = match incident {
        Some(i) => {
            sqlx::query("SELECT * FROM responders WHERE incident = ? ORDER BY id")
                .bind(i)
                .fetch_all(&app.pool)
                .await?
        }
        None => {
            sqlx::query("SELECT * FROM responders ORDER BY incident, id")
                .fetch_all(&app.pool)
                .await?
        }
    };
    rows.iter().map(meta_from_row).collect()
}

/// Priors of buildings, read once from SQLite (the prior crate's binary format).
#[derive(Default)]
pub struct PriorCache {
    by_building: Mutex<HashMap<String, Option<Arc<PriorMap>>>>,
}

impl PriorCache {
    pub fn forget(&self, building: &str) {
        self.by_building.lock().expect("prior cache lock").remove(building);
    }

    async fn get(&self, app: &AppState, building: &str) -> ApiResult<Option<Arc<PriorMap>>> {
        if let Some(cached) = self.by_building.lock().expect("prior cache lock").get(building) {
            return Ok(cached.clone());
        }
        let row = sqlx::query("SELECT data FROM priors WHERE building = ? AND kind = 'plan'")
            .bind(building)
            .fetch_optional(&app.pool)
            .await?;
        let prior = match row {
            Some(row) => {
                let bytes: Vec<u8> = row.get("data");
                let file = prior::format::read_prior(&bytes)
                    .map_err(|e| ApiError::internal(format!("stored prior of building `{building}`: {e}")))?;
                Some(Arc::new(file.map))
            }
            None => None,
        };
        self.by_building
            .lock()
            .expect("prior cache lock")
            .insert(building.to_string(), prior.clone());
        Ok(prior)
    }
}

/// The building's levels as stored with its plan (`buildings.levels`).
pub async fn building_levels(pool: &sqlx::SqlitePool, building: &str) -> ApiResult<Option<Levels>> {
    let row = sqlx::query("SELECT levels FROM buildings WHERE id = ?")
        .bind(building)
        .fetch_optional(pool)
        .await?;
    let Some(row) = row else { return Ok(None) };
    let plan: Vec<floorplan::Level> = serde_json::from_str(row.get("levels"))
        .map_err(|e| ApiError::internal(format!("stored levels of building `{building}`: {e}")))?;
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
        .map_err(|e| ApiError::internal(format!("levels of building `{building}`: {e}")))
}

/// The levels of an incident's building, if it has a building.
pub async fn incident_levels(app: &AppState, incident: i64) -> ApiResult<Option<Levels>> {
    match incident_building(app, incident).await? {
        Some(building) => building_levels(&app.pool, &building).await,
        None => Ok(None),
    }
}

/// A stable seed per responder, so a replay after restart draws the same random numbers.
fn responder_seed(base: u64, incident: i64, responder: &str) -> u64 {
    // FNV-1a over the incident and responder ids.
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325 ^ base;
    for byte in incident.to_le_bytes().iter().chain(responder.as_bytes()) {
        hash = (hash ^ u64::from(*byte)).wrapping_mul(0x0100_0000_01b3);
    }
    hash
}

/// The responder's running tracker, started (with the incident's prior) if it is not running.
pub async fn tracker(app: &Arc<AppState>, meta: &ResponderMeta) -> ApiResult<Arc<Tracker>> {
    // The common case, without the start lock.
    if let Some(t) = app.trackers.get(meta.incident, &meta.id) {
        return Ok(t);
    }
    let _starting = app.tracker_start.lock().await;
    if let Some(t) = app.trackers.get(meta.incident, &meta.id) {
        return Ok(t);
    }
    let (prior, kind) = incident_prior(app, meta).await?;
    let mut config = tracker_config(&app.config.filter, &app.profiles, &meta.grade, kind)
        .map_err(|e| ApiError::internal(format!("filter profile: {e}")))?;
    config.seed = responder_seed(config.seed, meta.incident, &meta.id);
    let slam = FootSlam::new(config, meta.start.clone(), prior);
    // Levels from the building's own floors; without a building, the engine's uniform
    // `filter.floor_height` from the start.
    let slam = match incident_levels(app, meta.incident).await? {
        Some(levels) => slam.with_levels(levels),
        None => slam,
    };
    let hub = app.hubs.get(meta.incident);
    hub.register(meta);
    let spawn = Spawn {
        incident: meta.incident,
        responder: meta.id.clone(),
        slam,
        hub,
        writer: app.estimate_writer()?,
        queue: app.config.trackers.queue,
        replayed: app.replay.counter(),
    };
    app.trackers
        .spawn(spawn)
        .map_err(|e| ApiError::internal(format!("starting tracker: {e}")))
}

/// The filter configuration of one responder: the server's `[filter]` section with the three
/// parameters the paper tunes per sensor and prior (sigma_heading, sigma_scale, PMWF) taken from
/// the profile of the responder's grade and its prior's kind (`none`, `plan` or `learned`).
pub fn tracker_config(
    base: &FilterConfig,
    profiles: &FilterFile,
    grade: &str,
    kind: &str,
) -> Result<FilterConfig, String> {
    let mut config = base.clone();
    profiles.profile(grade, kind)?.apply_to(&mut config);
    Ok(config)
}

/// The building prior, combined with the other responders' learned maps when FeetSLAM map
/// sharing is on, and its kind for the filter profile: `plan` when the building has one (a
/// plan drawn or reconstructed from a scan: both are built the same way), else `learned` when
/// others' maps make it, else `none`.
async fn incident_prior(app: &Arc<AppState>, meta: &ResponderMeta) -> ApiResult<(Option<Arc<PriorMap>>, &'static str)> {
    let building_prior = match incident_building(app, meta.incident).await? {
        Some(building) => app.priors.get(app, &building).await?,
        None => None,
    };
    let own_kind = if building_prior.is_some() { "plan" } else { "none" };
    if !app.config.trackers.map_sharing {
        return Ok((building_prior, own_kind));
    }
    let mut learned = Vec::new();
    for (_, other) in app.trackers.of_incident(meta.incident) {
        if let Ok(map) = other.learned_map().await {
            learned.push(map);
        }
    }
    if learned.is_empty() {
        return Ok((building_prior, own_kind));
    }
    let kind = if building_prior.is_some() { "plan" } else { "learned" };
    let weight = f64::from(app.config.trackers.map_sharing_weight);
    let mut parts: Vec<(&PriorMap, f64)> = learned.iter().map(|m| (m, weight)).collect();
    if let Some(p) = building_prior.as_deref() {
        parts.push((p, 1.0));
    }
    let combined = prior::combine::try_combine(&parts).map_err(|e| ApiError::internal(format!("map sharing: {e}")))?;
    Ok((Some(Arc::new(combined)), kind))
}

pub fn stairs_from_str(s: &str) -> Stairs {
    match s {
        "up" => Stairs::Up,
        "down" => Stairs::Down,
        _ => Stairs::None,
    }
}

pub fn stairs_str(s: Stairs) -> &'static str {
    match s {
        Stairs::Up => "up",
        Stairs::Down => "down",
        Stairs::None => "none",
    }
}

/// The stored messages a restarted tracker fuses: those the live tracker was handed (`skipped`
/// NULL), in seq order, which is the order it fused them in (each accepted seq is after the last).
pub async fn replay_messages(app: &AppState, incident: i64, responder: &str) -> sqlx::Result<Vec<StoredMessage>> {
    let rows = sqlx::query(
        "SELECT seq, t, x, y, z, heading, stairs, received_at FROM messages
         WHERE incident = ? AND responder = ? AND skipped IS NULL ORDER BY seq",
    )
    .bind(incident)
    .bind(responder)
    .fetch_all(&app.pool)
    .await?;
    Ok(rows
        .iter()
        .map(|r| StoredMessage {
            message: crate::ingest::message_from_row(r),
            received_at: r.get("received_at"),
        })
        .collect())
}

/// At start: every responder's tracker, fed its stored messages; progress in `app.replay`.
pub async fn replay_all(app: &Arc<AppState>) -> anyhow::Result<usize> {
    let mut replayed = 0;
    for meta in responders(app, None).await.map_err(|e| anyhow::anyhow!("{e}"))? {
        app.hubs.get(meta.incident).register(&meta);
        let messages = replay_messages(app, meta.incident, &meta.id).await?;
        if messages.is_empty() {
            continue;
        }
        app.replay.add_total(messages.len());
        let tracker = tracker(app, &meta).await.map_err(|e| anyhow::anyhow!("{e}"))?;
        replayed += messages.len();
        for chunk in messages.chunks(1000) {
            tracker.send(Command::Replay(chunk.to_vec())).await?;
        }
    }
    Ok(replayed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tracker_takes_the_profile_of_its_grade_and_prior_and_the_rest_from_the_server() {
        let profiles = crate::config::builtin_filter_file().unwrap();
        let base = FilterConfig {
            particles: 321,
            ..FilterConfig::default()
        };
        let of = |grade, kind| tracker_config(&base, &profiles, grade, kind).unwrap();
        // config/filter.toml: Table 4 with the plan, the 10,000-particle tuning without a prior.
        let (mtw_plan, mti_plan, mtw_none) = (of("mtw", "plan"), of("mti600", "plan"), of("mtw", "none"));
        assert_eq!(
            (mtw_plan.sigma_heading, mtw_plan.sigma_scale, mtw_plan.pmwf),
            (0.6, 0.05, 0.1)
        );
        assert_eq!((mti_plan.sigma_heading, mti_plan.sigma_scale), (0.3, 0.0));
        assert_eq!((mtw_none.sigma_heading, mtw_none.sigma_scale), (0.4, 0.0));
        assert_eq!(of("mti600", "learned").sigma_heading, 0.3);
        for config in [mtw_plan, mti_plan, mtw_none] {
            assert_eq!(config.particles, 321, "the server's [filter] keeps the rest");
        }
        let unknown = tracker_config(&base, &profiles, "mtw", "sonar").unwrap_err();
        assert!(unknown.contains("`sonar`"), "{unknown}");
    }
}
