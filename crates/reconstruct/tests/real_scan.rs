//! The real room scan (iPad LiDAR, 52,586 points). Its z axis points down: the largest
//! horizontal surface (the floor, 22,933 points in 10 cm) lies at the top, tables 1 m above it
//! lie below it. Read as it is, the pipeline says so; read with `--up -z` it finds the room.

use pointcloud::{ReadOptions, UpAxis, open};
use reconstruct::{Config, OperatorInput, Reconstruction, reconstruct};
use std::path::Path;

fn path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/pointclouds/dardavesis_430_db.ply")
}

/// The scan read with `options`, reconstructed with the default configuration.
fn reconstruct_read_with(options: &ReadOptions) -> Reconstruction {
    let mut cloud = open(path(), options).unwrap();
    reconstruct(
        &mut cloud,
        &Config::default(),
        &OperatorInput::default(),
        &mut |_, _| {},
    )
    .unwrap()
}

#[test]
fn read_as_it_is_the_scan_is_reported_upside_down() {
    let rec = reconstruct_read_with(&ReadOptions::default());
    assert!(
        rec.warnings
            .iter()
            .any(|w| w.contains("dardavesis_430_db.ply") && w.contains("upside down")),
        "{:?}",
        rec.warnings
    );
}

#[test]
fn the_rooms_walls_are_found() {
    let rec = reconstruct_read_with(&ReadOptions {
        up: UpAxis::NegZ,
        ..ReadOptions::default()
    });
    for l in &rec.levels {
        eprintln!(
            "level {} floor {:.2} ceiling {:.2} found {}",
            l.level, l.span.floor, l.span.ceiling, l.span.ceiling_found
        );
        for w in &l.walls {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            eprintln!(
                "  wall {:?} -> {:?} len {:.2} angle {:.1}",
                w[0],
                w[1],
                dx.hypot(dy),
                dy.atan2(dx).to_degrees().rem_euclid(180.0)
            );
        }
        std::fs::write(
            format!("/tmp/recon-real-{}.png", l.level),
            reconstruct::render::level_png(l, 900).unwrap(),
        )
        .unwrap();
    }
    eprintln!("{:?}", rec.warnings);
    // One level; the room is turned about 61 degrees in the scan frame and its walls are square.
    assert_eq!(rec.levels.len(), 1);
    let walls = &rec.levels[0].walls;
    assert!(walls.len() >= 4, "{walls:?}");
    let length = |w: &[[f64; 2]; 2]| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
    assert!(walls.iter().map(length).fold(0.0, f64::max) > 6.0, "the long side wall");
    for w in walls {
        let angle = (w[1][1] - w[0][1])
            .atan2(w[1][0] - w[0][0])
            .to_degrees()
            .rem_euclid(90.0);
        assert!((angle - 61.0).abs() < 3.0, "wall {w:?} at {angle} deg (mod 90)");
    }
}
