//! One filter update at 10,000 particles in the simulator's office building, after 10 and after 60
//! minutes of walking, with shared maps and with the deep-copy baseline, without a prior and with
//! the office's plan prior. The walk is `sim::walks::hour_walk` (the paper's long walk that visits
//! rooms on all floors, then the short walk's round again: 80 minutes; mtw sensor seed 1). Unlike
//! `filter_update` (a synthetic corridor loop walked again and again), the learned map here covers
//! a whole building, so this is what a deep copy costs in the field.
//!
//! Both variants warm up with shared maps to the same state; then 600 updates (ten minutes) are
//! timed from it in each variant (thread CPU time: one core's work, whatever else runs on the
//! machine).
//!
//! Run: `cargo bench -p footslam --bench paper_walk -- [particles] [sensor seed]` (default 10000 1;
//! the seed picks the mtw unit's drift, as `lantern sim --seed` does).

use std::sync::Arc;

use footslam::{FilterFile, FootSlam, MapSharing, NavShoeMessage};

mod common;
use common::thread_cpu_time;

const MEASURED: usize = 600;

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let sensor_seed: u64 = args.next().map_or(1, |a| a.parse().expect("sensor seed: a number"));
    let plan = sim::building::office();
    let walk = sim::walks::hour_walk(&plan).expect("the hour walk routes");
    let messages = sim::sensor::SensorModel::mtw(sensor_seed).messages(&walk);
    let start = walk.start.exact();
    let prior = prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {}).expect("office prior");
    let file: FilterFile = toml::from_str(include_str!("../../../config/filter.toml")).expect("config/filter.toml");
    println!("| prior | after | shared, ms/update | deep copy, ms/update | ratio | memory, MB |");
    println!("|---|---|---|---|---|---|");
    for (kind, prior) in [("none", None), ("plan", Some(Arc::new(prior)))] {
        let mut config = file.config_for("mtw", kind).expect("profile");
        config.particles = particles;
        config.seed = 1;
        let mut slam = FootSlam::new(config, start.clone(), prior.clone());
        let mut fused = 0;
        for minutes in [10usize, 60] {
            let warm = (minutes * 60).min(messages.len() - MEASURED);
            for m in &messages[fused..warm] {
                slam.update(m).expect("simulated messages are valid");
            }
            fused = warm;
            let window = &messages[warm..warm + MEASURED];
            let shared = per_update(slam.clone(), MapSharing::Shared, window);
            let deep = per_update(slam.clone(), MapSharing::DeepCopy, window);
            println!(
                "| {kind} | {} min | {shared:.2} | {deep:.2} | {:.1}x | {:.1} |",
                warm / 60,
                deep / shared,
                slam.memory_bytes() as f64 / 1e6
            );
        }
    }
}

/// Milliseconds of thread CPU time per update over `window`, from `slam`'s state.
fn per_update(mut slam: FootSlam, sharing: MapSharing, window: &[NavShoeMessage]) -> f64 {
    slam.set_map_sharing(sharing);
    let t0 = thread_cpu_time();
    for m in window {
        std::hint::black_box(slam.update(m).expect("simulated messages are valid"));
    }
    (thread_cpu_time() - t0).as_secs_f64() * 1e3 / window.len() as f64
}
