//! The scan-prior column of `lantern eval`: the simulated building's synthetic
//! scan (`sim::scan`) -> `reconstruct` -> a Lantern GeoJSON plan, written to the output folder
//! and read back as an operator's file would be -> `prior::build_from_plan` ([`super::cloud_prior`]).
//! Nothing of the building's own plan reaches the prior except the number of its lowest level (what an
//! operator tells `lantern reconstruct --first-level`).

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use floorplan::FloorPlan;
use footslam::PriorMap;
use pointcloud::VecSource;
use serde::Serialize;
use sim::scan::{Scan, ScanConfig};

use super::cloud_prior::{self, PlanSummary};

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
    #[serde(flatten)]
    pub plan: PlanSummary,
    pub seconds_scan_and_reconstruct: f64,
    pub seconds_prior: f64,
}

pub fn build(building: &FloorPlan, out: &Path) -> anyhow::Result<ScanPrior> {
    let started = Instant::now();
    let config = ScanConfig::default();
    let scan = Scan::new(building, config.clone());
    let mut source = VecSource::new("synthetic scan of the simulated office", scan.cloud());
    let seconds_scan = started.elapsed().as_secs_f64();
    let cfg = reconstruct::Config {
        first_level: building.levels.iter().map(|l| l.level).min().unwrap_or(0),
        ..reconstruct::Config::default()
    };
    let built = cloud_prior::build(&mut source, &cfg, building, out, "scan")?;
    let report = ScanReport {
        points: built.points,
        noise_m: config.noise_m,
        room_coverage: config.room_coverage,
        plan: built.summary,
        seconds_scan_and_reconstruct: seconds_scan + built.seconds_reconstruct,
        seconds_prior: built.seconds_prior,
    };
    let json = out.join("scan-prior.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(ScanPrior {
        plan: built.plan,
        map: built.map,
        report,
    })
}
