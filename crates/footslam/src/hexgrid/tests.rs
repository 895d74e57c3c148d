//! Tests of the grid: geometry, and traversal against dense sampling of the segment.

use super::*;
use proptest::prelude::*;

fn grid() -> HexGrid {
    HexGrid::new(0.5, 0.5, -0.25)
}

fn at(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [
        a[0] + s * (b[0] - a[0]),
        a[1] + s * (b[1] - a[1]),
        a[2] + s * (b[2] - a[2]),
    ]
}

/// The crossings of a..b are a chain of face neighbours from prism_of(a) to the prism holding b,
/// and every sampled point of the segment lies in the (closed) prism the crossings claim for it.
fn check_traversal(g: &HexGrid, a: [f64; 3], b: [f64; 3]) -> Result<(), TestCaseError> {
    let crossings = g.traverse(a, b);
    let mut current = g.prism_of(a);
    let mut last_t = 0.0;
    for (i, c) in crossings.iter().enumerate() {
        prop_assert_eq!(c.from, current, "crossing {} does not start where the last ended", i);
        prop_assert_eq!(g.neighbour(c.from, c.face), c.to);
        prop_assert!(c.t >= last_t && c.t <= 1.0, "t out of order: {} after {}", c.t, last_t);
        if i > 0 {
            prop_assert!(c.to != crossings[i - 1].from, "crossing {} goes straight back", i);
        }
        current = c.to;
        last_t = c.t;
    }
    prop_assert!(
        g.contains_closed(current, b, 1e-9),
        "segment does not end in the last prism"
    );
    // Dense samples, plus both sides of every crossing.
    let mut samples: Vec<f64> = (0..=4000).map(|i| i as f64 / 4000.0).collect();
    samples.extend(
        crossings
            .iter()
            .flat_map(|c| [c.t, (c.t - 1e-7).max(0.0), (c.t + 1e-7).min(1.0)]),
    );
    for s in samples {
        let p = at(a, b, s);
        // The prism claimed at s: after every crossing at or before s (a crossing at exactly s
        // is on the shared face, so both its sides hold the point).
        let claimed = crossings
            .iter()
            .take_while(|c| c.t <= s)
            .last()
            .map_or(g.prism_of(a), |c| c.to);
        prop_assert!(
            g.contains_closed(claimed, p, 1e-6),
            "point at s = {} ({:?}) is not in claimed prism {:?}",
            s,
            p,
            claimed
        );
    }
    Ok(())
}

/// Vertex k of the hexagon `(q, r)`: pointy-top, at angle 30 + 60 k degrees.
fn vertex(g: &HexGrid, q: i32, r: i32, k: u8) -> [f64; 2] {
    let [cx, cy] = g.centre_xy(PrismId { q, r, layer: 0 });
    let angle = (30.0 + 60.0 * k as f64).to_radians();
    [cx + g.radius * angle.cos(), cy + g.radius * angle.sin()]
}

#[test]
fn centres_map_back_to_their_prism() {
    let g = grid();
    for q in -6..=6 {
        for r in -6..=6 {
            for layer in -3..=3 {
                let id = PrismId { q, r, layer };
                assert_eq!(g.prism_of(g.centre(id)), id);
            }
        }
    }
}

#[test]
fn neighbours_lie_across_each_face() {
    let g = grid();
    let id = PrismId { q: 2, r: -3, layer: 1 };
    let c = g.centre(id);
    for k in 0..6u8 {
        let n = g.centre(g.neighbour(id, Face(k)));
        let angle = (60.0 * k as f64).to_radians();
        let step = SQRT3 * g.radius;
        assert!((n[0] - c[0] - step * angle.cos()).abs() < 1e-12);
        assert!((n[1] - c[1] - step * angle.sin()).abs() < 1e-12);
        assert_eq!(g.neighbour(g.neighbour(id, Face(k)), Face(k).opposite()), id);
    }
    assert!((g.centre(g.neighbour(id, Face::TOP))[2] - c[2] - g.layer_height).abs() < 1e-12);
    assert_eq!(g.neighbour(g.neighbour(id, Face::TOP), Face::BOTTOM), id);
}

#[test]
fn straight_corridor_crosses_one_side_per_hexagon() {
    let g = grid();
    // Along +x through the centres: every sqrt(3) r one crossing of face 0.
    let crossings = g.traverse([0.0, 0.0, 0.0], [10.0 * SQRT3 * 0.5, 0.0, 0.0]);
    assert_eq!(crossings.len(), 10);
    assert!(crossings.iter().all(|c| c.face == Face(0)));
    assert!((crossings[0].t - 0.05).abs() < 1e-12);
}

