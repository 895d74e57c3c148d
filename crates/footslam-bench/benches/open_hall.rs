//! Accuracy on the open-hall building (`footslam_bench::open_hall`): real-time and non-real-time
//! error of every sensor seed, with the plan prior and without a prior, and how many modes the
//! cloud had. A measurement, not a timing: the figures of docs/footslam.md, "Open areas".
//!
//! Run: `cargo bench -p footslam-bench --bench open_hall -- [particles] [seeds] [laps] [filter seed]`
//! (default 10000 5 2 1). For experiments, `SIGMA_SCALE`, `SIGMA_HEADING`, `PMWF`, `RESAMPLE`,
//! `ALPHA0` and `PRIOR_ALPHA0` in the environment replace the profile's values for both columns, and `TRACE` prints
//! sensor 5's plan run every 10 s (truth, estimate, error, radius, modes, effective sample size).

use std::sync::Arc;

use footslam::{FilterFile, FootSlam};
use footslam_bench::open_hall;

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let seeds: u64 = args.next().map_or(5, |a| a.parse().expect("seeds: a number"));
    let laps: usize = args.next().map_or(2, |a| a.parse().expect("laps: a number"));
    let filter_seed: u64 = args.next().map_or(1, |a| a.parse().expect("filter seed: a number"));
    let plan = open_hall::plan();
    let prior =
        Arc::new(prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {}).expect("hall prior"));
    let file: FilterFile = toml::from_str(include_str!("../../../config/filter.toml")).expect("config/filter.toml");
    let walk = open_hall::walk(laps, 7);
    println!(
        "open hall: {:.0} m in {:.1} min, {particles} particles, filter seed {filter_seed}",
        walk.distance(),
        walk.duration() / 60.0
    );
    println!("| prior | sensor | RT mean | RT max | non-RT mean | non-RT max | modes (max) |");
    println!("|---|---|---:|---:|---:|---:|---:|");
    for with_plan in [true, false] {
        let mut sums = [0.0; 4];
        for seed in 1..=seeds {
            let messages = open_hall::mtw_messages(&walk, seed);
            let mut config = file
                .config_for("mtw", if with_plan { "plan" } else { "none" })
                .expect("profile");
            config.particles = particles;
            config.seed = filter_seed;
            let env = |name: &str| std::env::var(name).ok().map(|v| v.parse::<f64>().expect("a number"));
            if let Some(v) = env("SIGMA_SCALE") {
                config.sigma_scale = v;
            }
            if let Some(v) = env("SIGMA_HEADING") {
                config.sigma_heading = v;
            }
            if let Some(v) = env("PMWF") {
                config.pmwf = v;
            }
            if let Some(v) = env("RESAMPLE") {
                config.resample_threshold = v;
            }
            if let Some(v) = env("ALPHA0") {
                config.alpha0 = v;
            }
            if let Some(v) = env("PRIOR_ALPHA0") {
                config.prior_alpha0 = v;
            }
            let mut slam = FootSlam::new(config, walk.start.exact(), with_plan.then(|| prior.clone()));
            let mut fixes = Vec::with_capacity(messages.len());
            let mut modes = 0;
            for m in &messages {
                let e = slam.update(m).expect("walk messages are valid");
                modes = modes.max(e.modes);
                fixes.push((e.t, e.x, e.y));
                if std::env::var("TRACE").is_ok() && with_plan && seed == 5 && (m.seq % 10 == 0) {
                    let p = open_hall::truth_at(&walk, e.t);
                    println!(
                        "t {:.0} truth ({:.1},{:.1}) est ({:.1},{:.1}) err {:.2} r95 {:.2} modes {} ess {:.0}",
                        e.t,
                        p[0],
                        p[1],
                        e.x,
                        e.y,
                        (e.x - p[0]).hypot(e.y - p[1]),
                        e.radius95,
                        e.modes,
                        slam.effective_sample_size()
                    );
                }
            }
            let rt = open_hall::errors(&walk, fixes.into_iter());
            let nrt = open_hall::errors(&walk, slam.path().iter().map(|p| (p.t, p.x, p.y)));
            for (s, v) in sums.iter_mut().zip([rt.0, rt.1, nrt.0, nrt.1]) {
                *s += v / seeds as f64;
            }
            println!(
                "| {} | {seed} | {:.2} | {:.2} | {:.2} | {:.2} | {modes} |",
                if with_plan { "plan" } else { "none" },
                rt.0,
                rt.1,
                nrt.0,
                nrt.1
            );
        }
        println!(
            "| **mean** | | {:.2} | {:.2} | {:.2} | {:.2} | |",
            sums[0], sums[1], sums[2], sums[3]
        );
    }
}
