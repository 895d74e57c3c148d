//! Converts clouds and reads the octree back as a loader would: every point stored exactly
//! once, inside its node's cube, inner nodes Poisson-disk thinned at their level's spacing,
//! the hierarchy chunked with proxies, metadata consistent.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use potree::reader::{Node, Octree};
use potree::{Bounds, Error, Options, Point};
use rand::{RngExt, SeedableRng, rngs::StdRng};

/// A seeded two-storey scan: two slabs and four walls of a 12 x 8 m room, with colour.
fn room(n: usize, seed: u64) -> Vec<Point> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let (x, y, z) = (
                rng.random_range(0.0..12.0),
                rng.random_range(0.0..8.0),
                rng.random_range(0.0..6.0),
            );
            let position = match rng.random_range(0..6) {
                0 => [x, y, 0.0],
                1 => [x, y, 3.0],
                2 => [x, 0.0, z],
                3 => [x, 8.0, z],
                4 => [0.0, y, z],
                _ => [12.0, y, z],
            };
            Point {
                position,
                rgb: Some([rng.random_range(0..256), rng.random_range(0..256), 300]),
            }
        })
        .collect()
}

fn convert(points: &[Point], dir: &Path, options: &Options) -> potree::Summary {
    let chunks = points.chunks(1000).map(|c| Ok::<_, String>(c.to_vec()));
    potree::convert(chunks, None, dir, options, |_| {}).expect("conversion succeeds")
}

/// Integer grid coordinates and colour, the exact content a point must keep.
fn key(p: &Point, octree: &Octree) -> ([i64; 3], [u16; 3]) {
    let m = &octree.metadata;
    let q = [0, 1, 2].map(|a| ((p.position[a] - m.offset[a]) / m.scale[a]).round() as i64);
    (q, p.rgb.unwrap_or([0; 3]))
}

#[test]
fn every_point_is_stored_once_inside_its_node() {
    let dir = tempfile::tempdir().unwrap();
    // A dense 10 cm cluster (a scanner left standing) forces a deep tree: more than one
    // hierarchy chunk; small chunks force several data chunks.
    let mut points = room(40_000, 1);
    let mut rng = StdRng::seed_from_u64(11);
    points.extend((0..20_000).map(|_| Point {
        position: [0, 1, 2].map(|_| 5.0 + rng.random_range(0.0..0.1)),
        rgb: Some([1, 2, 3]),
    }));
    let options = Options {
        max_leaf_points: 300,
        max_chunk_points: 8_000,
        ..Options::default()
    };
    let summary = convert(&points, dir.path(), &options);
    let octree = Octree::open(dir.path()).unwrap();

    assert_eq!(summary.points, 60_000);
    assert_eq!(octree.metadata.points, 60_000);
    // The cluster's 20,000 points share one cell of the counting grid (37.5 cm here): it is
    // split on disk, never indexed whole, so the memory is bounded by the chunk size.
    assert!(
        summary.largest_chunk_points <= 8_000,
        "{} points indexed at once",
        summary.largest_chunk_points
    );
    assert!(summary.largest_chunk_points > 1_000, "{}", summary.largest_chunk_points);
    assert!(
        summary.depth > 4,
        "depth {} does not exercise hierarchy proxies",
        summary.depth
    );
    assert!(
        octree.nodes.iter().any(|n| n.was_proxy),
        "no node was reached through a proxy"
    );
    assert_eq!(octree.nodes.len(), summary.nodes);

    let mut stored = Vec::new();
    for node in &octree.nodes {
        let tolerance = octree.metadata.scale[0];
        for p in octree.points(node).unwrap() {
            for a in 0..3 {
                assert!(
                    p.position[a] >= node.bounds.min[a] - tolerance && p.position[a] <= node.bounds.max[a] + tolerance,
                    "node {}: point {:?} outside {:?}",
                    node.name,
                    p.position,
                    node.bounds
                );
            }
            stored.push(key(&p, &octree));
        }
    }
    let mut input: Vec<_> = points.iter().map(|p| key(p, &octree)).collect();
    input.sort();
    stored.sort();
    assert_eq!(stored, input, "the octree does not hold exactly the input points");

    let octree_len = std::fs::metadata(dir.path().join("octree.bin")).unwrap().len();
    assert_eq!(octree_len, summary.octree_bytes);
    assert_eq!(octree_len, 60_000 * 18, "18 bytes a point: int32 x3 + uint16 x3");
}

#[test]
fn tree_structure_and_metadata_match_potree() {
    let dir = tempfile::tempdir().unwrap();
    let points = room(30_000, 2);
    let summary = convert(
        &points,
        dir.path(),
        &Options {
            max_leaf_points: 500,
            ..Options::default()
        },
    );
    let octree = Octree::open(dir.path()).unwrap();
    let m = &octree.metadata;

    // The bounding box is a cube over the 12 x 8 x 6 m room, anchored at its minimum.
    let b = &m.bounding_box;
    for a in 0..3 {
        assert!(
            (b.max[a] - b.min[a] - 12.0).abs() < 1e-9,
            "axis {a} edge {}",
            b.max[a] - b.min[a]
        );
        assert!(b.min[a].abs() < 0.01);
    }
    assert!((m.spacing - 12.0 / 128.0).abs() < 1e-12);
    assert_eq!(m.scale, [0.001; 3]);
    assert_eq!(m.offset, b.min);
    assert_eq!(m.hierarchy.step_size, 4);
    assert_eq!(m.hierarchy.depth, summary.depth);
    let names: Vec<_> = m.attributes.iter().map(|a| (a.name.as_str(), a.size)).collect();
    assert_eq!(names, [("position", 12), ("rgb", 6)]);
    assert_eq!(m.attributes[1].max, [255.0, 255.0, 300.0]);

    // Every child in a mask is a node; every node but the root has its parent.
    let by_name: HashMap<&str, &Node> = octree.nodes.iter().map(|n| (n.name.as_str(), n)).collect();
    for node in &octree.nodes {
        for bit in 0..8 {
            if node.child_mask & (1 << bit) != 0 {
                assert!(
                    by_name.contains_key(format!("{}{bit}", node.name).as_str()),
                    "{} lacks child {bit}",
                    node.name
                );
            }
        }
        if node.name != "r" {
            let parent = by_name[&node.name[..node.name.len() - 1]];
            let bit = node.name.as_bytes()[node.name.len() - 1] - b'0';
            assert!(
                parent.child_mask & (1 << bit) != 0,
                "{} is not in its parent's mask",
                node.name
            );
        }
        // Leaves keep at most max_leaf_points (no duplicate points here).
        if node.child_mask == 0 {
            assert!(node.num_points <= 500, "leaf {} holds {}", node.name, node.num_points);
        }
    }
}

