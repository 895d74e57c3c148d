//! A filter stays within its memory budget whatever the walk (`memory_budget_mb`,
//! `footslam::merged_ground`): a straight walk of new ground used to grow every particle's map
//! with the distance (5.6 GB after 10 km at 10,000 particles), a cloud that spreads wide without
//! walls as much as one that stays narrow; and merging the ground each particle left costs little
//! accuracy on a walk that keeps coming back to it.

use footslam::synthetic::{Drift, corridor_and_loops, straight};
use footslam::{FilterConfig, FootSlam, StartPose};

/// Peak bytes over a straight walk of `seconds` at 1 m/s, and the filter at its end.
fn straight_walk(seconds: usize, particles: usize, budget_mb: f64) -> (usize, FootSlam) {
    // A good unit (heading noise a twentieth of the default's): the cloud stays metres wide, and
    // the ground it left is far from every particle. (With the default noise and no map to hold
    // it, the cloud is a kilometre wide after 3 km: docs/footslam.md, "Memory budget".)
    let config = FilterConfig {
        particles,
        seed: 5,
        memory_budget_mb: budget_mb,
        sigma_heading: 0.03,
        sigma_turn: 0.001,
        sigma_gyro_scale: 0.001,
        sigma_step: 0.01,
        ..FilterConfig::default()
    };
    let mut slam = FootSlam::new(config, StartPose::exact(0.0, 0.0, 0.0, 0.0, 0), None);
    let mut peak = 0;
    for m in &straight(seconds, 1.0, Drift::consumer(), 5).messages {
        slam.update(m).expect("synthetic messages are valid");
        peak = peak.max(slam.memory_bytes());
    }
    (peak, slam)
}

#[test]
fn a_long_straight_walk_stays_within_the_budget() {
    const BUDGET_MB: f64 = 12.0;
    let (unbounded, _) = straight_walk(2400, 500, 0.0);
    let (peak, slam) = straight_walk(2400, 500, BUDGET_MB);
    eprintln!(
        "2.4 km at 500 particles: peak {:.1} MB unbounded, {:.1} MB with a budget of {BUDGET_MB} MB ({:?})",
        unbounded as f64 / 1e6,
        peak as f64 / 1e6,
        slam.merge_stats()
    );
    // Without the budget the maps grow with the distance: the walk is long enough to need it.
    assert!(
        unbounded as f64 > 2.0 * BUDGET_MB * 1e6,
        "unbounded peak {unbounded} bytes"
    );
    assert!(
        peak as f64 <= BUDGET_MB * 1e6,
        "peak {peak} bytes over a budget of {BUDGET_MB} MB"
    );
    assert!(slam.merge_stats().tiles > 0);
}

/// A unit of the default noise with no walls to hold its cloud: after half an hour the cloud is
/// hundreds of metres wide, so little ground is far from every particle, and each particle must
/// give up its own ground beyond its keep box. The budget holds at every message.
#[test]
fn a_cloud_spread_wide_stays_within_the_budget() {
    const BUDGET_MB: f64 = 6.0;
    let config = FilterConfig {
        particles: 200,
        seed: 9,
        memory_budget_mb: BUDGET_MB,
        ..FilterConfig::default()
    };
    let mut slam = FootSlam::new(config, StartPose::exact(0.0, 0.0, 0.0, 0.0, 0), None);
    let (mut peak, mut radius) = (0, 0.0);
    for m in &straight(1800, 1.0, Drift::consumer(), 9).messages {
        radius = slam.update(m).expect("synthetic messages are valid").radius95;
        peak = peak.max(slam.memory_bytes());
    }
    let stats = slam.merge_stats();
    eprintln!(
        "1.8 km, 200 particles, default noise: peak {:.2} MB against {BUDGET_MB} MB, radius95 {radius:.0} m ({stats:?}; {})",
        peak as f64 / 1e6,
        slam.memory()
    );
    assert!(radius > 100.0, "the cloud is {radius:.0} m wide");
    assert!(
        peak as f64 <= BUDGET_MB * 1e6,
        "peak {peak} bytes over a budget of {BUDGET_MB} MB"
    );
    // Each particle gave up its own ground beyond its box, though the cloud covers it.
    assert!(stats.tiles > 100_000, "{stats:?}");
}

/// Mean distance between the estimates and the truth over the synthetic corridor-and-loops walk
/// (30 m x 12 m loops and a 20 m corridor, walked again and again), and the filter.
fn loop_walk(budget_mb: f64) -> (f64, FootSlam) {
    let config = FilterConfig {
        particles: 1000,
        seed: 2,
        memory_budget_mb: budget_mb,
        ..FilterConfig::default()
    };
    let walk = corridor_and_loops(1200, Drift::consumer(), 2);
    let mut slam = FootSlam::new(config, StartPose::exact(0.0, 0.0, 0.0, 0.0, 0), None);
    let mut error = 0.0;
    for (m, truth) in walk.messages.iter().zip(&walk.truth) {
        let e = slam.update(m).expect("synthetic messages are valid");
        error += (e.x - truth[0]).hypot(e.y - truth[1]);
    }
    (error / walk.messages.len() as f64, slam)
}

#[test]
fn a_loop_walk_back_onto_merged_ground_keeps_its_accuracy() {
    let (free, _) = loop_walk(0.0);
    // A budget the filter is always over: the merge distance falls to its floor (5 m) and the far
    // side of each loop is merged before the walker comes back to it.
    let (bounded, slam) = loop_walk(0.5);
    eprintln!(
        "loop walk: mean error {free:.2} m unbounded, {bounded:.2} m merging ({:?})",
        slam.merge_stats()
    );
    assert!(slam.merge_stats().tiles > 1000, "{:?}", slam.merge_stats());
    assert!(
        bounded < free + 0.5 && bounded < 1.25 * free + 0.1,
        "{bounded:.2} m against {free:.2} m"
    );
}
