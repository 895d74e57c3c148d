//! Memory of one filter over a simulated hour, for the responders of `lantern bench load`: the
//! office's plan prior, 10,000 particles, mtw sensors with the load benchmark's seeds (1000 + i),
//! responder i on the short walk (even i) or the long walk (odd i), standing at the end of the
//! walk until the hour is full. Prints the memory by part every 10 minutes, and per responder the
//! peak and the end; their mean times 100 is what 100 responders' filters hold in the server.
//!
//! Run: `cargo bench -p footslam-bench --bench filter_memory -- [responders] [particles]` (default 6, 10000).

use std::sync::Arc;

use footslam::{FilterFile, FootSlam};

const HOUR: usize = 3600;

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let responders: usize = args.next().map_or(6, |a| a.parse().expect("responders: a number"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let plan = sim::building::office();
    let walks = [
        sim::walks::short_walk(&plan).expect("the short walk routes"),
        sim::walks::long_walk(&plan).expect("the long walk routes"),
    ];
    let prior =
        Arc::new(prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {}).expect("office prior"));
    let file: FilterFile = toml::from_str(include_str!("../../../config/filter.toml")).expect("config/filter.toml");
    let mut config = file.config_for("mtw", "plan").expect("profile");
    config.particles = particles;
    let (mut peaks, mut ends) = (Vec::new(), Vec::new());
    for i in 0..responders {
        let walk = &walks[i % 2];
        let messages = sim::sensor::standing_until(sim::sensor::SensorModel::mtw(1000 + i as u64).messages(walk), HOUR);
        let mut slam = FootSlam::new(config.clone(), walk.start.exact(), Some(prior.clone()));
        let (mut peak, mut at_peak) = (0usize, None);
        for (k, m) in messages.iter().enumerate() {
            slam.update(m).expect("simulated messages are valid");
            if slam.memory_bytes() > peak {
                peak = slam.memory_bytes();
                at_peak = Some((k + 1, slam.memory()));
            }
            if (k + 1) % 600 == 0 {
                println!("responder {i}, {} min: {}", (k + 1) / 60, slam.memory());
            }
        }
        let end = slam.memory_bytes();
        let (when, parts) = at_peak.expect("an hour has messages");
        println!(
            "responder {i}: peak {:.1} MB at {when} s ({parts}), end {:.1} MB",
            peak as f64 / 1e6,
            end as f64 / 1e6
        );
        peaks.push(peak as f64 / 1e6);
        ends.push(end as f64 / 1e6);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "mean over {responders} responders: peak {:.1} MB, end {:.1} MB (x100: {:.2} GB at the end)",
        mean(&peaks),
        mean(&ends),
        mean(&ends) * 100.0 / 1e3
    );
}
