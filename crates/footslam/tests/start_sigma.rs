//! A start sigma that is negative or not a number: named by `StartPose::problems` (tools refuse it),
//! and never a panic or a NaN in the filter (a negative sigma counts by its size, a non-finite one
//! as an exact start).

use footslam::{FilterConfig, FootSlam, NavShoeMessage, StartPose};

fn first_estimate(start: StartPose) -> footslam::Estimate {
    let config = FilterConfig {
        particles: 2000,
        seed: 4,
        ..FilterConfig::default()
    };
    let m = NavShoeMessage {
        seq: 0,
        t: 0.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
        heading: 0.0,
        stairs: Default::default(),
    };
    FootSlam::new(config, start, None).update(&m).unwrap()
}

#[test]
fn bad_start_sigmas_are_named_and_never_poison_the_cloud() {
    let start = |sigma_xy, sigma_heading| StartPose {
        sigma_xy,
        sigma_heading,
        ..StartPose::exact(1.0, 2.0, 0.0, 0.3, 0)
    };
    assert!(start(0.5, 0.26).problems().is_empty());
    assert_eq!(
        start(-1.0, f64::NAN).problems(),
        vec![
            "start `sigma_xy` = -1 must be a number of metres of at least 0",
            "start `sigma_heading` = NaN must be a number of radians of at least 0",
        ]
    );
    let e = first_estimate(start(f64::INFINITY, f64::NAN));
    // The weighted mean of 2,000 equal positions, to rounding.
    assert!(
        (e.x - 1.0).abs() < 1e-9 && (e.y - 2.0).abs() < 1e-9 && e.radius95 < 1e-9,
        "a non-finite sigma: an exact start, {e:?}"
    );
    let negative = first_estimate(start(-1.0, -0.2));
    let positive = first_estimate(start(1.0, 0.2));
    assert_eq!(negative, positive, "a negative sigma counts by its size");
    assert!((positive.radius95 - 2.45).abs() < 0.2, "{}", positive.radius95);
}
