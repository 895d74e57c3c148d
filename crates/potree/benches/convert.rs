//! Converts a 5-million-point synthetic building scan (floors and walls of a 40 x 30 m,
//! three-storey box, seeded) to a Potree 2.0 octree. Target: <= 15 s on the 2-core machine.

use criterion::{Criterion, criterion_group, criterion_main};
use potree::{Options, Point};
use rand::{RngExt, SeedableRng, rngs::StdRng};

/// Points scattered on the slabs (z = 0, 3, 6, 9) and the outer walls, with colours.
fn building(n: usize) -> Vec<Point> {
    let mut rng = StdRng::seed_from_u64(7);
    (0..n)
        .map(|_| {
            let (x, y) = (rng.random_range(0.0..40.0), rng.random_range(0.0..30.0));
            let z = rng.random_range(0.0..9.0);
            let position = match rng.random_range(0..6) {
                0 | 1 => [x, y, f64::from(rng.random_range(0..4u8)) * 3.0],
                2 => [x, 0.0, z],
                3 => [x, 30.0, z],
                4 => [0.0, y, z],
                _ => [40.0, y, z],
            };
            let shade = rng.random_range(0..256u16);
            Point {
                position,
                rgb: Some([shade, 128, 255 - shade]),
            }
        })
        .collect()
}

fn convert_5m(c: &mut Criterion) {
    let points = building(5_000_000);
    let out = tempfile::tempdir().expect("temporary folder");
    let mut group = c.benchmark_group("potree");
    group.sample_size(10);
    group.bench_function("convert 5M points", |b| {
        b.iter(|| {
            let chunks = points.chunks(100_000).map(|c| Ok::<_, String>(c.to_vec()));
            potree::convert(chunks, None, out.path(), &Options::default(), |_| {}).expect("converts")
        })
    });
    group.finish();
}

criterion_group!(benches, convert_5m);
criterion_main!(benches);
