//! The simulator's scan of the six-level office building (`sim::scan`): glass
//! walls left out, 70 % of the offices scanned, cupboards and desks, 1.5 cm noise. Measured
//! against the building's own plan.

use floorplan::{FeatureKind, FloorPlan, Point2};
use pointcloud::VecSource;
use reconstruct::{Config, OperatorInput, Reconstruction, quality, reconstruct};
use sim::scan::{Scan, ScanConfig};
use std::sync::OnceLock;

/// The building, its scan and the reconstruction, computed once for all tests here.
fn office() -> &'static (FloorPlan, Scan, Reconstruction) {
    static ONCE: OnceLock<(FloorPlan, Scan, Reconstruction)> = OnceLock::new();
    ONCE.get_or_init(reconstruct_office)
}

fn reconstruct_office() -> (FloorPlan, Scan, Reconstruction) {
    let plan = sim::building::office();
    let scan = Scan::new(
        &plan,
        ScanConfig {
            points: 1_500_000,
            ..ScanConfig::default()
        },
    );
    let points = scan.cloud();
    let mut src = VecSource::new("office", points);
    let cfg = Config {
        first_level: -1,
        ..Config::default()
    };
    let rec = reconstruct(&mut src, &cfg, &OperatorInput::default(), &mut |_, _| {}).unwrap();
    (plan, scan, rec)
}

#[test]
fn office_scan_meets_the_targets() {
    let (plan, scan, rec) = office();
    let plan = plan.clone();
    eprintln!("levels {:?}", rec.levels.iter().map(|l| l.span).collect::<Vec<_>>());
    eprintln!("warnings {:?}", rec.warnings);
    assert_eq!(rec.levels.len(), 6, "six levels, basement to level 4");
    for (l, want) in rec.levels.iter().zip(-1..=4) {
        assert_eq!(l.level, want);
        assert!(
            (l.span.floor - 3.0 * want as f64).abs() < 0.05,
            "level {want} floor {}",
            l.span.floor
        );
        std::fs::write(
            format!("/tmp/recon-office-{want}.png"),
            reconstruct::render::level_png(l, 1400).unwrap(),
        )
        .unwrap();
    }
    // The plan is one the prior pipeline accepts (every door on walls, stairs on both levels).
    if let Err(e) = floorplan::validate::check(&rec.plan) {
        panic!("the reconstructed plan does not validate: {e}");
    }
    // Over the whole plan, the rooms that were not scanned count as missed.
    let whole = quality::evaluate(&rec.plan, &plan).summary();
    eprintln!("whole plan {whole:?}");
    assert!(whole.completeness >= 0.75, "{whole:?}");
    // Over what the scan saw: the boundaries of the scanned rooms, corridors and stairwells.
    let q = quality::evaluate_seen(&rec.plan, &plan, &|level, p| seen(&plan, &scan.scanned_rooms, level, p));
    for l in &q.levels {
        eprintln!("{l:?}");
    }
    let s = q.summary();
    eprintln!("summary {s:?}");
    print_missed_and_false_doors(&rec.plan, &plan, &scan.scanned_rooms);
    assert!(
        s.completeness_without_glass >= 0.9,
        "completeness {}",
        s.completeness_without_glass
    );
    assert!(s.correctness >= 0.9, "correctness {}", s.correctness);
    assert!(s.accuracy_median <= 0.05, "accuracy {}", s.accuracy_median);
    assert!(s.corners.iter().all(|&d| d <= 0.27), "corners {:?}", s.corners);
    // Measured 156 of 156, none false: the doors beside glass and corners are found by their
    // lintels (139 of 156 by wall gaps alone).
    assert!(s.doors_found as f64 >= 0.95 * s.doors_reference as f64, "doors {s:?}");
    assert!((s.doors_false as f64) <= 0.03 * s.doors_reference as f64, "doors {s:?}");
}

/// A point on the boundary (within 15 cm) of a room the scanner went into.
fn seen(plan: &floorplan::FloorPlan, scanned: &[String], level: i32, p: [f64; 2]) -> bool {
    plan.features_on(level).any(|f| match (&f.kind, &f.id) {
        (floorplan::FeatureKind::Room { polygon, .. }, Some(id)) if scanned.contains(id) => {
            polygon.windows(2).any(|w| dist_to_segment(p, w[0], w[1]) <= 0.15)
        }
        _ => false,
    })
}

fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (d, q) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let t = ((q[0] * d[0] + q[1] * d[1]) / (d[0] * d[0] + d[1] * d[1]).max(1e-12)).clamp(0.0, 1.0);
    (q[0] - t * d[0]).hypot(q[1] - t * d[1])
}

fn door_centres(plan: &floorplan::FloorPlan, level: i32) -> Vec<[f64; 2]> {
    plan.features_on(level)
        .filter_map(|f| match &f.kind {
            floorplan::FeatureKind::Door { line } if line.len() >= 2 => {
                let (a, b) = (line[0], line[line.len() - 1]);
                Some([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])])
            }
            _ => None,
        })
        .collect()
}