#[test]
fn through_a_vertex_into_the_third_hexagon_is_one_crossing() {
    let g = grid();
    let v = vertex(&g, 0, 0, 0);
    // Vertex 0 of (0, 0) is shared with (1, 0) and (0, 1). Direction 40 degrees leads into (0, 1).
    for (degrees, expected_face) in [(40.0f64, 1u8), (20.0, 0)] {
        let u = [degrees.to_radians().cos(), degrees.to_radians().sin()];
        let a = [v[0] - 0.2 * u[0], v[1] - 0.2 * u[1], 0.0];
        let b = [v[0] + 0.2 * u[0], v[1] + 0.2 * u[1], 0.0];
        let crossings = g.traverse(a, b);
        assert_eq!(crossings.len(), 1, "{degrees} degrees: {crossings:?}");
        assert_eq!(crossings[0].face, Face(expected_face));
        assert!((crossings[0].t - 0.5).abs() < 1e-9);
        check_traversal(&g, a, b).unwrap();
    }
}

#[test]
fn along_an_edge_stays_in_one_hexagon_and_is_deterministic() {
    let g = grid();
    // The edge between (1, 0) and (0, 1) runs from vertex 0 of (0, 0) at 30 degrees.
    let v = vertex(&g, 0, 0, 0);
    let w = vertex(&g, 1, 0, 1);
    let a = [v[0] - 0.3 * (w[0] - v[0]), v[1] - 0.3 * (w[1] - v[1]), 0.0];
    let b = [v[0] + 0.7 * (w[0] - v[0]), v[1] + 0.7 * (w[1] - v[1]), 0.0];
    let first = g.traverse(a, b);
    assert_eq!(first, g.traverse(a, b));
    assert_eq!(first.len(), 1, "{first:?}");
    check_traversal(&g, a, b).unwrap();
}

#[test]
fn stairs_cross_top_faces() {
    let g = grid();
    let crossings = g.traverse([0.0, 0.0, 0.0], [0.0, 0.0, 3.0]);
    assert_eq!(crossings.len(), 6);
    assert!(crossings.iter().all(|c| c.face == Face::TOP));
    let down = g.traverse([0.0, 0.0, 3.0], [0.0, 0.0, 0.0]);
    assert!(down.iter().all(|c| c.face == Face::BOTTOM));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn random_segments_match_dense_sampling(
        ax in -4.0..4.0f64, ay in -4.0..4.0f64, az in -1.0..1.0f64,
        bx in -4.0..4.0f64, by in -4.0..4.0f64, bz in -1.0..1.0f64,
    ) {
        check_traversal(&grid(), [ax, ay, az], [bx, by, bz])?;
    }

    #[test]
    fn segments_through_vertices_match_dense_sampling(
        q in -3..3i32, r in -3..3i32, k in 0..6u8,
        degrees in 0.0..360.0f64, before in 0.01..2.0f64, after in 0.01..2.0f64, z in -0.2..0.2f64,
        snap in 0..12u32,
    ) {
        let g = grid();
        let v = vertex(&g, q, r, k);
        // Often exactly along an edge direction (multiples of 30 degrees), otherwise any angle.
        let angle = if snap < 6 { (snap as f64 * 60.0 + 30.0).to_radians() } else { degrees.to_radians() };
        let u = [angle.cos(), angle.sin()];
        let a = [v[0] - before * u[0], v[1] - before * u[1], z];
        let b = [v[0] + after * u[0], v[1] + after * u[1], z];
        check_traversal(&g, a, b)?;
    }
}

#[test]
fn rounding_without_the_library_matches_it_everywhere() {
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    let mut values = vec![
        0.0,
        -0.0,
        0.5,
        -0.5,
        1.5,
        -1.5,
        2.5,
        0.49999999999999994,
        -2.5000000000000004,
    ];
    values.extend([4503599627370497.0, -4503599627370497.0, 1e300, -1e300, 3e9, -3e9]);
    for _ in 0..100_000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let v = (x >> 11) as f64 / (1u64 << 53) as f64;
        values.push((v - 0.5) * 2000.0);
        // Exact halves and their neighbours.
        let half = ((x % 4000) as f64 - 2000.0) + 0.5;
        values.extend([
            half,
            f64::from_bits(half.to_bits() + 1),
            f64::from_bits(half.to_bits() - 1),
        ]);
    }
    for v in values {
        assert_eq!(round_half_away(v).to_bits(), v.round().to_bits(), "round({v})");
        assert_eq!(floor_to_int(v), v.floor() as i32, "floor({v})");
    }
}
