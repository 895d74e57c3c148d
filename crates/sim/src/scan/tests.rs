//! The synthetic scan: exact counts, what is left out (glass, doors, unscanned rooms), noise.

use super::*;
use crate::building::office;

fn cfg(points: u64, noise_m: f64) -> ScanConfig {
    ScanConfig {
        points,
        noise_m,
        ..ScanConfig::default()
    }
}

/// Distance from p to segment ab.
fn dist(p: Point2, a: Point2, b: Point2) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[test]
fn exact_count_and_reproducible() {
    let plan = office();
    let scan = Scan::new(&plan, cfg(100_000, 0.015));
    assert_eq!(scan.len(), 100_000);
    assert_eq!(scan.points().count(), 100_000);
    let again = Scan::new(&plan, cfg(100_000, 0.015));
    assert!(scan.points().take(2000).eq(again.points().take(2000)));
    let other = Scan::new(
        &plan,
        ScanConfig {
            seed: 2,
            ..cfg(100_000, 0.015)
        },
    );
    assert!(!scan.points().take(100).eq(other.points().take(100)));
}

/// The segments less 5 cm at each end.
fn trim(segs: &[(Point2, Point2)]) -> Vec<(Point2, Point2)> {
    segs.iter()
        .map(|(a, b)| {
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let t = |u: f64| [a[0] + u / len * (b[0] - a[0]), a[1] + u / len * (b[1] - a[1])];
            (t(0.05), t(len - 0.05))
        })
        .collect()
}

#[test]
fn glass_walls_and_door_openings_are_empty_walls_are_not() {
    let plan = office();
    let scan = Scan::new(&plan, cfg(400_000, 0.0));
    let pts: Vec<ScanPoint> = scan.points().collect();
    let lines = |pred: &dyn Fn(&FeatureKind) -> bool, level: i32| -> Vec<(Point2, Point2)> {
        plan.features_on(level)
            .filter(|f| pred(&f.kind))
            .flat_map(|f| match &f.kind {
                FeatureKind::Wall { line, .. } | FeatureKind::Door { line } => {
                    line.windows(2).map(|w| (w[0], w[1])).collect()
                }
                _ => vec![],
            })
            .collect()
    };
    let glass = |k: &FeatureKind| matches!(k, FeatureKind::Wall { material: Some(m), .. } if m == "glass");
    let door = |k: &FeatureKind| matches!(k, FeatureKind::Door { .. });
    let concrete = |k: &FeatureKind| matches!(k, FeatureKind::Wall { material: Some(m), .. } if m == "concrete");
    for level in 0..=1 {
        let z = plan.level_z(level).unwrap();
        let near = |segs: &[(Point2, Point2)], p: &ScanPoint, h: (f64, f64)| {
            (z + h.0..z + h.1).contains(&p.z) && segs.iter().any(|s| dist([p.x, p.y], s.0, s.1) < 0.01)
        };
        let (g, d, c) = (lines(&glass, level), lines(&door, level), lines(&concrete, level));
        assert!(!g.is_empty() && !d.is_empty());
        // Glass is not seen (away from its ends, where it meets concrete).
        assert_eq!(
            pts.iter().filter(|p| near(&trim(&g), p, (0.1, 2.6))).count(),
            0,
            "glass on level {level}"
        );
        // Door openings are empty between the jambs (not at the jambs, where the wall ends).
        assert_eq!(
            pts.iter().filter(|p| near(&trim(&d), p, (0.05, 2.0))).count(),
            0,
            "doors on level {level}"
        );
        assert!(
            pts.iter().filter(|p| near(&d, p, (2.1, 2.7))).count() > 100,
            "lintels on level {level}"
        );
        assert!(
            pts.iter().filter(|p| near(&c, p, (0.1, 2.6))).count() > 10_000,
            "walls on level {level}"
        );
    }
}

