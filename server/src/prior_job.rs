//! The prior job: a building's plan through the prior pipeline on a blocking thread, with
//! progress, then the blob in the store (and the decoded-prior cache told). Run for a plan
//! uploaded (`crate::buildings`) and for one reconstructed from a point cloud
//! (`crate::pointcloud`).

use std::sync::Arc;

use serde_json::{Value, json};

use crate::state::AppState;
use crate::store::buildings::PriorKind;

/// The prior pipeline on a blocking thread, reporting progress within `span` of the job, then
/// the blob in the store under `kind` (what the plan came from: the trackers pick their profile
/// by it).
pub async fn build_prior(
    app: Arc<AppState>,
    building: String,
    plan: floorplan::FloorPlan,
    kind: PriorKind,
    job: i64,
    span: (f64, f64),
) -> Result<(String, Value), String> {
    let progress_app = app.clone();
    let built = tokio::task::spawn_blocking(move || {
        let cfg = prior::PriorConfig::default();
        let mut progress = |f: f64| progress_app.jobs.set_progress(job, span.0 + (span.1 - span.0) * f);
        let map = prior::build::build_from_plan(&plan, &cfg, &mut progress)?;
        Ok::<_, prior::PriorError>(prior::format::write_prior(&prior::format::PriorFile::for_plan(
            &plan, map,
        )))
    })
    .await
    .map_err(|e| format!("prior build panicked: {e}"))?
    .map_err(|e| format!("prior build: {e}"))?;
    let bytes = built.len();
    app.store
        .put_prior(&building, kind.name(), &built)
        .await
        .map_err(|e| format!("storing the prior: {e}"))?;
    app.priors.forget(&building);
    Ok((
        format!("prior of `{building}` built"),
        json!({"building": building, "prior": kind.name(), "bytes": bytes}),
    ))
}
