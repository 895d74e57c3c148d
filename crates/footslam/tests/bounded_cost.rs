//! One message never costs more than a bounded amount of work and memory, whatever its gap, jump
//! or height change (`footslam::bounds`): a gap of `t + 1e10 s` used to blur every particle by
//! 3 km and trace it through thousands of prisms, 2.2 GB for one update at 10,000 particles.

use footslam::MAX_BLUR_METRES;
use footslam::synthetic::{Drift, corridor_and_loops};
use footslam::{FilterConfig, FootSlam, InputError, NavShoeMessage, StartPose};

const PARTICLES: usize = 1000;

/// A filter after two minutes of the synthetic corridor walk, and the walk's last message.
fn walked() -> (FootSlam, NavShoeMessage) {
    let config = FilterConfig {
        particles: PARTICLES,
        seed: 3,
        ..FilterConfig::default()
    };
    let mut slam = FootSlam::new(config, StartPose::exact(0.0, 0.0, 0.0, 0.0, 0), None);
    let messages = corridor_and_loops(120, Drift::consumer(), 3).messages;
    for m in &messages {
        slam.update(m).unwrap();
    }
    (slam, messages.last().unwrap().clone())
}

/// What one message did: bytes the filter grew by, the farthest a particle is from the cloud's
/// mean before it, and the estimate.
fn after(slam: &mut FootSlam, m: &NavShoeMessage) -> (usize, f64, footslam::Estimate) {
    let before = slam.memory_bytes();
    let e = slam.update(m).expect("fused");
    let spread = slam
        .particles()
        .iter()
        .map(|p| (p.x - e.x).hypot(p.y - e.y))
        .fold(0.0, f64::max);
    (slam.memory_bytes().saturating_sub(before), spread, e)
}

#[test]
fn a_gap_of_1e10_seconds_widens_the_cloud_once_by_a_bounded_amount() {
    let (mut slam, last) = walked();
    let gap = NavShoeMessage {
        seq: last.seq + 1,
        t: last.t + 1e10,
        ..last.clone()
    };
    let (grown, spread, e) = after(&mut slam, &gap);
    // Unbounded, each particle was blurred by 3 km and traced through some 4,000 prisms: about
    // 100 MB for 1,000 particles. Bounded: a few map tiles per particle at most.
    assert!(grown < 4_000_000, "one message grew the filter by {grown} bytes");
    // The cloud is widened around the last fix by at most a few sigma of the bounded blur.
    assert!(spread < 6.0 * MAX_BLUR_METRES + 5.0, "spread {spread:.1} m");
    assert!(e.radius95 > 1.0, "the cloud was widened: {:.2} m", e.radius95);
    assert!(e.x.is_finite() && e.heading.is_finite());
    // The filter goes on as before.
    let next = NavShoeMessage {
        seq: gap.seq + 1,
        t: gap.t + 1.0,
        x: gap.x + 1.0,
        ..gap.clone()
    };
    let (grown, _, _) = after(&mut slam, &next);
    assert!(grown < 2_000_000, "{grown} bytes");
    assert_eq!(slam.stats().gaps, 1);
}

#[test]
fn a_jump_across_a_gap_is_relocated_not_traced_and_an_absurd_one_is_refused() {
    let (mut slam, last) = walked();
    // 30 km in a day: believable for the jump check, far too long to trace.
    let far = NavShoeMessage {
        seq: last.seq + 1,
        t: last.t + 86_400.0,
        x: last.x + 30_000.0,
        ..last.clone()
    };
    let before = slam.particles();
    let (grown, _, _) = after(&mut slam, &far);
    assert!(grown < 4_000_000, "{grown} bytes");
    assert_eq!(slam.stats().relocations, 1);
    // A day's heading drift turns the 30 km any way: every particle lands 30 km from where it was.
    for (a, b) in before.iter().zip(slam.particles()) {
        let d = (b.x - a.x).hypot(b.y - a.y);
        assert!((d - 30_000.0).abs() < 1_000.0, "{d}");
    }
    // 1e9 m after 1e10 s: no unit moves further than 36 km, whatever the gap.
    let absurd = NavShoeMessage {
        seq: far.seq + 1,
        t: far.t + 1e10,
        x: far.x + 1e9,
        ..far.clone()
    };
    assert!(matches!(slam.update(&absurd), Err(InputError::Jump { .. })));
    assert_eq!(slam.stats().rejected, 1);
}

#[test]
fn a_huge_height_change_costs_no_more_and_reports_a_level() {
    let (mut slam, last) = walked();
    // 20 km up in a day, with the stairs flag saying nothing: the height decides, no layer is
    // traced one by one, and the level is a number, not an overflow.
    let up = NavShoeMessage {
        seq: last.seq + 1,
        t: last.t + 86_400.0,
        z: last.z + 20_000.0,
        ..last.clone()
    };
    let (grown, _, e) = after(&mut slam, &up);
    assert!(grown < 4_000_000, "{grown} bytes");
    assert_eq!(slam.stats().relocations, 1);
    assert_eq!(slam.stats().stairs_contradictions, 1, "a climb without the flag");
    assert_eq!(e.level, (20_000.0f64 / 3.0).round() as i32);
    // A normal step after it is traced again.
    let step = NavShoeMessage {
        seq: up.seq + 1,
        t: up.t + 1.0,
        x: up.x + 1.2,
        ..up.clone()
    };
    assert!(slam.update(&step).is_ok());
    assert_eq!(slam.stats().relocations, 1);
}
