//! Filter tests on the synthetic corridor-and-loops walk: determinism, maps copied on write equal
//! deep copies, map weighting beats dead reckoning, bad input never panics.

use super::*;
use crate::synthetic::{Drift, corridor_and_loops};

fn start() -> StartPose {
    StartPose::exact(0.0, 0.0, 0.0, 0.0, 0)
}

fn config(particles: usize, seed: u64) -> FilterConfig {
    FilterConfig {
        particles,
        seed,
        ..FilterConfig::default()
    }
}

fn message(seq: u64, t: f64, x: f64, y: f64, heading: f64) -> NavShoeMessage {
    NavShoeMessage {
        seq,
        t,
        x,
        y,
        z: 0.0,
        heading,
        stairs: Default::default(),
    }
}

fn run(slam: &mut FootSlam, messages: &[NavShoeMessage]) -> Vec<Estimate> {
    messages
        .iter()
        .map(|m| slam.update(m).expect("valid message"))
        .collect()
}

/// Mean horizontal distance between points and the truth, index by index.
fn mean_error(points: impl Iterator<Item = (f64, f64)>, truth: &[[f64; 3]]) -> f64 {
    let errors: Vec<f64> = points
        .zip(truth)
        .map(|((x, y), t)| (x - t[0]).hypot(y - t[1]))
        .collect();
    errors.iter().sum::<f64>() / errors.len() as f64
}

#[test]
fn same_seed_same_estimates_and_shared_maps_equal_deep_copies() {
    let walk = corridor_and_loops(240, Drift::consumer(), 7);
    let mut a = FootSlam::new(config(300, 5), start(), None);
    let mut b = FootSlam::new(config(300, 5), start(), None);
    let mut c = FootSlam::new(config(300, 5), start(), None);
    c.set_map_copy(MapCopy::Deep);
    let (ea, eb, ec) = (
        run(&mut a, &walk.messages),
        run(&mut b, &walk.messages),
        run(&mut c, &walk.messages),
    );
    assert_eq!(ea, eb);
    assert_eq!(ea, ec, "structure sharing must not change a single number");
    assert_eq!(a.path(), c.path());
    assert!(a.stats().resamplings > 0, "the walk should force resampling");
    let other = run(&mut FootSlam::new(config(300, 6), start(), None), &walk.messages);
    assert_ne!(ea, other);
}

#[test]
fn the_map_removes_most_of_the_drift_on_repeated_loops() {
    // 12 minutes of loops with consumer drift: the raw NavShoe ends metres off.
    let walk = corridor_and_loops(720, Drift::consumer(), 11);
    let raw = mean_error(walk.messages.iter().map(|m| (m.x, m.y)), &walk.truth);
    let mut slam = FootSlam::new(config(2000, 3), start(), None);
    run(&mut slam, &walk.messages);
    let path = slam.path();
    assert_eq!(path.len(), walk.messages.len());
    let fused = mean_error(path.iter().map(|p| (p.x, p.y)), &walk.truth);
    assert!(raw > 4.0, "the synthetic drift is too gentle: {raw:.2} m");
    assert!(fused < 0.4 * raw, "fused path {fused:.2} m vs raw {raw:.2} m");
    // Without map weighting (a huge alpha0 makes every factor 1) the cloud only spreads.
    let unweighted = FilterConfig {
        alpha0: 1e9,
        ..config(2000, 3)
    };
    let mut blind = FootSlam::new(unweighted, start(), None);
    run(&mut blind, &walk.messages);
    let blind_error = mean_error(blind.path().iter().map(|p| (p.x, p.y)), &walk.truth);
    eprintln!("raw {raw:.2} fused {fused:.2} unweighted {blind_error:.2}");
    assert!(
        blind_error > 2.0 * fused,
        "unweighted {blind_error:.2} m vs fused {fused:.2} m"
    );
}

