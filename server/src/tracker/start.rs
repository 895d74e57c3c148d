//! A responder's tracker, started at its first message or its replay: the filter configured
//! from the server's `[filter]` and the profile of the responder's grade and prior kind, with
//! the incident building's prior and levels and a seed of its own.

use std::sync::Arc;

use footslam::{FilterConfig, FilterFile, FootSlam, PriorMap};

use super::{Spawn, Tracker};
use crate::error::{ApiError, ApiResult};
use crate::state::AppState;
use crate::store::incidents::ResponderMeta;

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
    let building = app.store.incident(meta.incident).await?.and_then(|i| i.building);
    let (config, prior) = responder_filter(app, meta, building.as_deref()).await?;
    let slam = FootSlam::new(config, meta.start.clone(), prior);
    // Levels from the building's own floors; without a building, the engine's uniform
    // `filter.floor_height` from the start.
    let levels = match &building {
        Some(building) => app.store.building_levels(building).await?,
        None => None,
    };
    let slam = match levels {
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
        writer: app.writer.sender()?,
        queue: app.config.trackers.queue,
        replayed: app.replay.counter(),
    };
    app.trackers
        .spawn(spawn)
        .map_err(|e| ApiError::internal(format!("starting tracker: {e}")))
}

/// What a responder's filter starts with: its configuration (the profile of its grade and its
/// prior's kind, its own seed) and its prior.
async fn responder_filter(
    app: &Arc<AppState>,
    meta: &ResponderMeta,
    building: Option<&str>,
) -> ApiResult<(FilterConfig, Option<Arc<PriorMap>>)> {
    let (prior, kind) = incident_prior(app, meta, building).await?;
    let mut config = tracker_config(&app.config.filter, &app.profiles, &meta.grade, kind)
        .map_err(|e| ApiError::internal(format!("filter profile: {e}")))?;
    config.seed = responder_seed(config.seed, meta.incident, &meta.id);
    Ok((config, prior))
}

/// The filter configuration of one responder: the server's `[filter]` section with the three
/// parameters the paper tunes per sensor and prior (sigma_heading, sigma_scale, PMWF) taken from
/// the profile of the responder's grade and its prior's kind (`none`, `plan`, `scan` or
/// `learned`).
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
/// sharing is on, and its kind for the filter profile, as `lantern track --prior-kind`: the
/// building's own (`plan` for a plan as uploaded, `scan` for one reconstructed from its scan),
/// else `learned` when others' maps make it, else `none`.
async fn incident_prior(
    app: &Arc<AppState>,
    meta: &ResponderMeta,
    building: Option<&str>,
) -> ApiResult<(Option<Arc<PriorMap>>, &'static str)> {
    let building_prior = match building {
        Some(building) => app.priors.get(&app.store, building).await?,
        None => None,
    };
    let own_kind = building_prior.as_ref().map_or("none", |p| p.kind.name());
    let building_prior = building_prior.map(|p| p.map);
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
    let kind = if building_prior.is_some() { own_kind } else { "learned" };
    let weight = f64::from(app.config.trackers.map_sharing_weight);
    let mut parts: Vec<(&PriorMap, f64)> = learned.iter().map(|m| (m, weight)).collect();
    if let Some(p) = building_prior.as_deref() {
        parts.push((p, 1.0));
    }
    let combined = prior::combine::try_combine(&parts).map_err(|e| ApiError::internal(format!("map sharing: {e}")))?;
    Ok((Some(Arc::new(combined)), kind))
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

    /// A building reconstructed from a scan has a `scan` prior: its responders' filters take the
    /// scan profile (config/filter.toml: mtw with a scan prior, sigma_scale 0.03 and PMWF 0.3), a
    /// planned building's the plan profile (0.05 and 0.1), as `lantern track --prior-kind` does.
    #[tokio::test]
    async fn a_scanned_buildings_responders_take_the_scan_profile_and_a_planned_ones_the_plan_profile() {
        let dir = tempfile::tempdir().unwrap();
        let store = crate::store::Store::open(&dir.path().join("lantern.db")).await.unwrap();
        let plan = floorplan::FloorPlan {
            name: "b".into(),
            georef: None,
            levels: vec![floorplan::Level {
                level: 0,
                name: "G".into(),
                elevation: 0.0,
                height: 3.0,
            }],
            features: Vec::new(),
        };
        let prior = prior::format::write_prior(&prior::format::PriorFile::for_plan(&plan, PriorMap::default()));
        for (building, kind) in [("scanned", "scan"), ("planned", "plan")] {
            store.insert_building(building, &plan, "{}").await.unwrap();
            store.put_prior(building, kind, &prior).await.unwrap();
        }
        let (sender, _receiver) = tokio::sync::mpsc::channel(1);
        let app = Arc::new(
            AppState::new(
                crate::Config::default(),
                store,
                crate::observe::recorder(),
                crate::tracker::writer::EstimateWriter::new(sender),
            )
            .unwrap(),
        );
        let meta = ResponderMeta {
            incident: 1,
            id: "r1".into(),
            callsign: "Unit 1".into(),
            team: "Cyan".into(),
            grade: "mtw".into(),
            start: footslam::StartPose::exact(0.0, 0.0, 0.0, 0.0, 0),
        };
        let tuned = |config: &FilterConfig| (config.sigma_heading, config.sigma_scale, config.pmwf);
        let (scanned, prior) = responder_filter(&app, &meta, Some("scanned")).await.unwrap();
        assert!(prior.is_some());
        assert_eq!(tuned(&scanned), (0.6, 0.03, 0.3), "scan profile");
        let (planned, _) = responder_filter(&app, &meta, Some("planned")).await.unwrap();
        assert_eq!(tuned(&planned), (0.6, 0.05, 0.1), "plan profile");
        let (none, prior) = responder_filter(&app, &meta, None).await.unwrap();
        assert!(prior.is_none());
        assert_eq!((none.sigma_heading, none.sigma_scale), (0.4, 0.0), "no prior");
    }
}
