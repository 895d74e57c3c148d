//! The paper's tables on the simulator's office (the columns "no prior" and "known plan" of
//! `lantern eval`): real-time and non-real-time mean and max error at the GTPs of the short and
//! the long walk, six sensors (mtw seeds 1-5, mti600 seed 6), the profiles of config/filter.toml.
//! Built from the engine and the simulator alone, so that an engine change is measured before and
//! after without building the server.
//!
//! Run: `cargo bench -p footslam-bench --bench office_tables -- [particles] [filter seed]` (default
//! 10000 1).

use std::sync::Arc;

use footslam::{FilterFile, FootSlam};
use sim::evaluate::{Fix, accuracy, errors_at_gtps};
use sim::sensor::SensorModel;

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let filter_seed: u64 = args.next().map_or(1, |a| a.parse().expect("filter seed: a number"));
    let plan = sim::building::office();
    let prior =
        Arc::new(prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {}).expect("office prior"));
    let file: FilterFile = toml::from_str(include_str!("../../../config/filter.toml")).expect("config/filter.toml");
    let walks = [
        sim::walks::short_walk(&plan).expect("short walk"),
        sim::walks::long_walk(&plan).expect("long walk"),
    ];
    for walk in &walks {
        println!("\n{} walk, {particles} particles, filter seed {filter_seed}", walk.name);
        println!(
            "| sensor | none RT mean | none RT max | none non-RT mean | none non-RT max | plan RT mean | plan RT max | plan non-RT mean | plan non-RT max |"
        );
        println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
        let mut sums = [0.0; 8];
        for sensor in 1..=6u64 {
            let (grade, model) = if sensor == 6 {
                ("mti600", SensorModel::mti600(sensor))
            } else {
                ("mtw", SensorModel::mtw(sensor))
            };
            let messages = model.messages(walk);
            let mut row = Vec::new();
            for with_plan in [false, true] {
                let mut config = file
                    .config_for(grade, if with_plan { "plan" } else { "none" })
                    .expect("profile");
                config.particles = particles;
                config.seed = filter_seed;
                let mut slam = FootSlam::new(config, walk.start.exact(), with_plan.then(|| prior.clone()));
                let mut rt = Vec::with_capacity(messages.len());
                for m in &messages {
                    let e = slam.update(m).expect("walk messages are valid");
                    rt.push(Fix {
                        t: e.t,
                        x: e.x,
                        y: e.y,
                        z: e.z,
                    });
                }
                let path: Vec<Fix> = slam
                    .path()
                    .iter()
                    .map(|p| Fix {
                        t: p.t,
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    })
                    .collect();
                for fixes in [&rt, &path] {
                    let a = accuracy(&errors_at_gtps(&walk.gtp_visits, fixes)).expect("the walk has GTPs");
                    row.extend([a.mean, a.max]);
                }
            }
            for (s, v) in sums.iter_mut().zip(&row) {
                *s += v / 6.0;
            }
            let cells: Vec<String> = row.iter().map(|v| format!("{v:.2}")).collect();
            println!("| {sensor} ({grade}) | {} |", cells.join(" | "));
        }
        let cells: Vec<String> = sums.iter().map(|v| format!("{v:.2}")).collect();
        println!("| **mean** | {} |", cells.join(" | "));
    }
}
