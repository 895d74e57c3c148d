//! The sensor models: message layout, reproducibility, and the drift they produce.

use super::*;
use crate::building::office;
use crate::drift::{Drift, measure};
use crate::walks::{TruePose, TrueWalk, long_walk, short_walk};

/// Drift of a model over a walk, with and without its gyro scale-factor error.
fn drift(m: &SensorModel, walk: &TrueWalk) -> (Drift, Drift) {
    let mut no_scale = m.clone();
    no_scale.gyro_scale = 0.0;
    (
        measure(walk, &m.messages(walk)),
        measure(walk, &no_scale.messages(walk)),
    )
}

#[test]
fn one_message_per_second_aligned_at_zero() {
    let walk = short_walk(&office()).unwrap();
    let msgs = SensorModel::mtw(1).messages(&walk);
    assert_eq!(msgs.len(), walk.duration().floor() as usize + 1);
    for (i, m) in msgs.iter().enumerate() {
        assert_eq!((m.seq, m.t), (i as u64, i as f64));
        assert!((-PI..=PI).contains(&m.heading));
    }
    let m0 = &msgs[0];
    assert_eq!(
        (m0.x, m0.y, m0.z, m0.heading, m0.stairs),
        (0.0, 0.0, 0.0, 0.0, Stairs::None)
    );
}

#[test]
fn seeded_and_reproducible() {
    let walk = short_walk(&office()).unwrap();
    assert!(SensorModel::mtw(4).messages(&walk) == SensorModel::mtw(4).messages(&walk));
    assert!(SensorModel::mtw(4).messages(&walk) != SensorModel::mtw(5).messages(&walk));
    assert_ne!(SensorModel::mtw(4), SensorModel::mtw(5));
}

#[test]
fn mtw_drifts_like_a_consumer_mems() {
    let plan = office();
    let walk = long_walk(&plan).unwrap();
    for seed in 1..=5 {
        let m = SensorModel::mtw(seed);
        assert!((0.005..0.02).contains(&m.gyro_scale.abs()) && (0.01..0.03).contains(&m.step_scale.abs()));
        let (all, no_scale) = drift(&m, &walk);
        // Bias plus random walk alone: 0.5-2 deg/min.
        assert!(
            (0.5..2.0).contains(&no_scale.heading_deg_per_min),
            "seed {seed}: {no_scale:?}"
        );
        // Metres off after an hour: not a gentle simulator.
        assert!(all.max_error_m > 10.0, "seed {seed}: {all:?}");
        assert!(all.final_heading_deg.abs() > 15.0, "seed {seed}: {all:?}");
    }
}

#[test]
fn mti600_drifts_at_most_0_3_deg_per_min() {
    let plan = office();
    for walk in [short_walk(&plan).unwrap(), long_walk(&plan).unwrap()] {
        for seed in [6, 16, 26] {
            let (all, _) = drift(&SensorModel::mti600(seed), &walk);
            assert!(all.heading_deg_per_min <= 0.3, "{} seed {seed}: {all:?}", walk.name);
            assert!(all.max_error_m < 10.0, "{} seed {seed}: {all:?}", walk.name);
        }
    }
}

/// A walker turning on the spot: `turns` full left turns at 90 deg/s, then standing.
fn turning(turns: u32) -> TrueWalk {
    let n = (turns * 40 + 600) as usize;
    let samples = (0..n)
        .map(|i| {
            let h = (i.min(turns as usize * 40) as f64) * PI / 20.0;
            TruePose {
                t: i as f64 / 10.0,
                x: 0.0,
                y: 0.0,
                z: 0.0,
                heading: wrap(h),
                level: 0,
            }
        })
        .collect();
    let start = crate::walks::StartPose {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        heading: 0.0,
        level: 0,
    };
    TrueWalk {
        name: "turning".into(),
        samples,
        gtp_visits: vec![],
        start,
        floors: vec![],
    }
}

#[test]
fn gyro_scale_adds_a_fraction_of_every_turn() {
    let walk = turning(10);
    let mut m = SensorModel::mtw(2);
    m.bias_deg_per_min = 0.0;
    m.bias_walk = 0.0;
    m.heading_walk = 0.0;
    let last = m.messages(&walk).pop().unwrap();
    let expected = m.gyro_scale * 3600.0;
    assert!(
        (last.heading.to_degrees() - expected).abs() < 1e-6,
        "{} vs {expected}",
        last.heading.to_degrees()
    );
    // Standing still, ZUPT keeps the position.
    assert_eq!((last.x, last.y), (0.0, 0.0));
}

