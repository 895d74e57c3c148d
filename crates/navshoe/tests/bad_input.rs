//! Bad input: every case gives a clear error or a warning, never a panic.

use navshoe::readers::ReadError;
use navshoe::units::{DEG, UnitError};
use navshoe::{Config, Format, ImuSample, NavError, Warning, navigate, read};
use std::path::PathBuf;

fn data(rel: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/imu")
        .join(rel);
    std::fs::read_to_string(path).unwrap()
}

/// The real 60 Hz recording, in SI units.
fn zupt_fgo() -> Vec<ImuSample> {
    read(Format::ZuptFgo, &data("constrained_zupt_fgo/imuMeasLeft.csv"))
        .unwrap()
        .samples
}

/// Writes samples as a generic CSV with the given units, scaling the values to match them.
fn generic(samples: &[ImuSample], acc_unit: &str, acc_scale: f64, gyro_unit: &str, gyro_scale: f64) -> String {
    let mut text = format!(
        "t [s],ax [{acc_unit}],ay [{acc_unit}],az [{acc_unit}],gx [{gyro_unit}],gy [{gyro_unit}],gz [{gyro_unit}]\n"
    );
    for s in samples {
        let a = s.acc.map(|v| v * acc_scale);
        let g = s.gyro.map(|v| v * gyro_scale);
        text += &format!("{},{},{},{},{},{},{}\n", s.t, a[0], a[1], a[2], g[0], g[1], g[2]);
    }
    text
}

#[test]
fn generic_round_trip_of_a_real_recording_navigates_the_same() {
    let samples = zupt_fgo();
    let text = generic(
        &samples,
        "g",
        1.0 / navshoe::units::STANDARD_GRAVITY,
        "deg/s",
        1.0 / DEG,
    );
    let recording = read(Format::Generic, &text).unwrap();
    assert_eq!(recording.samples.len(), samples.len());
    let a = navigate(&recording, &Config::default()).unwrap();
    let b = navigate(
        &read(Format::ZuptFgo, &data("constrained_zupt_fgo/imuMeasLeft.csv")).unwrap(),
        &Config::default(),
    )
    .unwrap();
    let (pa, pb) = (a.path.last().unwrap().position, b.path.last().unwrap().position);
    assert!(
        (pa[0] - pb[0]).abs() < 1e-6 && (pa[1] - pb[1]).abs() < 1e-6,
        "{pa:?} vs {pb:?}"
    );
}

#[test]
fn gyro_in_deg_s_declared_rad_s_is_caught_at_rest() {
    let text = generic(&zupt_fgo(), "m/s^2", 1.0, "rad/s", 1.0 / DEG);
    let err = read(Format::Generic, &text).map(|_| ()).unwrap_err();
    assert!(
        matches!(err, ReadError::Units(UnitError::GyroTooFastAtRest { .. })),
        "{err}"
    );
    assert!(
        err.to_string().contains("look like deg/s where rad/s is declared"),
        "{err}"
    );
}

#[test]
fn gyro_in_rad_s_declared_deg_s_is_caught_while_walking() {
    let text = generic(&zupt_fgo(), "m/s^2", 1.0, "deg/s", 1.0);
    let err = read(Format::Generic, &text).map(|_| ()).unwrap_err();
    assert!(
        matches!(err, ReadError::Units(UnitError::GyroTooSlowWalking { .. })),
        "{err}"
    );
}

#[test]
fn accelerometer_in_g_declared_m_s2_is_caught_at_rest() {
    let text = generic(
        &zupt_fgo(),
        "m/s^2",
        1.0 / navshoe::units::STANDARD_GRAVITY,
        "rad/s",
        1.0,
    );
    let err = read(Format::Generic, &text).map(|_| ()).unwrap_err();
    assert!(err.to_string().contains("look like g where m/s^2 is declared"), "{err}");
}

#[test]
fn missing_column_names_the_column() {
    let err = read(
        Format::Generic,
        "t [s],ax [m/s^2],ay [m/s^2],az [m/s^2],gx [rad/s],gy [rad/s]\n0,0,0,9.8,0,0\n",
    )
    .map(|_| ())
    .unwrap_err();
    assert_eq!(
        err,
        ReadError::Header {
            line: 1,
            message: "missing column `gz [rad/s, deg/s]` (the header must name t, ax, ay, az, gx, gy, gz with units)"
                .into()
        }
    );
    let err = read(
        Format::Generic,
        "t [s],ax [m/s],ay [m/s^2],az [m/s^2],gx [rad/s],gy [rad/s],gz [rad/s]\n",
    )
    .map(|_| ())
    .unwrap_err();
    assert!(err.to_string().contains("column `ax`: unit `[m/s]`"), "{err}");
}

