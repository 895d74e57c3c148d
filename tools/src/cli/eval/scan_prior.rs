//! The scan-prior column of `lantern eval`: the simulated building's synthetic
//! scan (`sim::scan`) -> `reconstruct` -> a Lantern GeoJSON plan, written to the output folder
//! and read back as an operator's file would be -> `prior::build_from_plan`. Nothing of the
//! building's own plan reaches the prior except the number of its lowest level (what an
//! operator tells `lantern reconstruct --first-level`).

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use floorplan::{FeatureKind, FloorPlan};
use footslam::PriorMap;
use pointcloud::VecSource;
use reconstruct::quality::{self, LevelQuality};
use serde::Serialize;
use sim::scan::{Scan, ScanConfig};

/// The prior from the scan, the plan it came from, and what it took.
pub struct ScanPrior {
    pub plan: FloorPlan,
    pub map: PriorMap,
    pub report: ScanReport,
}

/// Written as `scan-prior.json` beside `eval.json`.
#[derive(Serialize)]
pub struct ScanReport {
    pub points: u64,
    pub noise_m: f64,
    pub room_coverage: f64,
    pub levels: usize,
    pub walls: usize,
    pub doors: usize,
    pub stairs: usize,
    pub warnings: Vec<String>,
    /// The reconstructed plan against the building's plan, all of it (unscanned rooms count
    /// as missed).
    pub quality: LevelQuality,
    pub seconds_scan_and_reconstruct: f64,
    pub seconds_prior: f64,
}

pub fn build(building: &FloorPlan, out: &Path) -> anyhow::Result<ScanPrior> {
    let started = Instant::now();
    let config = ScanConfig::default();
    let scan = Scan::new(building, config.clone());
    let points = scan.cloud();
    let mut source = VecSource::new("synthetic scan of the simulated office", points);
    let cfg = reconstruct::Config {
        first_level: building.levels.iter().map(|l| l.level).min().unwrap_or(0),
        ..reconstruct::Config::default()
    };
    let rec = reconstruct::reconstruct(
        &mut source,
        &cfg,
        &reconstruct::OperatorInput::default(),
        &mut |_, _| {},
    )?;
    drop(source);
    let seconds_scan_and_reconstruct = started.elapsed().as_secs_f64();

    // Through the file format, as an operator's plan would come.
    let path = out.join("scan-plan.geojson");
    std::fs::write(&path, rec.plan.to_geojson_string()).with_context(|| format!("writing {}", path.display()))?;
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let plan = FloorPlan::from_geojson_str(&text).with_context(|| format!("reading {}", path.display()))?;
    for level in &rec.levels {
        let png = out.join(format!("scan-plan.level-{}.png", level.level));
        std::fs::write(&png, reconstruct::render::level_png(level, 1200)?)
            .with_context(|| format!("writing {}", png.display()))?;
    }

    let started = Instant::now();
    let map = prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {})
        .with_context(|| format!("building the scan prior from {}", path.display()))?;
    let count = |f: fn(&FeatureKind) -> bool| plan.features.iter().filter(|x| f(&x.kind)).count();
    let report = ScanReport {
        points: rec.points,
        noise_m: config.noise_m,
        room_coverage: config.room_coverage,
        levels: plan.levels.len(),
        walls: count(|k| matches!(k, FeatureKind::Wall { .. })),
        doors: count(|k| matches!(k, FeatureKind::Door { .. })),
        stairs: count(|k| matches!(k, FeatureKind::Stairs { .. })),
        warnings: rec.warnings.clone(),
        quality: quality::evaluate(&plan, building).summary(),
        seconds_scan_and_reconstruct,
        seconds_prior: started.elapsed().as_secs_f64(),
    };
    let json = out.join("scan-prior.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(ScanPrior { plan, map, report })
}