#[test]
fn heights_exact_on_floors_and_stairs_flags_follow_the_climb() {
    let walk = short_walk(&office()).unwrap();
    let msgs = SensorModel::mtw(3).messages(&walk);
    let (mut up, mut down) = (0, 0);
    for m in &msgs {
        let truth = &walk.samples[(m.t * 10.0).round() as usize];
        let floor = (truth.z / 3.0 - (truth.z / 3.0).round()).abs() < 1e-9;
        if floor {
            assert_eq!(m.z, truth.z, "t = {}", m.t);
        } else {
            assert!((m.z - truth.z).abs() < 0.3, "t = {}", m.t);
        }
        up += usize::from(m.stairs == Stairs::Up);
        down += usize::from(m.stairs == Stairs::Down);
    }
    // Down one floor, up five, down one: the flags count seconds on flights.
    assert!(
        up > 5 * 2 * 5 && down > 2 * 2 * 5 && up > 2 * down,
        "up {up} down {down}"
    );
}

#[test]
fn step_scale_stretches_distance() {
    let walk = long_walk(&office()).unwrap();
    for m in [SensorModel::mtw(1), SensorModel::mti600(6)] {
        let msgs = m.messages(&walk);
        let reported: f64 = msgs.windows(2).map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y)).sum();
        let truth: f64 = msgs
            .windows(2)
            .map(|w| {
                let (a, b) = (
                    &walk.samples[w[0].seq as usize * 10],
                    &walk.samples[w[1].seq as usize * 10],
                );
                (b.x - a.x).hypot(b.y - a.y)
            })
            .sum();
        let ratio = reported / truth - 1.0;
        assert!(
            (ratio - m.step_scale).abs() < 0.01,
            "{:?}: {ratio} vs {}",
            m.grade,
            m.step_scale
        );
    }
}

#[test]
fn a_walk_is_cut_or_stretched_by_standing_where_it_stopped() {
    let walk = short_walk(&office()).unwrap();
    let messages = SensorModel::mtw(1).messages(&walk);
    let n = messages.len();
    let last = messages[n - 1].clone();
    let long = standing_until(messages.clone(), n + 30);
    assert_eq!(long.len(), n + 30);
    assert_eq!(long[..n], messages[..]);
    for (k, m) in long.iter().enumerate().skip(n) {
        assert_eq!((m.seq, m.t), (k as u64, k as f64));
        assert_eq!(
            (m.x, m.y, m.z, m.heading, m.stairs),
            (last.x, last.y, last.z, last.heading, Stairs::None)
        );
    }
    assert_eq!(standing_until(messages.clone(), 10)[..], messages[..10]);
}

#[test]
fn height_errors_scale_the_stairs_and_offset_each_floor() {
    use crate::generate::walk::{WalkSettings, walk};
    use crate::generate::{Settings, generate};
    let b = generate(&Settings::tuning(4));
    let w = walk(&b, &WalkSettings::suite(1));
    let exact = SensorModel::mtw(3);
    let real = SensorModel::mtw(3).with_height_errors();
    assert!((0.01..0.03).contains(&real.vertical.scale.abs()), "{:?}", real.vertical);
    assert_eq!(
        (real.bias_deg_per_min, real.step_scale),
        (exact.bias_deg_per_min, exact.step_scale)
    );
    let (me, mr) = (exact.messages(&w), real.messages(&w));
    let z0 = w.samples[0].z;
    let mut worst: f64 = 0.0;
    for (e, r) in me.iter().zip(&mr) {
        let truth = &w.samples[(e.t * 10.0).round() as usize];
        if w.floors.iter().any(|f| (truth.z - f).abs() < 1e-6) {
            assert!(
                (e.z - (truth.z - z0)).abs() < 1e-9,
                "the exact unit holds the floor's height"
            );
            worst = worst.max((r.z - e.z).abs());
        }
        assert_eq!(
            (e.x, e.y),
            (r.x, r.y),
            "height errors leave the horizontal output alone"
        );
    }
    // Up to four floors of about 3.5 m at 1-3 % plus a few centimetres per floor.
    assert!(worst > 0.03 && worst < 0.6, "largest floor height error {worst:.3} m");
}

#[test]
fn the_office_walks_read_the_same_with_and_without_floor_elevations() {
    let plan = office();
    let mut walk = short_walk(&plan).unwrap();
    let with = SensorModel::mtw(2).messages(&walk);
    walk.floors.clear();
    assert!(with == SensorModel::mtw(2).messages(&walk));
}