#[test]
fn short_row_and_bad_number_name_their_line() {
    let text = data("xio_gait_tracking/short_walk.csv");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[9] = "1.0,2.0,3.0".into();
    let err = read(Format::Xio, &lines.join("\n")).map(|_| ()).unwrap_err();
    assert_eq!(
        err,
        ReadError::Columns {
            line: 10,
            expected: 7,
            found: 3
        }
    );
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let cells: Vec<&str> = lines[99].split(',').collect();
    lines[99] = format!("{},x1.5,{}", cells[0], cells[2..].join(","));
    let err = read(Format::Xio, &lines.join("\n")).map(|_| ()).unwrap_err();
    assert_eq!(
        err,
        ReadError::Number {
            line: 100,
            column: "Gyroscope X (deg/s)".into(),
            text: "x1.5".into()
        }
    );
}

#[test]
fn nan_rows_are_dropped_with_a_warning_and_mostly_nan_is_an_error() {
    let text = data("openshoe/OpenShoeDataSet.txt");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for i in [5000, 5001, 20000] {
        lines[i] = "NaN,0,9.8,0,0,0".into();
    }
    let recording = read(Format::OpenShoe, &lines.join("\n")).unwrap();
    assert_eq!(recording.samples.len(), 51_055 - 3);
    assert!(recording.warnings.contains(&Warning::NonFiniteSamples {
        count: 3,
        first_line: 5001
    }));
    // Time keeps counting across dropped rows: sample 5002 (0-based) is still at 5002 / 820 s.
    assert!((recording.samples[5000].t - 5002.0 / 820.0).abs() < 1e-9);
    assert!(navigate(&recording, &Config::default()).unwrap().footfalls.len() > 40);
    let mostly = "nan,0,0,0,0,0\nnan,0,0,0,0,0\n0,0,9.8,0,0,0\n";
    assert!(matches!(
        read(Format::OpenShoe, mostly),
        Err(ReadError::MostlyNonFinite {
            count: 2,
            total: 3,
            first_line: 1
        })
    ));
}

#[test]
fn time_going_backwards_and_gaps() {
    let text =
        "t [ms],ax [g],ay [g],az [g],gx [deg/s],gy [deg/s],gz [deg/s]\n0,0,0,1,0,0,0\n10,0,0,1,0,0,0\n5,0,0,1,0,0,0\n";
    assert_eq!(
        read(Format::Generic, text).unwrap_err(),
        ReadError::TimeBackwards {
            line: 4,
            t: 0.005,
            previous: 0.01
        }
    );
    let mut text = String::from("t [s],ax [g],ay [g],az [g],gx [deg/s],gy [deg/s],gz [deg/s]\n");
    for i in 0..100 {
        let t = if i < 50 { i as f64 * 0.01 } else { 2.0 + i as f64 * 0.01 };
        text += &format!("{t},0,0,1,0,0,0\n");
    }
    let recording = read(Format::Generic, &text).unwrap();
    assert!(
        matches!(recording.warnings[..], [Warning::Gaps { count: 1, line: 52, .. }]),
        "{:?}",
        recording.warnings
    );
}

/// Synthetic samples: rest for `rest_s`, then a foot that never stops moving.
fn restless(rest_s: f64, moving_s: f64) -> navshoe::Recording {
    let rate = 100.0;
    let samples = (0..((rest_s + moving_s) * rate) as usize)
        .map(|i| {
            let t = i as f64 / rate;
            let m = if t < rest_s { 0.0 } else { 1.0 };
            let w = 2.0 * std::f64::consts::PI * 1.3 * t;
            ImuSample {
                t,
                acc: [3.0 * m * w.sin(), 2.0 * m * w.cos(), 9.81 + 4.0 * m * (2.0 * w).sin()],
                gyro: [2.0 * m * w.cos(), 0.5 * m * w.sin(), 0.3 * m],
            }
        })
        .collect();
    navshoe::Recording {
        samples,
        warnings: vec![],
    }
}

#[test]
fn a_sensor_that_never_rests_is_an_error() {
    let err = navigate(&restless(0.0, 20.0), &Config::default())
        .map(|_| ())
        .unwrap_err();
    assert!(matches!(err, NavError::NeverRests { .. }));
    assert!(err.to_string().contains("never rests"), "{err}");
}

#[test]
fn a_long_stretch_without_stance_is_a_warning() {
    let nav = navigate(&restless(1.0, 12.0), &Config::default()).unwrap();
    let warning = nav
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::NoStance { .. }))
        .expect("a NoStance warning");
    let Warning::NoStance { seconds, .. } = warning else {
        unreachable!()
    };
    assert!(*seconds > 10.0, "{warning}");
}

#[test]
fn wrong_layouts_are_named() {
    assert_eq!(
        "csv".parse::<Format>().unwrap_err(),
        "unknown IMU format `csv`: expected one of xio, zupt_fgo, openshoe, generic"
    );
    assert!(matches!(
        read(Format::OpenShoe, "acc_x,acc_y\n1,2\n"),
        Err(ReadError::Header { line: 1, .. })
    ));
    assert!(matches!(read(Format::Xio, ""), Err(ReadError::Empty)));
    let err = read(Format::ZuptFgo, "time,acc_x\n").map(|_| ()).unwrap_err();
    assert!(
        err.to_string().contains("line 1: header: expected `time_index,acc_x"),
        "{err}"
    );
}