#[test]
fn a_path_rebuilt_from_every_eighth_pose_stays_within_centimetres_of_the_full_history() {
    let walk = corridor_and_loops(600, Drift::consumer(), 4);
    let every = |history_every| FilterConfig {
        history_every,
        ..config(1000, 9)
    };
    let (mut full, mut sparse) = (
        FootSlam::new(every(1), start(), None),
        FootSlam::new(every(8), start(), None),
    );
    assert_eq!(
        run(&mut full, &walk.messages),
        run(&mut sparse, &walk.messages),
        "keeping fewer poses must not change the real-time estimates"
    );
    // The rebuild between kept poses, on one line (the smoothed path averages lines, and its lag
    // is counted in kept poses).
    let (a, b) = (full.best_line_path(), sparse.best_line_path());
    assert_eq!(a.len(), walk.messages.len());
    assert_eq!(b.len(), a.len());
    let gaps: Vec<f64> = a.iter().zip(&b).map(|(p, q)| (p.x - q.x).hypot(p.y - q.y)).collect();
    for (i, (p, q)) in a.iter().zip(&b).enumerate() {
        assert_eq!((p.seq, p.level), (q.seq, q.level));
        assert!((p.z - q.z).abs() < 1e-4, "z at {i}: {} vs {}", p.z, q.z);
        if sparse.kept_at.contains(&(i as u32)) || i + 1 == a.len() {
            assert!(gaps[i] < 1e-4, "kept pose {i} is {} m off", gaps[i]);
        }
    }
    let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
    let max = gaps.iter().copied().fold(0.0, f64::max);
    eprintln!("rebuilt path vs full history: mean {mean:.3} m, max {max:.3} m");
    assert!(mean < 0.08 && max < 0.3, "mean {mean:.3} m, max {max:.3} m");
    let (kept, all) = (sparse.live_poses(), full.live_poses());
    eprintln!("live poses: {kept} keeping one in 8, {all} keeping all");
    assert!(kept * 4 < all, "{kept} live poses against {all}");
}

#[test]
fn a_unit_standing_still_keeps_no_poses_and_its_path_stays_where_it_stood() {
    let walk = corridor_and_loops(200, Drift::consumer(), 4);
    let mut slam = FootSlam::new(config(500, 3), start(), None);
    run(&mut slam, &walk.messages);
    let (poses, kept) = (slam.histories.poses_in_use(), slam.kept_at.len());
    assert!(kept > 200 / 8 - 5, "{kept} kept inputs while walking");
    // Half an hour at the last place, with the millimetre jitter of a real unit at rest.
    let last = walk.messages.last().unwrap().clone();
    let standing: Vec<NavShoeMessage> = (1..=1800)
        .map(|k| NavShoeMessage {
            seq: last.seq + k,
            t: last.t + k as f64,
            x: last.x + 0.002 * (k % 3) as f64,
            y: last.y - 0.001 * (k % 2) as f64,
            ..last.clone()
        })
        .collect();
    run(&mut slam, &standing);
    assert_eq!(slam.kept_at.len(), kept, "no pose kept while standing");
    assert_eq!(slam.histories.poses_in_use(), poses, "no pose stored while standing");
    let path = slam.path();
    assert_eq!(path.len(), walk.messages.len() + standing.len());
    // The particle's own noise on the millimetre steps moves it a few centimetres in half an hour.
    let before = &path[walk.messages.len() - 1];
    for p in &path[walk.messages.len()..] {
        let moved = (p.x - before.x).hypot(p.y - before.y);
        assert!(moved < 0.15, "{moved:.3} m from where it stood at seq {}", p.seq);
    }
    // Walking on keeps poses again.
    let t0 = standing.last().unwrap().t;
    let on: Vec<NavShoeMessage> = (1..=16)
        .map(|k| NavShoeMessage {
            seq: last.seq + 1800 + k,
            t: t0 + k as f64,
            x: last.x + 1.2 * k as f64,
            ..last.clone()
        })
        .collect();
    run(&mut slam, &on);
    assert_eq!(slam.kept_at.len(), kept + 2);
}

#[test]
fn learned_map_is_a_usable_prior() {
    let walk = corridor_and_loops(300, Drift::consumer(), 2);
    let mut slam = FootSlam::new(config(200, 1), start(), None);
    run(&mut slam, &walk.messages);
    let learned = slam.learned_map();
    assert_eq!(learned.grid, Some(slam.grid()));
    assert!(
        learned.counters.len() > 50,
        "only {} prisms learned",
        learned.counters.len()
    );
    let merged = slam.learned_map_merged();
    let total = |m: &PriorMap| m.counters.values().flatten().map(|&c| c as f64).sum::<f64>();
    // Every crossing counts on both sides of its face, in both maps (merged: weighted mean).
    assert!((total(&merged) / total(&learned) - 1.0).abs() < 0.3);
    let mut again = FootSlam::new(config(200, 1), start(), Some(Arc::new(learned)));
    assert!(again.update(&walk.messages[0]).is_ok());
}

