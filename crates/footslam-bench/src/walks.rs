//! The walks the benchmarks know, by name: the engine's synthetic corridor loop and the
//! simulator's hour walk in its office building, with the profiles of config/filter.toml.

use std::sync::Arc;

use footslam::synthetic::{Drift, corridor_and_loops};
use footslam::{FilterConfig, FilterFile, NavShoeMessage, PriorMap, StartPose};

/// The synthetic walk starts at the origin heading +x, exactly known.
pub fn start() -> StartPose {
    StartPose::exact(0.0, 0.0, 0.0, 0.0, 0)
}

/// A walk to run a filter over: its configuration, start, prior and messages.
pub struct Walk {
    pub config: FilterConfig,
    pub start: StartPose,
    pub prior: Option<Arc<PriorMap>>,
    pub messages: Vec<NavShoeMessage>,
}

/// The walks the benchmarks know, by name: `corridor` (the engine's synthetic corridor loop with
/// consumer drift, no prior), `office` and `office-plan` (the simulator's hour walk in its office
/// building with the mtw unit of `sensor_seed`, without a prior and with the office's plan prior).
/// The corridor loop lasts `seconds` (a message at 0 s and one per second after it); of the office
/// walk (80 minutes), the first `seconds` messages are kept.
pub fn walk(name: &str, particles: usize, seconds: usize, sensor_seed: u64) -> Walk {
    match name {
        "corridor" => Walk {
            config: FilterConfig {
                particles,
                seed: 1,
                ..FilterConfig::default()
            },
            start: start(),
            prior: None,
            messages: corridor_and_loops(seconds, Drift::consumer(), sensor_seed).messages,
        },
        "office" | "office-plan" => {
            let mut w = office(particles, sensor_seed, name == "office-plan");
            w.messages.truncate(seconds);
            w
        }
        other => panic!("walk: corridor, office or office-plan, not {other}"),
    }
}

/// The simulator's hour walk in the office, with the mtw profile of config/filter.toml (and the
/// office's plan prior when `with_plan`).
fn office(particles: usize, sensor_seed: u64, with_plan: bool) -> Walk {
    let plan = sim::building::office();
    let walk = sim::walks::hour_walk(&plan).expect("the hour walk routes");
    let messages = sim::sensor::SensorModel::mtw(sensor_seed).messages(&walk);
    let file: FilterFile = toml::from_str(include_str!("../../../config/filter.toml")).expect("config/filter.toml");
    let prior = with_plan.then(|| {
        let prior = prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {}).expect("office prior");
        Arc::new(prior)
    });
    let mut config = file
        .config_for("mtw", if with_plan { "plan" } else { "none" })
        .expect("profile");
    config.particles = particles;
    config.seed = 1;
    Walk {
        config,
        start: walk.start.exact(),
        prior,
        messages,
    }
}
