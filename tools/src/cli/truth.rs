//! Rerun entities for what is known on simulated walks (here, beside the simulator, so that the
//! service's recordings need no simulator): the true path, the GTPs and the error of the real-time
//! estimate at every GTP visit.

use ::rerun::{LineStrips3D, Points3D, RecordingStream, Scalars};
use sim::evaluate::GtpError;
use sim::walks::{GtpVisit, TrueWalk};

use lantern_server::rerun::{palette, paths};

/// The true path (one strip) and the visited GTPs, static.
pub fn log_walk(rec: &RecordingStream, walk: &TrueWalk) -> anyhow::Result<()> {
    let path: Vec<[f32; 3]> = walk
        .samples
        .iter()
        .map(|s| [s.x as f32, s.y as f32, s.z as f32])
        .collect();
    rec.log_static(
        paths::TRUE_PATH,
        &LineStrips3D::new([path]).with_colors([palette::TRUTH]),
    )?;
    log_gtps(rec, &walk.gtp_visits)
}

/// One labelled point per visited GTP, static.
pub fn log_gtps(rec: &RecordingStream, visits: &[GtpVisit]) -> anyhow::Result<()> {
    let mut seen = std::collections::BTreeMap::new();
    for v in visits {
        seen.entry(v.name.clone())
            .or_insert([v.x as f32, v.y as f32, v.z as f32]);
    }
    rec.log_static(
        paths::TRUE_GTPS,
        &Points3D::new(seen.values().copied())
            .with_labels(seen.keys().cloned())
            .with_colors([palette::GTP])
            .with_radii([0.25f32]),
    )?;
    Ok(())
}

/// One scalar per GTP visit, at the visit's time; `stamps` are the (seq, t) of the fused messages,
/// so the `seq` timeline gets the last message at or before the visit.
pub fn log_gtp_errors(rec: &RecordingStream, errors: &[GtpError], stamps: &[(u64, f64)]) -> anyhow::Result<()> {
    for e in errors {
        let before = stamps.partition_point(|&(_, t)| t <= e.t);
        let seq = stamps.get(before.saturating_sub(1)).map_or(0, |s| s.0);
        rec.set_time_sequence(paths::SEQ, seq as i64);
        rec.set_duration_secs(paths::T, e.t);
        rec.log(paths::GTP_ERROR, &Scalars::single(e.error))?;
    }
    Ok(())
}
