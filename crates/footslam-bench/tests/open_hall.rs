//! The open-hall building (`footslam_bench::open_hall`): with its plan prior the cloud must not
//! lock onto a hypothesis a room away, and without a prior the non-real-time path must be no
//! worse than the real-time estimates. Sensor and filter seeds here are not the ones the model was measured on
//! (docs/footslam.md, "Open areas": sensors 1-5, filter seed 1).

use std::sync::Arc;

use footslam::{FilterFile, FootSlam};
use footslam_bench::open_hall;

/// RT mean and max, non-RT mean and max of one run, metres.
fn run(sensor: u64, particles: usize, with_plan: bool) -> [f64; 4] {
    let plan = open_hall::plan();
    let file: FilterFile = toml::from_str(include_str!("../../../config/filter.toml")).expect("config/filter.toml");
    let mut config = file
        .config_for("mtw", if with_plan { "plan" } else { "none" })
        .expect("profile");
    config.particles = particles;
    config.seed = 11;
    let prior = with_plan.then(|| {
        Arc::new(prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {}).expect("hall prior"))
    });
    let walk = open_hall::walk(1, 3);
    let mut slam = FootSlam::new(config, walk.start.exact(), prior);
    let mut fixes = Vec::new();
    for m in open_hall::mtw_messages(&walk, sensor) {
        let e = slam.update(&m).expect("walk messages are valid");
        fixes.push((e.t, e.x, e.y));
    }
    let rt = open_hall::errors(&walk, fixes.into_iter());
    let path = slam.path();
    let non_rt = open_hall::errors(&walk, path.iter().map(|p| (p.t, p.x, p.y)));
    [rt.0, rt.1, non_rt.0, non_rt.1]
}

#[test]
fn an_open_hall_with_its_plan_keeps_the_cloud_on_the_walker() {
    // A bound on today's engine (0.87-1.08 m mean, 2.3-2.6 m max at 2,000 particles), not yet
    // the 0.3 m: the plan prior is still worse than none in the hall (docs/footslam.md,
    // "Open areas"). A cloud locked a room away is 3-6 m off.
    for sensor in [6, 7] {
        let [rt_mean, rt_max, non_rt_mean, non_rt_max] = run(sensor, 2000, true);
        eprintln!(
            "plan, sensor {sensor}: RT {rt_mean:.2} / {rt_max:.2} m, non-RT {non_rt_mean:.2} / {non_rt_max:.2} m"
        );
        assert!(
            rt_mean < 1.15 && rt_max < 2.9,
            "sensor {sensor}: RT {rt_mean:.2} / {rt_max:.2} m"
        );
        assert!(non_rt_mean < 1.2, "sensor {sensor}: non-RT {non_rt_mean:.2} m");
    }
}

#[test]
fn without_a_prior_the_smoothed_path_is_no_worse_than_real_time() {
    let (mut rt, mut non_rt) = (0.0, 0.0);
    for sensor in [6, 7] {
        let [rt_mean, rt_max, non_rt_mean, non_rt_max] = run(sensor, 2000, false);
        eprintln!(
            "no prior, sensor {sensor}: RT {rt_mean:.2} / {rt_max:.2} m, non-RT {non_rt_mean:.2} / {non_rt_max:.2} m"
        );
        // One walk may miss by a centimetre (sensor 7: 0.55 against 0.54 m); the best particle's
        // line missed by a tenth.
        assert!(
            non_rt_mean <= rt_mean + 0.03,
            "sensor {sensor}: non-RT {non_rt_mean:.2} m vs RT {rt_mean:.2} m"
        );
        (rt, non_rt) = (rt + rt_mean, non_rt + non_rt_mean);
    }
    assert!(
        non_rt <= rt,
        "non-RT {:.2} m vs RT {:.2} m (mean of two)",
        non_rt / 2.0,
        rt / 2.0
    );
}
