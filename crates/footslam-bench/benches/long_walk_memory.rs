//! Memory and update time of one filter over a long walk of new ground: a straight line at 1 m/s
//! (the engine's synthetic walk, consumer-grade drift), the mtw profile without a prior of
//! config/filter.toml. Every kilometre it prints the memory by part, the peak so far, the
//! slowest update so far (thread CPU time), the cloud's 95 % radius and the keep distance of the
//! memory budget's last pass (and the least it may fall to); at the end the peak and the slowest
//! update.
//!
//! Run: `cargo bench -p footslam-bench --bench long_walk_memory -- [km] [particles] [budget MB]`
//! (default 10 10000, the budget of config/filter.toml; a budget of 0 holds everything, as before
//! the budget).

use std::time::Duration;

use footslam::synthetic::{Drift, straight};
use footslam::{FilterFile, FootSlam, StartPose};
use footslam_bench::timing::thread_cpu_time;

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let km: f64 = args.next().map_or(10.0, |a| a.parse().expect("km: a number"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let file: FilterFile = toml::from_str(include_str!("../../../config/filter.toml")).expect("config/filter.toml");
    let mut config = file.config_for("mtw", "none").expect("profile");
    config.particles = particles;
    config.seed = 1;
    if let Some(budget) = args.next() {
        config.memory_budget_mb = budget.parse().expect("budget MB: a number");
    }
    let seconds = (km * 1000.0).round() as usize;
    let walk = straight(seconds, 1.0, Drift::consumer(), 1);
    println!(
        "straight walk, {km} km at 1 m/s, {particles} particles, memory budget {} MB",
        config.memory_budget_mb
    );
    println!(
        "| km | memory, MB | peak so far, MB | slowest update so far, ms | radius95, m | keep distance (least), m | by part |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---|");
    let mut slam = FootSlam::new(config, StartPose::exact(0.0, 0.0, 0.0, 0.0, 0), None);
    let (mut peak, mut slowest) = (0usize, Duration::ZERO);
    for (k, m) in walk.messages.iter().enumerate() {
        let begin = thread_cpu_time();
        let e = slam.update(m).expect("synthetic messages are valid");
        slowest = slowest.max(thread_cpu_time() - begin);
        peak = peak.max(slam.memory_bytes());
        if (k + 1) % 1000 == 0 || k + 1 == walk.messages.len() {
            println!(
                "| {:.1} | {:.1} | {:.1} | {:.0} | {:.1} | {:.1} ({:.1}) | {} |",
                (k + 1) as f64 / 1000.0,
                slam.memory_bytes() as f64 / 1e6,
                peak as f64 / 1e6,
                slowest.as_secs_f64() * 1e3,
                e.radius95,
                slam.merge_stats().distance,
                slam.merge_stats().hard_distance,
                slam.memory()
            );
        }
    }
    println!(
        "peak {:.1} MB, slowest update {:.0} ms, {} resamplings",
        peak as f64 / 1e6,
        slowest.as_secs_f64() * 1e3,
        slam.stats().resamplings
    );
}
