//! A posed sequence with known geometry: a textured box room rendered from several poses (rectified pairs with
//! seeded sensor noise), written as PNGs with a calib.txt and a poses file, matched and fused; the fused cloud's
//! points must lie on the room's surfaces, and the written LAZ must read back. The room, camera and poses here
//! were not used to choose the matcher's settings (those come from the Motorcycle pair).

use std::fmt::Write as _;
use std::path::Path;

use stereo::render::{BoxRoom, level_camera};
use stereo::{Calibration, FuseParams, PosesFile, SgmParams, fuse_sequence, write_cloud};

fn calibration() -> Calibration {
    Calibration {
        focal: 600.0,
        cx: 199.5,
        cy: 149.5,
        doffs: 0.0,
        baseline: 0.2,
        width: 400,
        height: 300,
        ndisp: 96,
    }
}

/// Writes the sequence into `dir` and returns the poses file's path.
fn write_sequence(dir: &Path, room: &BoxRoom, calib: &Calibration) -> std::path::PathBuf {
    use std::f64::consts::PI;
    let cameras = [
        ([2.5, 1.0, 1.3], PI / 2.0, 0.0),
        ([2.5, 3.0, 1.4], -PI / 2.0, 0.15),
        ([1.2, 2.0, 1.2], 0.0, 0.1),
        ([3.8, 2.0, 1.5], PI, 0.25),
        ([2.0, 2.0, 1.3], PI / 4.0, -0.2),
        ([3.0, 1.5, 1.3], -3.0 * PI / 4.0, 0.3),
    ];
    std::fs::write(dir.join("calib.txt"), calib.to_text()).unwrap();
    let mut poses = String::from("# left right r11 r12 r13 r21 r22 r23 r31 r32 r33 tx ty tz\n");
    for (i, &(position, yaw, pitch)) in cameras.iter().enumerate() {
        let pose = level_camera(position, yaw, pitch);
        let (left, right) = room.render_pair(calib, &pose, 2.0, 100 + i as u64);
        left.write_png(&dir.join(format!("left_{i}.png"))).unwrap();
        right.write_png(&dir.join(format!("right_{i}.png"))).unwrap();
        write!(poses, "left_{i}.png right_{i}.png").unwrap();
        for v in pose.rotation.iter().flatten().chain(&pose.translation) {
            write!(poses, " {v:.12}").unwrap();
        }
        poses.push('\n');
    }
    let path = dir.join("poses.txt");
    std::fs::write(&path, poses).unwrap();
    path
}

#[test]
fn fused_box_room_lies_on_its_walls() {
    let dir = tempfile::tempdir().unwrap();
    let room = BoxRoom {
        size: [5.0, 4.0, 2.6],
        seed: 7,
    };
    let calib = calibration();
    let poses_path = write_sequence(dir.path(), &room, &calib);

    let poses = PosesFile::read(&poses_path).unwrap();
    let calib_path = dir.path().join("calib.txt");
    let calib = Calibration::read(&calib_path).unwrap();
    let mut done = Vec::new();
    let (cloud, stats) = fuse_sequence(
        &poses,
        &calib_path,
        &calib,
        &SgmParams::new(calib.ndisp),
        FuseParams::default(),
        4.5,
        |i| done.push(i),
    )
    .unwrap();
    assert_eq!(done, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(stats.pairs, 6);

    let mut errors: Vec<f64> = cloud.iter().map(|p| room.distance_to_surface(p.position)).collect();
    errors.sort_by(f64::total_cmp);
    let pct = |q: f64| errors[((errors.len() - 1) as f64 * q) as usize];
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    eprintln!(
        "{stats:?}: surface error median {:.4} m, 95th percentile {:.4} m, mean {:.4} m, max {:.3} m",
        pct(0.5),
        pct(0.95),
        mean,
        pct(1.0)
    );
    // 2 cm voxels on the walls seen: tens of thousands.
    assert!(cloud.len() > 20_000, "fused points: {}", cloud.len());
    assert!(pct(0.5) < 0.01, "median distance to the walls {:.4} m", pct(0.5));
    assert!(pct(0.95) < 0.04, "95th percentile {:.4} m", pct(0.95));
    assert!(mean < 0.015, "mean {:.4} m", mean);

    let laz = dir.path().join("cloud.laz");
    write_cloud(&laz, &cloud).unwrap();
    let mut reader = las::Reader::from_path(&laz).unwrap();
    assert!(reader.header().point_format().is_compressed);
    let data = reader.read_all().unwrap();
    let back: Vec<las::Point> = data.points().map(|p| p.unwrap()).collect();
    assert_eq!(back.len(), cloud.len());
    let worst = back
        .iter()
        .zip(&cloud)
        .map(|(b, p)| {
            (b.x - p.position[0])
                .abs()
                .max((b.y - p.position[1]).abs())
                .max((b.z - p.position[2]).abs())
        })
        .fold(0.0, f64::max);
    assert!(worst <= 0.0006, "LAZ round trip moves points by {worst} m");
}

#[test]
fn missing_image_and_mismatched_calibration_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let room = BoxRoom {
        size: [5.0, 4.0, 2.6],
        seed: 3,
    };
    let calib = calibration();
    let poses_path = write_sequence(dir.path(), &room, &calib);
    std::fs::remove_file(dir.path().join("right_3.png")).unwrap();
    let e = PosesFile::read(&poses_path).unwrap_err().to_string();
    assert!(
        e.contains("poses.txt:5: field `right`: image") && e.ends_with("right_3.png does not exist"),
        "{e}"
    );

    let poses_path = write_sequence(dir.path(), &room, &calib);
    let poses = PosesFile::read(&poses_path).unwrap();
    let wrong = Calibration {
        width: 640,
        ..calib.clone()
    };
    let e = fuse_sequence(
        &poses,
        Path::new("calib.txt"),
        &wrong,
        &SgmParams::new(96),
        FuseParams::default(),
        4.5,
        |_| {},
    )
    .unwrap_err()
    .to_string();
    assert_eq!(
        e,
        "calib.txt: the calibration is for 640x300 images but the images are 400x300"
    );
}
