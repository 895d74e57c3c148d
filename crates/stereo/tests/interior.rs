//! Stereo inside the simulated office: rectified pairs rendered on its ground floor (textured walls, floor and
//! ceiling, seeded sensor noise) at ground-truth points, looking four ways, matched and fused; the fused points
//! must lie on the plan's surfaces. Neither the building nor these cameras were used to choose any setting.

use stereo::interior::Interior;
use stereo::render::level_camera;
use stereo::{Calibration, FuseParams, Fusion, SgmParams, match_pair, points_from_disparity};

#[test]
fn office_ground_floor_points_lie_on_its_walls() {
    let plan = sim::building::office();
    let level = 0;
    let interior = Interior::new(&plan, level, 5).unwrap();
    assert!(interior.wall_count() > 20, "{} wall segments", interior.wall_count());
    let elevation = plan.elevation(level).unwrap();
    let calib = Calibration {
        focal: 400.0,
        cx: 159.5,
        cy: 119.5,
        doffs: 0.0,
        baseline: 0.2,
        width: 320,
        height: 240,
        ndisp: 96,
    };
    let spots: Vec<[f64; 2]> = plan
        .features_on(level)
        .filter_map(|f| match &f.kind {
            floorplan::FeatureKind::Gtp { point, .. } => Some(*point),
            _ => None,
        })
        .take(3)
        .collect();
    assert_eq!(spots.len(), 3);
    let mut fusion = Fusion::new(FuseParams {
        voxel: 0.03,
        ..FuseParams::default()
    });
    let mut pairs = 0;
    for (i, spot) in spots.iter().enumerate() {
        for k in 0..4 {
            let yaw = k as f64 * std::f64::consts::FRAC_PI_2 + 0.3;
            let pose = level_camera([spot[0], spot[1], elevation + 1.5], yaw, 0.2);
            let (left, right) = interior.render_pair(&calib, &pose, 2.0, (i * 4 + k) as u64);
            let map = match_pair(&left, &right, &SgmParams::new(calib.ndisp)).unwrap();
            let mut points = points_from_disparity(&map, &calib, &left, 5.0);
            for p in &mut points {
                p.position = pose.apply(p.position);
            }
            fusion.add(&points);
            pairs += 1;
        }
    }
    let cloud = fusion.finish();
    let mut errors: Vec<f64> = cloud.iter().map(|p| interior.distance_to_surface(p.position)).collect();
    errors.sort_by(f64::total_cmp);
    let pct = |q: f64| errors[((errors.len() - 1) as f64 * q) as usize];
    eprintln!(
        "{pairs} pairs, {} fused points: distance to the plan's surfaces median {:.4} m, 95th percentile {:.4} m",
        cloud.len(),
        pct(0.5),
        pct(0.95)
    );
    assert!(cloud.len() > 10_000, "{} fused points", cloud.len());
    assert!(pct(0.5) < 0.012, "median {:.4} m", pct(0.5));
    assert!(pct(0.95) < 0.04, "95th percentile {:.4} m", pct(0.95));
}
