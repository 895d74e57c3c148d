//! The way from a point cloud to a prior that both reconstructed columns of `lantern eval` take (the synthetic
//! scan's and the stereo images'): reconstruction, the plan written as Lantern GeoJSON and read back as an
//! operator's file would be, a picture per level, then `prior::build_from_plan`. One path, so that the two
//! columns differ only in the cloud they start from.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use floorplan::{FeatureKind, FloorPlan};
use footslam::PriorMap;
use pointcloud::PointSource;
use reconstruct::quality::{self, LevelQuality};
use serde::Serialize;

/// What the reconstruction found, in the column's JSON report.
#[derive(Serialize)]
pub struct PlanSummary {
    pub levels: usize,
    pub walls: usize,
    pub doors: usize,
    pub stairs: usize,
    pub warnings: Vec<String>,
    /// The reconstructed plan against the building's plan, all of it (unseen rooms count as missed).
    pub quality: LevelQuality,
}

pub struct CloudPrior {
    pub plan: FloorPlan,
    pub map: PriorMap,
    /// Points the reconstruction read.
    pub points: u64,
    pub summary: PlanSummary,
    pub seconds_reconstruct: f64,
    pub seconds_prior: f64,
}

/// Reconstructs `source` with `cfg` into `dir/{stem}-plan.geojson` (and `{stem}-plan.level-{L}.png`) and builds
/// the prior from the file; `building` only grades the plan.
pub fn build(
    source: &mut dyn PointSource,
    cfg: &reconstruct::Config,
    building: &FloorPlan,
    dir: &Path,
    stem: &str,
) -> anyhow::Result<CloudPrior> {
    let started = Instant::now();
    let rec = reconstruct::reconstruct(source, cfg, &reconstruct::OperatorInput::default(), &mut |_, _| {})?;
    let seconds_reconstruct = started.elapsed().as_secs_f64();

    let path = dir.join(format!("{stem}-plan.geojson"));
    std::fs::write(&path, rec.plan.to_geojson_string()).with_context(|| format!("writing {}", path.display()))?;
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let plan = FloorPlan::from_geojson_str(&text).with_context(|| format!("reading {}", path.display()))?;
    for level in &rec.levels {
        let png = dir.join(format!("{stem}-plan.level-{}.png", level.level));
        std::fs::write(&png, reconstruct::render::level_png(level, 1200)?)
            .with_context(|| format!("writing {}", png.display()))?;
    }

    let started = Instant::now();
    let map = prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {})
        .with_context(|| format!("building the {stem} prior from {}", path.display()))?;
    let count = |f: fn(&FeatureKind) -> bool| plan.features.iter().filter(|x| f(&x.kind)).count();
    let summary = PlanSummary {
        levels: plan.levels.len(),
        walls: count(|k| matches!(k, FeatureKind::Wall { .. })),
        doors: count(|k| matches!(k, FeatureKind::Door { .. })),
        stairs: count(|k| matches!(k, FeatureKind::Stairs { .. })),
        warnings: rec.warnings,
        quality: quality::evaluate(&plan, building).summary(),
    };
    Ok(CloudPrior {
        plan,
        map,
        points: rec.points,
        summary,
        seconds_reconstruct,
        seconds_prior: started.elapsed().as_secs_f64(),
    })
}