#[test]
fn unscanned_rooms_have_no_floor_and_some_offices_are_skipped() {
    let plan = office();
    let scan = Scan::new(&plan, cfg(300_000, 0.0));
    let offices: Vec<&floorplan::Feature> = plan
        .features
        .iter()
        .filter(|f| matches!(&f.kind, FeatureKind::Room { name: Some(n), .. } if n == "Office"))
        .collect();
    let scanned = offices
        .iter()
        .filter(|f| scan.scanned_rooms.contains(f.id.as_ref().unwrap()))
        .count();
    let share = scanned as f64 / offices.len() as f64;
    assert!(
        (0.55..0.85).contains(&share),
        "{scanned} of {} offices scanned",
        offices.len()
    );
    let pts: Vec<ScanPoint> = scan.points().collect();
    for f in plan
        .features
        .iter()
        .filter(|f| matches!(f.kind, FeatureKind::Room { .. }))
    {
        let FeatureKind::Room { polygon, closed, .. } = &f.kind else {
            unreachable!()
        };
        let z = plan.level_z(f.level).unwrap();
        let floor_pts = pts
            .iter()
            .filter(|p| (p.z - z).abs() < 1e-9 && inside(polygon, [p.x, p.y]))
            .count();
        let id = f.id.clone().unwrap();
        if *closed || !scan.scanned_rooms.contains(&id) {
            assert_eq!(floor_pts, 0, "{id}");
        } else {
            assert!(floor_pts > 0, "{id}");
        }
    }
}

#[test]
fn noise_stairs_and_clutter() {
    let plan = office();
    let scan = Scan::new(&plan, cfg(300_000, 0.02));
    let pts: Vec<ScanPoint> = scan.points().collect();
    // Ceiling points of the level-1 corridor away from walls: their z spread is the noise.
    let ceiling = 3.0 + 3.0 - SLAB;
    let zs: Vec<f64> = pts
        .iter()
        .filter(|p| (p.z - ceiling).abs() < 0.1 && (10.0..60.0).contains(&p.x) && (7.3..8.7).contains(&p.y))
        .map(|p| p.z)
        .collect();
    let mean = zs.iter().sum::<f64>() / zs.len() as f64;
    let sd = (zs.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / zs.len() as f64).sqrt();
    assert!(
        zs.len() > 500 && (sd - 0.02).abs() < 0.003,
        "{} points, sd {sd}",
        zs.len()
    );
    // Stair treads between floors, inside the stairwells.
    let on_stairs = pts
        .iter()
        .filter(|p| (p.x < 6.0 || p.x > 64.0) && p.y > 10.5 && (p.z / 3.0).fract().abs() > 0.1)
        .count();
    assert!(on_stairs > 1000, "{on_stairs}");
    // Desks: horizontal points at 0.75 m above a floor inside offices.
    let desks = pts
        .iter()
        .filter(|p| ((p.z + 3.0).rem_euclid(3.0) - 0.75).abs() < 0.05 && p.y < 6.5)
        .count();
    assert!(desks > 200, "{desks}");
}

/// A point with distinct coordinates and channels.
const POINT: ScanPoint = ScanPoint {
    x: 1.5,
    y: -2.0,
    z: 0.25,
    r: 1,
    g: 2,
    b: 255,
};

#[test]
fn ply_encoding() {
    let h = ply_header(3);
    assert!(h.starts_with("ply\nformat binary_little_endian 1.0\n") && h.contains("element vertex 3\n"));
    assert!(h.ends_with("property uchar blue\nend_header\n"));
    let rec = POINT.ply_record();
    assert_eq!(&rec[0..4], &1.5f32.to_le_bytes());
    assert_eq!(&rec[4..8], &(-2.0f32).to_le_bytes());
    assert_eq!(&rec[12..], &[1, 2, 255]);
}

#[test]
fn cloud_is_the_streamed_points_with_their_colour() {
    let p = pointcloud::Point::from(POINT);
    assert_eq!((p.x, p.y, p.z, p.rgb), (1.5, -2.0, 0.25, Some([1, 2, 255])));
    let scan = Scan::new(&office(), cfg(5_000, 0.015));
    let cloud = scan.cloud();
    assert_eq!(cloud.len(), 5_000);
    for (c, s) in cloud.iter().zip(scan.points()) {
        assert_eq!((c.x, c.y, c.z, c.rgb), (s.x, s.y, s.z, Some([s.r, s.g, s.b])));
    }
}
