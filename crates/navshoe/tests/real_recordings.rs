//! What NavShoe must reach on the real recordings in `../shared/data/imu` (drift, ZUPT and
//! step detection), asserted.

use navshoe::evaluate::{Alignment, horizontal_errors, horizontal_length, rms};
use navshoe::{Config, Format, Navigation, Recording, Warning, navigate, read};
use std::path::PathBuf;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/imu")
        .join(rel)
}

fn load(format: Format, rel: &str) -> (Recording, Navigation) {
    let path = data(rel);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (shared/ must sit beside the repository)", path.display()));
    let recording = read(format, &text).unwrap();
    let navigation = navigate(&recording, &Config::default()).unwrap();
    (recording, navigation)
}

fn xy(nav: &Navigation) -> Vec<[f64; 2]> {
    nav.path.iter().map(|p| [p.position[0], p.position[1]]).collect()
}

/// Longest swing (footfall end to next start) over the median swing: a missed stance would
/// merge two swings and a stance into one, more than doubling it.
fn longest_swing(nav: &Navigation) -> f64 {
    let mut swings: Vec<f64> = nav.footfalls.windows(2).map(|w| w[1].start - w[0].end).collect();
    swings.sort_by(f64::total_cmp);
    swings.last().unwrap() / swings[swings.len() / 2]
}

#[test]
fn xio_closed_loop_ends_within_15_cm_of_its_start() {
    let (recording, nav) = load(Format::Xio, "xio_gait_tracking/short_walk.csv");
    assert!(
        recording
            .warnings
            .iter()
            .any(|w| matches!(w, Warning::DuplicateTimestamps { count: 205, .. }))
    );
    let (a, b) = (nav.path[0].position, nav.path.last().unwrap().position);
    let closure = (0..3).map(|k| (b[k] - a[k]).powi(2)).sum::<f64>().sqrt();
    let length = horizontal_length(&xy(&nav));
    println!(
        "xio: closure {closure:.3} m over {length:.1} m, {} footfalls",
        nav.footfalls.len()
    );
    assert!(closure <= 0.15, "closure {closure:.3} m");
    assert!(
        (22.0..28.0).contains(&length),
        "loop length {length:.1} m, expected about 25"
    );
    assert!(nav.footfalls.len() >= 15, "{} footfalls", nav.footfalls.len());
    let swing = longest_swing(&nav);
    assert!(swing < 1.6, "a stance was missed: a swing {swing:.2} x the median");
}

/// Ground-truth columns of positionGt.csv: (x, y) of one foot, per IMU sample.
fn truth(column: usize) -> Vec<[f64; 2]> {
    let text = std::fs::read_to_string(data("constrained_zupt_fgo/positionGt.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            [v[column], v[column + 1]]
        })
        .collect()
}

#[test]
fn zupt_fgo_left_foot_within_half_a_metre_rms_of_motion_capture() {
    let (recording, nav) = load(Format::ZuptFgo, "constrained_zupt_fgo/imuMeasLeft.csv");
    let skipped = recording.samples.len() - nav.path.len();
    let est = xy(&nav);
    // 10 s at 60 Hz fix the start heading; the capture frame is mirrored (left-handed) with
    // respect to the IMU's right-handed frame, so the alignment reflects y.
    let fit = 600;
    let rms_against = |column: usize, mirror: bool| {
        let truth = &truth(column)[skipped..];
        let a = Alignment::start_pose(&est, truth, fit, mirror);
        rms(&horizontal_errors(&est, truth, &a))
    };
    let (left, right) = (rms_against(1, true), rms_against(4, true));
    let unmirrored = rms_against(1, false);
    println!("zupt_fgo: rms vs left {left:.3} m, vs right {right:.3} m, unmirrored {unmirrored:.3} m");
    assert!(left <= 0.5, "horizontal RMS {left:.3} m");
    assert!(
        left < right,
        "the left IMU should match the left foot: {left:.3} vs {right:.3}"
    );
    assert!(
        unmirrored > 2.0 * left,
        "the mirror finding no longer holds: {unmirrored:.3}"
    );
    let length = horizontal_length(&est);
    assert!((60.0..67.0).contains(&length), "path length {length:.1} m, truth 63.4");
    assert!(longest_swing(&nav) < 1.6);
}

#[test]
fn openshoe_every_step_has_a_stance() {
    let (recording, nav) = load(Format::OpenShoe, "openshoe/OpenShoeDataSet.txt");
    assert_eq!(recording.samples.len(), 51_055);
    let f = &nav.footfalls;
    let swing = longest_swing(&nav);
    // Strides of the walk proper: between the first and the last long rest.
    let strides: Vec<f64> = f.windows(2).map(|w| w[1].start - w[0].start).collect();
    let walking: Vec<f64> = strides.iter().copied().filter(|s| *s < 1.5).collect();
    let cadence = 60.0 * walking.len() as f64 / walking.iter().sum::<f64>();
    println!(
        "openshoe: {} footfalls, cadence {cadence:.1} strides/min, longest swing {swing:.2} x median",
        f.len()
    );
    assert!(swing < 1.6, "a step without stance: a swing {swing:.2} x the median");
    assert!((48..=56).contains(&f.len()), "{} footfalls", f.len());
    assert!((55.0..62.0).contains(&cadence), "cadence {cadence:.1}");
    // The walk is a figure of eight back to its start.
    let (a, b) = (nav.path[0].position, nav.path.last().unwrap().position);
    let closure = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    println!(
        "openshoe: closure {closure:.2} m over {:.1} m",
        horizontal_length(&xy(&nav))
    );
}

#[test]
fn messages_come_once_per_second_with_increasing_seq() {
    let (recording, nav) = load(Format::Xio, "xio_gait_tracking/short_walk.csv");
    let expected = recording.duration().floor() as usize + 1;
    assert!(
        nav.messages.len().abs_diff(expected) <= 1,
        "{} messages for {:.1} s",
        nav.messages.len(),
        recording.duration()
    );
    for (i, pair) in nav.messages.windows(2).enumerate() {
        assert_eq!(pair[1].seq, i as u64 + 1);
        let dt = pair[1].t - pair[0].t;
        assert!((0.98..1.02).contains(&dt), "interval {dt}");
        assert!(pair[1].heading.abs() <= std::f64::consts::PI);
    }
    // The level walk never reports stairs.
    assert!(nav.messages.iter().all(|m| m.stairs == navshoe_message::Stairs::None));
}
