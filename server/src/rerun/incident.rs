//! A whole stored incident as one recording, from the store (`lantern export --incident ID --rerun`):
//! every responder's fused track (a point and 95 % disc per estimate, the whole track as a strip),
//! the raw NavShoe inputs (aligned at the responder's start pose, as the filter anchors them),
//! the events, and the building's floor plan when the incident has one.
//!
//! Timelines: `received` (the server clock, shared by all responders), `seq` and `t` (per
//! message). Events are derived from the stored rows: a responder registered, a stairs flag,
//! a gap in `seq`, a message stored but not fused, the estimate converging or diverging.

use std::collections::BTreeMap;

use ::rerun::{LineStrips3D, Points3D, RecordingStream, Scalars, TextLog};
use anyhow::Context;
use footslam::{Stairs, StartPose};

use super::filter::aligned;
use super::{palette, paths, plan};
use crate::position::TrackPoint;
use crate::store::Store;
use crate::store::messages::StoredMessage as Stored;

/// What was written, for the command's summary and the tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IncidentCounts {
    pub responders: usize,
    pub estimates: usize,
    pub messages: usize,
    pub events: usize,
    pub plan_levels: usize,
}

struct Responder {
    id: String,
    callsign: String,
    start: StartPose,
    created_at: i64,
}

/// Writes incident `incident` of `store` into `rec` and flushes it.
pub async fn export(store: &Store, incident: i64, rec: &RecordingStream) -> anyhow::Result<IncidentCounts> {
    let row = store
        .incident(incident)
        .await?
        .with_context(|| format!("incident {incident} does not exist"))?;
    let mut counts = IncidentCounts::default();
    if let Some(building) = row.building
        && let Some(stored) = store.building(&building).await?
    {
        let plan = floorplan::FloorPlan::from_geojson_str(&stored.plan)
            .map_err(|e| anyhow::anyhow!("stored plan of building {building}: {e}"))?;
        counts.plan_levels = plan::log(rec, &plan)?.len();
    }

    let responders: Vec<Responder> = store
        .responders_since(Some(incident))
        .await?
        .into_iter()
        .map(|(meta, created_at)| Responder {
            id: meta.id,
            callsign: meta.callsign,
            start: meta.start,
            created_at,
        })
        .collect();
    let mut messages = store.incident_messages(incident).await?;
    let mut tracks: BTreeMap<String, Vec<TrackPoint>> = BTreeMap::new();
    for p in store.tracks(incident, None, None).await? {
        tracks.entry(p.responder.clone()).or_default().push(p);
    }
    counts.responders = responders.len();
    for r in &responders {
        rec.reset_time();
        rec.set_timestamp_nanos_since_epoch(paths::RECEIVED, r.created_at * 1_000_000);
        let text = format!("responder {} ({}) registered", r.id, r.callsign);
        rec.log(paths::INCIDENT_EVENTS, &TextLog::new(text).with_level("INFO"))?;
        counts.events += 1;
        let stored = messages.remove(&r.id).unwrap_or_default();
        let track = tracks.remove(&r.id).unwrap_or_default();
        counts.messages += stored.len();
        counts.estimates += track.len();
        counts.events += log_responder(rec, r, &stored, &track)?;
    }
    rec.flush_blocking()?;
    Ok(counts)
}

/// One responder's inputs, estimates and events; returns the number of events.
fn log_responder(
    rec: &RecordingStream,
    r: &Responder,
    stored: &[Stored],
    track: &[TrackPoint],
) -> anyhow::Result<usize> {
    let at = |received_at: i64, seq: u64, t: f64| {
        rec.set_timestamp_nanos_since_epoch(paths::RECEIVED, received_at * 1_000_000);
        rec.set_time_sequence(paths::SEQ, seq as i64);
        rec.set_duration_secs(paths::T, t);
    };
    let events_path = paths::responder(&r.id, "events");
    let mut events = 0;
    let mut event = |text: String, level: &str| -> anyhow::Result<()> {
        events += 1;
        rec.log(events_path.as_str(), &TextLog::new(text).with_level(level))?;
        Ok(())
    };

    // Raw inputs, and the events the stored messages show.
    let fused: std::collections::HashSet<u64> = track.iter().map(|p| p.seq).collect();
    let mut navshoe = Vec::with_capacity(stored.len());
    let mut previous: Option<u64> = None;
    for s in stored {
        let m = &s.message;
        at(s.received_at, m.seq, m.t);
        let p = aligned(&r.start, &stored[0].message, m);
        navshoe.push(p);
        rec.log(
            paths::responder(&r.id, "navshoe"),
            &Points3D::new([p]).with_colors([palette::NAVSHOE]).with_radii([0.15f32]),
        )?;
        if let Some(prev) = previous.filter(|&prev| m.seq > prev + 1) {
            event(
                format!("{} messages missing after seq {prev}", m.seq - prev - 1),
                "WARN",
            )?;
        }
        previous = Some(m.seq);
        match m.stairs {
            Stairs::Up => event(format!("seq {}: stairs up", m.seq), "INFO")?,
            Stairs::Down => event(format!("seq {}: stairs down", m.seq), "INFO")?,
            Stairs::None => {}
        }
        if !fused.contains(&m.seq) {
            event(format!("seq {}: stored, not fused", m.seq), "WARN")?;
        }
    }

    // Fused estimates.
    let mut converged = false;
    for p in track {
        at(p.at, p.seq, p.fix.t);
        let centre = [p.fix.x as f32, p.fix.y as f32, p.fix.z as f32];
        rec.log(
            paths::responder(&r.id, "fused"),
            &Points3D::new([centre])
                .with_colors([palette::ESTIMATE])
                .with_radii([0.2f32])
                .with_labels([r.callsign.as_str()]),
        )?;
        rec.log(
            paths::responder(&r.id, "disc95"),
            &LineStrips3D::new([super::filter::disc(centre, p.fix.radius95 as f32)]).with_colors([palette::DISC]),
        )?;
        rec.log(paths::responder_radius95(&r.id), &Scalars::single(p.fix.radius95))?;
        if p.fix.converged != converged {
            converged = p.fix.converged;
            let what = if converged { "converged" } else { "no longer converged" };
            event(
                format!("seq {}: {what} (95 % radius {:.1} m)", p.seq, p.fix.radius95),
                "INFO",
            )?;
        }
    }
    let strip = |points: Vec<[f32; 3]>, colour| LineStrips3D::new([points]).with_colors([colour]);
    let fused_track: Vec<[f32; 3]> = track
        .iter()
        .map(|p| [p.fix.x as f32, p.fix.y as f32, p.fix.z as f32])
        .collect();
    rec.log_static(paths::responder(&r.id, "track"), &strip(fused_track, palette::PATH))?;
    rec.log_static(
        paths::responder(&r.id, "navshoe_path"),
        &strip(navshoe, palette::NAVSHOE),
    )?;
    Ok(events)
}
