//! The pipeline on a synthetic two-storey scan: levels, walls, doors and quality targets.

mod common;

use pointcloud::VecSource;
use reconstruct::{Config, OperatorInput, quality, reconstruct};

fn run(points: Vec<pointcloud::Point>, cfg: &Config) -> reconstruct::Reconstruction {
    let mut src = VecSource::new("synthetic", points);
    reconstruct(&mut src, cfg, &OperatorInput::default(), &mut |_, _| {}).unwrap()
}

#[test]
fn two_storeys_meet_the_targets() {
    let rec = run(common::scan(2, 300.0, 0.0, 7), &Config::default());
    let levels: Vec<(f64, f64)> = rec.levels.iter().map(|l| (l.span.floor, l.span.ceiling)).collect();
    assert_eq!(levels.len(), 2, "{levels:?}");
    for (k, (f, c)) in levels.iter().enumerate() {
        assert!(
            (f - 3.0 * k as f64).abs() < 0.03 && (c - (3.0 * k as f64 + 2.7)).abs() < 0.03,
            "{levels:?}"
        );
    }
    for l in &rec.levels {
        eprintln!("doors {:?}", l.doors);
        std::fs::write(
            format!("/tmp/recon-syn-{}.png", l.level),
            reconstruct::render::level_png(l, 900).unwrap(),
        )
        .unwrap();
    }
    let q = quality::evaluate(&rec.plan, &common::reference(2));
    for l in &q.levels {
        eprintln!("{l:?}");
    }
    let s = q.summary();
    assert!(s.completeness >= 0.9, "completeness {}", s.completeness);
    assert!(s.correctness >= 0.9, "correctness {}", s.correctness);
    assert!(s.accuracy_median <= 0.05, "accuracy {}", s.accuracy_median);
    assert!(s.corners.iter().all(|&d| d <= 0.27), "corners {:?}", s.corners);
    assert!(s.doors_found as f64 >= 0.95 * s.doors_reference as f64, "doors {s:?}");
    assert_eq!(s.doors_false, 0, "{s:?}");
}