/// Where the doors went wrong, for whoever tunes the detector.
fn print_missed_and_false_doors(rec: &floorplan::FloorPlan, reference: &floorplan::FloorPlan, scanned: &[String]) {
    for level in reference.levels.iter().map(|l| l.level) {
        let (r, f) = (door_centres(reference, level), door_centres(rec, level));
        let near = |p: [f64; 2], set: &[[f64; 2]]| set.iter().any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) <= 0.5);
        for p in r
            .iter()
            .filter(|p| seen(reference, scanned, level, **p) && !near(**p, &f))
        {
            eprintln!("missed door level {level} at ({:.2}, {:.2})", p[0], p[1]);
        }
        for p in f.iter().filter(|p| !near(**p, &r)) {
            eprintln!("false door level {level} at ({:.2}, {:.2})", p[0], p[1]);
        }
    }
}

/// from_level, to_level, polygon, bottom edge, top edge.
type StairsRecord = (i32, i32, Vec<Point2>, [Point2; 2], [Point2; 2]);

fn stairs_of(plan: &FloorPlan) -> Vec<StairsRecord> {
    plan.features
        .iter()
        .filter_map(|f| match &f.kind {
            FeatureKind::Stairs {
                polygon,
                from_level,
                to_level,
                bottom_edge,
                top_edge,
            } => Some((*from_level, *to_level, polygon.clone(), *bottom_edge, *top_edge)),
            _ => None,
        })
        .collect()
}

fn mean(points: &[Point2]) -> Point2 {
    let pts = &points[..points.len() - usize::from(points.len() > 1 && points.first() == points.last())];
    let n = pts.len() as f64;
    let s = pts.iter().fold([0.0; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
    [s[0] / n, s[1] / n]
}

fn dist(a: Point2, b: Point2) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Both dog-leg staircases between every pair of levels, from the treads alone: the polygon's
/// centre and the midpoints of the bottom and top edges within 0.3 m of the building's.
#[test]
fn both_staircases_are_found_between_every_pair_of_levels() {
    let (plan, _, rec) = office();
    let reference = stairs_of(plan);
    let found = stairs_of(&rec.plan);
    assert_eq!(reference.len(), 10, "two staircases, five flights of levels");
    for (from, to, polygon, bottom, top) in &reference {
        let candidates: Vec<_> = found.iter().filter(|s| s.0 == *from && s.1 == *to).collect();
        assert_eq!(candidates.len(), 2, "level {from} -> {to}: {candidates:?}");
        let best = candidates
            .iter()
            .min_by(|a, b| dist(mean(&a.2), mean(polygon)).total_cmp(&dist(mean(&b.2), mean(polygon))))
            .unwrap();
        let errors = [
            dist(mean(&best.2), mean(polygon)),
            dist(mean(&best.3), mean(bottom)),
            dist(mean(&best.4), mean(top)),
        ];
        eprintln!(
            "stairs {from} -> {to} at ({:.1}, {:.1}): centre {:.2} m, bottom edge {:.2} m, top edge {:.2} m off",
            mean(polygon)[0],
            mean(polygon)[1],
            errors[0],
            errors[1],
            errors[2]
        );
        assert!(
            errors.iter().all(|&e| e <= 0.3),
            "stairs {from} -> {to}: errors {errors:?}: {best:?}"
        );
    }
}

/// Scanned offices come out as rooms: a reconstructed room whose centre lies in the office and
/// whose area is within 10 % of it.
#[test]
fn scanned_offices_are_rooms() {
    let (plan, scan, rec) = office();
    let rooms: Vec<(i32, Vec<Point2>)> = rec
        .plan
        .features
        .iter()
        .filter_map(|f| match &f.kind {
            FeatureKind::Room { polygon, .. } => Some((f.level, polygon.clone())),
            _ => None,
        })
        .collect();
    let (mut offices, mut found) = (0, 0);
    for f in &plan.features {
        let (FeatureKind::Room { polygon, name, .. }, Some(id)) = (&f.kind, &f.id) else {
            continue;
        };
        if name.as_deref() != Some("Office") || !scan.scanned_rooms.contains(id) {
            continue;
        }
        offices += 1;
        let (lo, hi) = bounds(polygon);
        let matched = rooms.iter().any(|(level, r)| {
            let c = mean(r);
            *level == f.level
                && (lo[0]..=hi[0]).contains(&c[0])
                && (lo[1]..=hi[1]).contains(&c[1])
                && (area(r) / area(polygon) - 1.0).abs() <= 0.1
        });
        found += usize::from(matched);
    }
    eprintln!(
        "rooms: {} written, {found} of {offices} scanned offices matched",
        rooms.len()
    );
    assert!(offices > 50);
    // Measured 37 of 85: the other offices merge with a neighbour whose partition was not found
    // whole, or leak through a gap into a region that is not a rectangle (docs/reconstruction.md).
    assert!(found as f64 >= 0.4 * offices as f64, "{found} of {offices}");
}

fn bounds(ring: &[Point2]) -> (Point2, Point2) {
    let lo = ring.iter().fold([f64::MAX; 2], |m, p| [m[0].min(p[0]), m[1].min(p[1])]);
    let hi = ring.iter().fold([f64::MIN; 2], |m, p| [m[0].max(p[0]), m[1].max(p[1])]);
    (lo, hi)
}

fn area(ring: &[Point2]) -> f64 {
    0.5 * ring
        .windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum::<f64>()
        .abs()
}
