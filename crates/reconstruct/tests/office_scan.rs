//! The simulator's scan of the six-level office building (crates/sim, issue 4 part 7): glass
//! walls left out, 70 % of the offices scanned, cupboards and desks, 1.5 cm noise. Measured
//! against the building's own plan.

use pointcloud::{Point, VecSource};
use reconstruct::{Config, OperatorInput, quality, reconstruct};
use sim::scan::{Scan, ScanConfig};

#[test]
fn office_scan_meets_the_targets() {
    let plan = sim::building::office();
    let scan = Scan::new(&plan, ScanConfig { points: 1_500_000, ..ScanConfig::default() });
    let points: Vec<Point> = scan.points().map(|p| Point { x: p.x, y: p.y, z: p.z, rgb: Some([p.r, p.g, p.b]) }).collect();
    let mut src = VecSource::new("office", points);
    let cfg = Config { first_level: -1, ..Config::default() };
    let rec = reconstruct(&mut src, &cfg, &OperatorInput::default(), &mut |_, _| {}).unwrap();
    assert_eq!(rec.levels.len(), 6, "six levels, basement to level 4");
    for (l, want) in rec.levels.iter().zip(-1..=4) {
        assert_eq!(l.level, want);
        assert!((l.span.floor - 3.0 * want as f64).abs() < 0.05, "level {want} floor {}", l.span.floor);
        std::fs::write(format!("/tmp/recon-office-{want}.png"), reconstruct::render::level_png(l, 1400).unwrap()).unwrap();
    }
    let q = quality::evaluate(&rec.plan, &plan);
    for l in &q.levels {
        eprintln!("{l:?}");
    }
    let s = q.summary();
    eprintln!("summary {s:?}");
    assert!(s.completeness_without_glass >= 0.9, "completeness {}", s.completeness_without_glass);
    assert!(s.correctness >= 0.9, "correctness {}", s.correctness);
    assert!(s.accuracy_median <= 0.05, "accuracy {}", s.accuracy_median);
    assert!(s.corners.iter().all(|&d| d <= 0.27), "corners {:?}", s.corners);
    assert!(s.doors_found as f64 >= 0.95 * s.doors_reference as f64, "doors {s:?}");
}