#[test]
fn inner_nodes_are_thinned_to_their_spacing() {
    let dir = tempfile::tempdir().unwrap();
    let points = room(40_000, 3);
    convert(
        &points,
        dir.path(),
        &Options {
            max_leaf_points: 2_000,
            ..Options::default()
        },
    );
    let octree = Octree::open(dir.path()).unwrap();
    let inner: Vec<_> = octree
        .nodes
        .iter()
        .filter(|n| n.child_mask != 0 && n.key.level <= 1)
        .collect();
    assert!(!inner.is_empty());
    for node in inner {
        let spacing = octree.metadata.spacing / f64::from(1u32 << node.key.level);
        let pts = octree.points(node).unwrap();
        assert!(pts.len() > 100, "node {} holds only {} points", node.name, pts.len());
        let mut closest = f64::INFINITY;
        for (i, p) in pts.iter().enumerate() {
            for q in &pts[i + 1..] {
                let d2: f64 = (0..3).map(|a| (p.position[a] - q.position[a]).powi(2)).sum();
                closest = closest.min(d2);
            }
        }
        // Coordinates are rounded to 1 mm, so allow two grid steps.
        assert!(
            closest.sqrt() >= spacing - 0.002,
            "node {}: points {} m apart, spacing {spacing}",
            node.name,
            closest.sqrt()
        );
    }
}

fn shared_data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel)
}

#[test]
fn real_ipad_scan_converts_through_the_readers() {
    let path = shared_data("pointclouds/dardavesis_430_db.ply");
    let mut cloud = pointcloud::open(&path, &pointcloud::ReadOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = potree::convert_source(&mut cloud, dir.path(), &Options::default(), |_| {}).unwrap();
    assert_eq!(summary.points, 52_586);
    assert!(summary.has_rgb);
    let octree = Octree::open(dir.path()).unwrap();
    let total: u64 = octree.nodes.iter().map(|n| u64::from(n.num_points)).sum();
    assert_eq!(total, 52_586);
    // The metadata's position range is the scan's tight bounds; the room is metres across.
    let position = &octree.metadata.attributes[0];
    let extent: Vec<f64> = (0..3).map(|a| position.max[a] - position.min[a]).collect();
    assert!(
        extent.iter().any(|&e| e > 5.0) && extent.iter().all(|&e| e < 50.0),
        "extent {extent:?}"
    );
    let root = &octree.nodes[0];
    assert_eq!(root.name, "r");
    assert!(root.num_points > 1_000, "root holds {} points", root.num_points);
}

#[test]
fn bad_input_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let mut points = room(10, 4);
    points[7].position[1] = f64::NAN;
    let chunks = vec![Ok::<_, String>(points)];
    match potree::convert(chunks, None, dir.path(), &Options::default(), |_| {}) {
        Err(Error::NonFinite {
            index: 7, axis: 'y', ..
        }) => {}
        other => panic!("expected NonFinite at point 7, got {other:?}"),
    }

    let empty: Vec<Result<Vec<Point>, String>> = vec![Ok(vec![])];
    assert!(matches!(
        potree::convert(empty, None, dir.path(), &Options::default(), |_| {}),
        Err(Error::Empty)
    ));

    let failing = vec![Ok(room(5, 5)), Err("line 12: bad float".to_string())];
    let err = potree::convert(failing, None, dir.path(), &Options::default(), |_| {}).unwrap_err();
    assert_eq!(err.to_string(), "input chunk 1: line 12: bad float");

    let small = Bounds {
        min: [0.0; 3],
        max: [1.0; 3],
    };
    let err = potree::convert(
        vec![Ok::<_, String>(room(50, 6))],
        Some(small),
        dir.path(),
        &Options::default(),
        |_| {},
    );
    assert!(matches!(err, Err(Error::OutsideBounds { .. })), "{err:?}");
}

#[test]
fn damaged_octree_is_reported_with_the_file() {
    let dir = tempfile::tempdir().unwrap();
    convert(
        &room(5_000, 7),
        dir.path(),
        &Options {
            max_leaf_points: 200,
            ..Options::default()
        },
    );
    let hierarchy = dir.path().join("hierarchy.bin");
    let bytes = std::fs::read(&hierarchy).unwrap();
    std::fs::write(&hierarchy, &bytes[..bytes.len() - 30]).unwrap();
    let err = Octree::open(dir.path()).unwrap_err();
    assert!(err.to_string().contains("hierarchy.bin"), "{err}");
}
