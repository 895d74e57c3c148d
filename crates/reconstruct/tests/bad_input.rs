//! Clouds with no level, one level, millimetres, no points; operator files that are wrong.

mod common;

use pointcloud::{Point, VecSource};
use reconstruct::{Config, Error, OperatorInput, reconstruct};

fn run(points: Vec<Point>, op: &OperatorInput) -> Result<reconstruct::Reconstruction, Error> {
    reconstruct(
        &mut VecSource::new("cloud.ply", points),
        &Config::default(),
        op,
        &mut |_, _| {},
    )
}

#[test]
fn a_cloud_without_horizontal_surfaces_has_no_level() {
    // One wall only: points at every height, no floor.
    let points = (0..20_000)
        .map(|k| Point::new((k % 200) as f64 * 0.05, 0.0, (k / 200) as f64 * 0.027))
        .collect();
    let err = run(points, &OperatorInput::default()).err().expect("no floor");
    assert!(matches!(err, Error::NoLevels { .. }));
    assert!(
        err.to_string().contains("cloud.ply") && err.to_string().contains("no floor"),
        "{err}"
    );
    let err = run(vec![Point::new(f64::NAN, 0.0, 0.0)], &OperatorInput::default())
        .err()
        .expect("empty");
    assert!(
        err.to_string().contains("cloud.ply") && err.to_string().contains("no points"),
        "{err}"
    );
}

#[test]
fn one_level_and_a_cloud_in_millimetres() {
    let rec = run(common::scan(1, 200.0, 0.0, 3), &OperatorInput::default()).unwrap();
    assert_eq!(rec.levels.len(), 1);
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    let mm: Vec<Point> = common::scan(1, 50.0, 0.0, 3)
        .into_iter()
        .map(|p| Point::new(p.x * 1000.0, p.y * 1000.0, p.z * 1000.0))
        .collect();
    let warned = match run(mm, &OperatorInput::default()) {
        Ok(rec) => rec.warnings,
        Err(e) => vec![e.to_string()],
    };
    assert!(
        warned
            .iter()
            .any(|w| w.contains("cloud.ply") && w.contains("millimetres")),
        "{warned:?}"
    );
}

#[test]
fn operator_doors_cut_walls_and_bad_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("ops.json");
    std::fs::write(&good, r#"{"doors": [{"level": 0, "point": [10.0, 8.0]}, {"level": 0, "point": [30.0, 30.0]}, {"level": 5, "point": [1.0, 1.0]}]}"#).unwrap();
    let op = OperatorInput::read(&good).unwrap();
    let rec = run(common::scan(1, 200.0, 0.0, 5), &op).unwrap();
    let doors = &rec.levels[0].doors;
    let operator: Vec<_> = doors.iter().filter(|d| d.1).collect();
    assert_eq!(operator.len(), 1, "{doors:?}");
    let [a, b] = operator[0].0;
    assert!(
        (a[1] - 8.0).abs() < 0.05
            && ((a[0] + b[0]) / 2.0 - 10.0).abs() < 0.01
            && ((b[0] - a[0]).abs() - 0.9).abs() < 0.01,
        "{a:?} {b:?}"
    );
    assert!(
        rec.warnings.iter().any(|w| w.contains("no wall within")),
        "{:?}",
        rec.warnings
    );
    assert!(
        rec.warnings.iter().any(|w| w.contains("level 5 was not found")),
        "{:?}",
        rec.warnings
    );
    for (name, text, expect) in [
        ("syntax.json", "{\"doors\": [", "EOF"),
        (
            "field.json",
            r#"{"doors": [{"level": 0, "pt": [1, 2]}]}"#,
            "unknown field",
        ),
        (
            "width.json",
            r#"{"doors": [{"level": 0, "point": [1, 2], "width": 9}]}"#,
            "width",
        ),
        (
            "stairs.json",
            r#"{"stairs": [{"from_level": 0, "to_level": 1, "polygon": [[0, 0]], "bottom_edge": [[0, 0], [1, 0]], "top_edge": [[0, 0], [1, 0]]}]}"#,
            "at least 3",
        ),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let err = OperatorInput::read(&p).unwrap_err();
        assert!(err.contains(name) && err.contains(expect), "{name}: {err}");
    }
}
