//! The adaptive particle count across changes of size: a walk whose cloud narrows on the loops,
//! widens across a long radio gap and narrows once more. (Without a prior the start's spread is
//! not drawn into the particles, so the start itself is narrow here.) The count must follow it down and up, the non-real-time path (rebuilt from the
//! particles' ancestry across generations of different sizes) must be no worse than the
//! real-time estimate, the learned map must hold the walked loop, and the same seed must give the
//! same run.

use footslam::synthetic::{Drift, corridor_and_loops};
use footslam::{Estimate, FilterConfig, FootSlam, ParticleCount, StartPose};

fn adaptive(seed: u64) -> FilterConfig {
    FilterConfig {
        particles: 0,
        particles_min: 300,
        particles_max: 20_000,
        seed,
        ..FilterConfig::default()
    }
}

fn start() -> StartPose {
    StartPose {
        sigma_xy: 1.5,
        sigma_heading: 0.3,
        ..StartPose::exact(0.0, 0.0, 0.0, 0.0, 0)
    }
}

/// Twelve minutes of loops with consumer drift, silent from minute 6 to minute 7.
const GAP: std::ops::Range<usize> = 360..420;

struct Run {
    estimates: Vec<Estimate>,
    counts: Vec<usize>,
    slam: FootSlam,
    truth: Vec<[f64; 3]>,
}

fn run(seed: u64) -> Run {
    let walk = corridor_and_loops(720, Drift::consumer(), 11);
    let mut slam = FootSlam::new(adaptive(seed), start(), None);
    let (mut estimates, mut counts, mut truth) = (Vec::new(), Vec::new(), Vec::new());
    for (i, (m, t)) in walk.messages.iter().zip(&walk.truth).enumerate() {
        if GAP.contains(&i) {
            continue;
        }
        estimates.push(slam.update(m).expect("synthetic messages are valid"));
        counts.push(slam.particle_count());
        truth.push(*t);
    }
    Run {
        estimates,
        counts,
        slam,
        truth,
    }
}

fn mean_error(points: impl Iterator<Item = (f64, f64)>, truth: &[[f64; 3]]) -> f64 {
    let errors: Vec<f64> = points
        .zip(truth)
        .map(|((x, y), t)| (x - t[0]).hypot(y - t[1]))
        .collect();
    errors.iter().sum::<f64>() / errors.len() as f64
}

#[test]
fn the_count_shrinks_and_grows_and_the_smoothed_path_stays_sound() {
    let r = run(3);
    assert_eq!(
        r.slam.config().particle_count(),
        ParticleCount::Adaptive { min: 300, max: 20_000 }
    );
    let gap_at = GAP.start;
    let first = r.counts[0];
    let before_gap = r.counts[gap_at - 1];
    let after_gap = *r.counts[gap_at..gap_at + 30].iter().max().unwrap();
    let end = *r.counts.last().unwrap();
    eprintln!("particles: start {first}, before the gap {before_gap}, after it {after_gap}, end {end}");
    // The exact start (no prior: the start's spread is the frame's, not the cloud's) asks for
    // the least; the cloud pinned down by the loops for a few hundred.
    assert!(
        first <= before_gap.max(300) * 2,
        "start: {first}, before the gap {before_gap}"
    );
    // A minute without messages widens the cloud by metres: the count grows again...
    assert!(
        after_gap >= 2 * before_gap,
        "no growth across the gap: {before_gap} -> {after_gap}"
    );
    // ...and falls once the loops pin the cloud down again.
    assert!(end * 2 <= after_gap, "no shrinking after the gap: {after_gap} -> {end}");
    let stats = r.slam.stats();
    assert!(stats.particles_least <= before_gap && stats.particles_most >= first.max(after_gap));
    assert!(stats.particles_least >= 300 && stats.particles_most <= 20_000);

    // The non-real-time path: one point per fused message, from ancestors of every size.
    let path = r.slam.path();
    assert_eq!(path.len(), r.estimates.len());
    assert!(path.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
    let rt = mean_error(r.estimates.iter().map(|e| (e.x, e.y)), &r.truth);
    let non_rt = mean_error(path.iter().map(|p| (p.x, p.y)), &r.truth);
    eprintln!("mean error: real-time {rt:.2} m, non-real-time {non_rt:.2} m");
    assert!(
        non_rt <= rt,
        "non-real-time {non_rt:.2} m worse than real-time {rt:.2} m"
    );
    assert!(non_rt < 1.5, "non-real-time path {non_rt:.2} m off");
    // The best line's own path is whole too (its ancestry reaches back to the first message).
    assert_eq!(r.slam.best_line_path().len(), r.estimates.len());
    assert!(
        r.slam.live_poses() >= path.len() / 8,
        "poses lost: {}",
        r.slam.live_poses()
    );

    // The learned map holds the 30 x 12 m loop and the corridor: hundreds of prisms.
    let learned = r.slam.learned_map();
    assert!(
        learned.counters.len() > 150,
        "{} prisms learned",
        learned.counters.len()
    );
    let merged = r.slam.learned_map_merged();
    let total: f64 = merged.counters.values().flat_map(|c| c.iter()).map(|&c| c as f64).sum();
    let best: f64 = learned
        .counters
        .values()
        .flat_map(|c| c.iter())
        .map(|&c| c as f64)
        .sum();
    // Weights sum to 1 whatever the size: the merged map counts like one particle's.
    assert!(
        (total / best - 1.0).abs() < 0.3,
        "merged {total:.0} against best {best:.0}"
    );
}

#[test]
fn the_same_seed_gives_the_same_sizes_and_estimates() {
    let (a, b) = (run(5), run(5));
    assert_eq!(a.counts, b.counts);
    assert_eq!(a.estimates, b.estimates);
    assert_eq!(a.slam.path(), b.slam.path());
    let c = run(6);
    assert_ne!(a.estimates, c.estimates);
}