#[test]
fn non_finite_fields_are_rejected_by_name() {
    let mut slam = FootSlam::new(config(50, 1), start(), None);
    slam.update(&message(0, 0.0, 0.0, 0.0, 0.0)).unwrap();
    let mut m = message(1, 1.0, 1.0, 0.0, 0.0);
    m.y = f64::NAN;
    assert_eq!(slam.update(&m), Err(InputError::NonFinite { field: "y" }));
    m.y = 0.0;
    m.t = f64::INFINITY;
    assert_eq!(slam.update(&m), Err(InputError::NonFinite { field: "t" }));
    m.t = 1.0;
    m.heading = f64::NEG_INFINITY;
    assert_eq!(slam.update(&m), Err(InputError::NonFinite { field: "heading" }));
    // The filter is unchanged and takes the good message.
    assert!(slam.update(&message(1, 1.0, 1.0, 0.0, 0.0)).is_ok());
    assert_eq!(slam.stats().rejected, 3);
}

#[test]
fn heading_outside_pi_is_rejected() {
    let mut slam = FootSlam::new(config(50, 1), start(), None);
    assert_eq!(
        slam.update(&message(0, 0.0, 0.0, 0.0, 3.5)),
        Err(InputError::HeadingOutOfRange { value: 3.5 })
    );
    assert!(slam.update(&message(0, 0.0, 0.0, 0.0, std::f64::consts::PI)).is_ok());
}

#[test]
fn jumps_are_rejected_and_the_next_good_message_is_fused() {
    let mut slam = FootSlam::new(config(50, 1), start(), None);
    slam.update(&message(0, 0.0, 0.0, 0.0, 0.0)).unwrap();
    let err = slam.update(&message(1, 1.0, 10.5, 0.0, 0.0)).unwrap_err();
    assert!(matches!(err, InputError::Jump { metres, seconds } if (metres - 10.5).abs() < 1e-9 && seconds == 1.0));
    assert!(err.to_string().contains("10.5 m"));
    let e = slam.update(&message(2, 2.0, 2.0, 0.0, 0.0)).unwrap();
    assert!((e.x - 2.0).abs() < 0.5);
}

#[test]
fn duplicates_are_ignored_and_out_of_order_rejected() {
    let mut slam = FootSlam::new(config(50, 1), start(), None);
    slam.update(&message(0, 0.0, 0.0, 0.0, 0.0)).unwrap();
    slam.update(&message(5, 1.0, 1.0, 0.0, 0.0)).unwrap();
    assert_eq!(
        slam.update(&message(5, 1.0, 1.0, 0.0, 0.0)),
        Err(InputError::Duplicate { seq: 5 })
    );
    assert_eq!(
        slam.update(&message(3, 2.0, 1.0, 0.0, 0.0)),
        Err(InputError::OutOfOrder { seq: 3, last: 5 })
    );
    assert_eq!(
        slam.update(&message(6, 0.5, 1.0, 0.0, 0.0)),
        Err(InputError::TimeBackwards { t: 0.5, last: 1.0 })
    );
    assert_eq!(slam.stats().duplicates, 1);
    assert_eq!(slam.stats().rejected, 2);
    assert_eq!(slam.path().len(), 2);
}

#[test]
fn a_gap_of_minutes_inflates_the_uncertainty() {
    let run_with_gap = |gap: f64| {
        let mut slam = FootSlam::new(config(500, 4), start(), None);
        slam.update(&message(0, 0.0, 0.0, 0.0, 0.0)).unwrap();
        slam.update(&message(1, 1.0, 1.0, 0.0, 0.0)).unwrap();
        let e = slam.update(&message(2, 1.0 + gap, 60.0, 0.0, 0.0)).unwrap();
        (e, slam.stats().gaps)
    };
    let (short, short_gaps) = run_with_gap(10.0);
    let (long, long_gaps) = run_with_gap(180.0);
    assert_eq!((short_gaps, long_gaps), (0, 1));
    assert!(
        long.radius95 > 2.0 * short.radius95,
        "{} vs {}",
        long.radius95,
        short.radius95
    );
    assert!((long.x - 60.0).abs() < 2.0);
}

#[test]
fn start_uncertainty_spreads_the_cloud_and_bad_config_does_not_panic() {
    let uncertain = StartPose {
        sigma_xy: 1.0,
        sigma_heading: 0.2,
        ..start()
    };
    let mut slam = FootSlam::new(config(2000, 1), uncertain, None);
    let e = slam.update(&message(0, 0.0, 0.0, 0.0, 0.0)).unwrap();
    // 95 % of a 2-D normal with sigma 1 m lies within 2.45 m.
    assert!((e.radius95 - 2.45).abs() < 0.2, "{}", e.radius95);
    let bad = FilterConfig {
        particles_min: 0,
        hexagon_radius: -1.0,
        smoothing_lag: 100_000,
        ..FilterConfig::default()
    };
    let problems = bad.problems();
    assert_eq!(problems.len(), 3, "{problems:?}");
    assert!(
        problems
            .iter()
            .any(|p| p.contains("`smoothing_lag` = 100000 must be at most 256")),
        "{problems:?}"
    );
    let mut slam = FootSlam::new(bad, start(), None);
    assert!(slam.update(&message(0, 0.0, 0.0, 0.0, 0.0)).is_ok());
}

