//! The real room scan (iPad LiDAR, 52,586 points, z up): one level, and the room's walls.

use pointcloud::{ReadOptions, open};
use reconstruct::{Config, OperatorInput, reconstruct};
use std::path::Path;

#[test]
fn the_rooms_walls_are_found() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/pointclouds/dardavesis_430_db.ply");
    let mut cloud = open(&path, &ReadOptions::default()).unwrap();
    let rec = reconstruct(&mut cloud, &Config::default(), &OperatorInput::default(), &mut |_, _| {}).unwrap();
    for l in &rec.levels {
        eprintln!("level {} floor {:.2} ceiling {:.2} found {}", l.level, l.span.floor, l.span.ceiling, l.span.ceiling_found);
        for w in &l.walls {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            eprintln!("  wall {:?} -> {:?} len {:.2} angle {:.1}", w[0], w[1], dx.hypot(dy), dy.atan2(dx).to_degrees().rem_euclid(180.0));
        }
        std::fs::write(format!("/tmp/recon-real-{}.png", l.level), reconstruct::render::level_png(l, 900).unwrap()).unwrap();
    }
    eprintln!("{:?}", rec.warnings);
}
