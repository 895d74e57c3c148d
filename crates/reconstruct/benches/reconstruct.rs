//! The whole pipeline (three streamed passes, walls, doors) on the simulator's scan of the
//! office building, 10 million points held in memory so that only the reconstruction is timed.
//! File reading and the 10 M / 50 M runs: docs/benchmarks.md, "Reconstruction".

use criterion::{Criterion, criterion_group, criterion_main};
use pointcloud::VecSource;
use reconstruct::{Config, OperatorInput, reconstruct};
use sim::scan::{Scan, ScanConfig};

fn bench(c: &mut Criterion) {
    let plan = sim::building::office();
    let scan = Scan::new(
        &plan,
        ScanConfig {
            points: 10_000_000,
            ..ScanConfig::default()
        },
    );
    let points = scan.cloud();
    let cfg = Config {
        first_level: -1,
        ..Config::default()
    };
    let mut group = c.benchmark_group("reconstruct");
    group.sample_size(10);
    group.bench_function("office_scan_10M_points", |b| {
        b.iter(|| {
            let mut src = VecSource::new("office", points.clone());
            reconstruct(&mut src, &cfg, &OperatorInput::default(), &mut |_, _| {}).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
