//! An uncertain start: a unit aligned by hand at a door is 10-20 degrees off. With the plan's
//! prior and the field default start sigma (config/filter.toml: 0.5 m, 15 degrees) the filter
//! must recover a start heading 20 degrees off within the first minute of walking, on the
//! simulated office's short walk (sensor seeds other than the eval's tuning seed 1).

use std::sync::Arc;

use footslam::NavShoeMessage;
use footslam::{FilterConfig, FootSlam, PriorMap, StartPose};
use prior::{PriorConfig, build_from_plan, plan_levels};
use sim::sensor::SensorModel;
use sim::walks::{TruePose, TrueWalk};

/// The office and its prior, built once for the tests of this file.
fn office() -> &'static (floorplan::FloorPlan, Arc<PriorMap>) {
    static OFFICE: std::sync::OnceLock<(floorplan::FloorPlan, Arc<PriorMap>)> = std::sync::OnceLock::new();
    OFFICE.get_or_init(|| {
        let plan = sim::building::office();
        let map = build_from_plan(&plan, &PriorConfig::default(), &mut |_| {}).expect("office prior");
        (plan, Arc::new(map))
    })
}

/// config/filter.toml's `mtw` profile with a plan, and its start sigma defaults (the same as
/// `FilterConfig::default()`'s).
fn mtw_with_plan(particles: usize, seed: u64) -> FilterConfig {
    FilterConfig {
        particles,
        seed,
        sigma_heading: 0.6,
        sigma_scale: 0.05,
        pmwf: 0.1,
        ..FilterConfig::default()
    }
}

/// The true pose at the first message after the walker has left the entrance (A1, where the walk
/// stops for half a minute before it goes in): where a unit is aligned at a door.
fn at_the_door(walk: &TrueWalk, messages: &[NavShoeMessage]) -> (usize, TruePose) {
    let a1 = walk.gtp_visits.iter().find(|v| v.name == "A1").expect("the entrance");
    let leaves = walk
        .samples
        .iter()
        .find(|s| s.t > a1.t && (s.x - a1.x).hypot(s.y - a1.y) > 0.3)
        .expect("the walk goes in");
    let i = messages.iter().position(|m| m.t >= leaves.t).expect("messages go on");
    (i, truth_at(walk, messages[i].t).clone())
}

fn truth_at(walk: &TrueWalk, t: f64) -> &TruePose {
    let i = walk.samples.partition_point(|s| s.t < t);
    &walk.samples[i.min(walk.samples.len() - 1)]
}

/// Horizontal error of the real-time estimate at each message from `from` to `to` seconds after
/// a start at the entrance door, with the start heading given `error` radians off and the start
/// sigma `sigma` (None: the field default).
fn errors(walk: &TrueWalk, seed: u64, error: f64, sigma: Option<[f64; 2]>, from: f64, to: f64) -> Vec<f64> {
    let (plan, map) = office();
    let particles = std::env::var("PARTICLES")
        .ok()
        .and_then(|p| p.parse().ok())
        .unwrap_or(2000);
    let config = mtw_with_plan(particles, seed);
    let [sigma_xy, sigma_heading] = sigma.unwrap_or([config.start_sigma_xy, config.start_sigma_heading]);
    let messages = SensorModel::mtw(seed).messages(walk);
    let (first, door) = at_the_door(walk, &messages);
    let start = StartPose {
        x: door.x,
        y: door.y,
        z: door.z,
        heading: door.heading + error,
        level: door.level,
        sigma_xy,
        sigma_heading,
    };
    let mut slam = FootSlam::new(config, start, Some(map.clone())).with_levels(plan_levels(plan).unwrap());
    let t0 = messages[first].t;
    let mut out = Vec::new();
    for m in &messages[first..] {
        let e = slam.update(m).unwrap();
        if m.t > t0 + to {
            break;
        }
        if m.t >= t0 + from {
            let s = truth_at(walk, m.t);
            out.push((e.x - s.x).hypot(e.y - s.y));
        }
    }
    out
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

#[test]
fn a_start_heading_20_degrees_off_is_recovered_within_the_first_minute_of_walking() {
    let walk = sim::walks::short_walk(&office().0).unwrap();
    for seed in [2, 3] {
        // From the first minute after the start at the door, for two minutes.
        let known = errors(&walk, seed, 0.0, Some([0.0, 0.0]), 60.0, 180.0);
        for degrees in [20.0f64, -20.0] {
            let e = errors(&walk, seed, degrees.to_radians(), None, 60.0, 180.0);
            eprintln!(
                "sensor {seed}, start heading {degrees:+} degrees off: mean {:.2} m, max {:.2} m over minutes 1-3 \
                 (start known exactly: {:.2} / {:.2} m)",
                mean(&e),
                max(&e),
                mean(&known),
                max(&known)
            );
            assert!(e.len() > 100, "{}", e.len());
            // Recovered: within a metre on average and never half a room (2 m) off; not recovered,
            // the cloud is metres off (9 m mean, 16 m max with an exact start, below).
            assert!(
                mean(&e) < 1.0 && max(&e) < 2.0,
                "sensor {seed}, {degrees} degrees: {:.2} / {:.2} m",
                mean(&e),
                max(&e)
            );
        }
    }
}

#[test]
fn an_exactly_known_start_taken_20_degrees_off_does_not_recover() {
    // Why the field default is not 0: with --start-sigma 0,0 no particle starts near the right
    // heading, and the heading random walk alone is too slow to find it.
    let walk = sim::walks::short_walk(&office().0).unwrap();
    let exact = errors(&walk, 2, 20f64.to_radians(), Some([0.0, 0.0]), 60.0, 180.0);
    let spread = errors(&walk, 2, 20f64.to_radians(), None, 60.0, 180.0);
    eprintln!(
        "sensor 2, 20 degrees off: exact start {:.2} / {:.2} m, default sigma {:.2} / {:.2} m (mean / max)",
        mean(&exact),
        max(&exact),
        mean(&spread),
        max(&spread)
    );
    assert!(
        mean(&exact) > mean(&spread) + 0.5,
        "{} vs {}",
        mean(&exact),
        mean(&spread)
    );
}

#[test]
#[ignore]
fn diagnose() {
    let walk = sim::walks::short_walk(&office().0).unwrap();
    for (label, err, sigma) in [
        ("exact right", 0.0, Some([0.0, 0.0])),
        ("default, -20", -20.0, None),
        ("default, +20", 20.0, None),
        ("0.5, 0.35 rad -20", -20.0, Some([0.5, 0.35])),
    ] {
        let seed = std::env::var("SEED").ok().and_then(|p| p.parse().ok()).unwrap_or(2);
        let e = errors(&walk, seed, f64::to_radians(err), sigma, 0.0, 240.0);
        let chunks: Vec<String> = e.chunks(20).map(|c| format!("{:.2}", mean(c))).collect();
        eprintln!("{label}: {}", chunks.join(" "));
    }
}