#[test]
fn estimate_follows_a_straight_walk_and_reports_level() {
    let mut slam = FootSlam::new(
        config(200, 1),
        StartPose {
            z: 3.0,
            level: 1,
            ..start()
        },
        None,
    );
    let mut last = None;
    for i in 0..20u64 {
        let mut m = message(i, i as f64, 1.2 * i as f64, 0.0, 0.0);
        m.z = if i < 10 { 0.0 } else { 3.0 };
        last = Some(slam.update(&m).unwrap());
    }
    let e = last.unwrap();
    assert!((e.x - 22.8).abs() < 1.0, "{}", e.x);
    assert_eq!(e.level, 2);
    assert!(e.heading.abs() < 0.2);
}

#[test]
fn a_cloud_with_two_modes_is_reported_at_the_heavier_one_with_an_honest_radius() {
    let mut slam = FootSlam::new(config(1000, 2), start(), None);
    let first = message(0, 0.0, 0.0, 0.0, 0.0);
    slam.update(&first).expect("valid");
    // 60 % of the weight in one room around (0, 0), 40 % in the next room around (0, 4): their
    // weighted mean (0, 1.6) lies in the wall between them.
    let n = slam.particles.len();
    for (i, p) in slam.particles.iter_mut().enumerate() {
        let jitter = 0.3 * ((i * 7919 % 101) as f64 / 100.0 - 0.5);
        let (y, weight) = if i < 600 {
            (0.0, 0.6 / 600.0)
        } else {
            (4.0, 0.4 / 400.0)
        };
        p.pos = [jitter, y + jitter, 0.0];
        p.weight = weight;
    }
    assert_eq!(n, 1000);
    let e = slam.estimate(&first, OffsetSum::of(&slam.particles));
    assert!(e.x.hypot(e.y) < 0.3, "the estimate lies in the heavier mode: {e:?}");
    assert_eq!(e.modes, 2);
    assert!((e.mode_weight - 0.6).abs() < 1e-9, "{e:?}");
    assert!(e.mode_radius95 < 0.5, "{e:?}");
    // 95 % of all the weight is only within reach of the other room too.
    assert!(e.radius95 > 3.5 && !e.converged, "{e:?}");
}

#[test]
fn the_smoothed_path_is_no_worse_than_the_real_time_estimates_nor_the_best_line() {
    let walk = corridor_and_loops(600, Drift::consumer(), 5);
    let mut slam = FootSlam::new(config(1000, 4), start(), None);
    let estimates = run(&mut slam, &walk.messages);
    let rt = mean_error(estimates.iter().map(|e| (e.x, e.y)), &walk.truth);
    let smoothed = mean_error(slam.path().iter().map(|p| (p.x, p.y)), &walk.truth);
    let best = mean_error(slam.best_line_path().iter().map(|p| (p.x, p.y)), &walk.truth);
    eprintln!("real time {rt:.3} m, smoothed {smoothed:.3} m, best line {best:.3} m");
    assert!(smoothed <= rt, "smoothed {smoothed:.3} m vs real time {rt:.3} m");
    assert!(smoothed <= best, "smoothed {smoothed:.3} m vs best line {best:.3} m");
}

#[test]
fn at_a_lag_of_minutes_the_smoothed_path_is_still_no_worse_than_real_time() {
    // The loops of this walk come round every two minutes, so half a minute of lag (the default)
    // is better here than four minutes (1.29 against 1.32 m; docs/footslam.md, "The smoother's
    // lag"); both must stay below real time.
    let walk = corridor_and_loops(600, Drift::consumer(), 5);
    let config = FilterConfig {
        smoothing_lag: 32,
        ..config(1000, 4)
    };
    let mut slam = FootSlam::new(config, start(), None);
    let estimates = run(&mut slam, &walk.messages);
    let rt = mean_error(estimates.iter().map(|e| (e.x, e.y)), &walk.truth);
    let smoothed = mean_error(slam.path().iter().map(|p| (p.x, p.y)), &walk.truth);
    eprintln!("real time {rt:.3} m, smoothed at a lag of 32 {smoothed:.3} m");
    assert!(smoothed <= rt, "smoothed {smoothed:.3} m vs real time {rt:.3} m");
}
