//! Prior build for the simulated 6-level office at 0.5 m hexagons (target: <= 10 s on 2 cores),
//! and the size of its prior file (target: <= 20 MB).

use criterion::{Criterion, criterion_group, criterion_main};
use prior::{PriorConfig, PriorFile, build_from_plan, write_prior};

fn office(c: &mut Criterion) {
    let plan = sim::building::office();
    let cfg = PriorConfig::default();
    let map = build_from_plan(&plan, &cfg, &mut |_| {}).expect("office prior");
    let bytes = write_prior(&PriorFile::for_plan(&plan, map.clone()));
    eprintln!(
        "office prior: {} prisms, file {} bytes ({:.2} MB)",
        map.counters.len(),
        bytes.len(),
        bytes.len() as f64 / 1e6
    );
    let mut group = c.benchmark_group("prior");
    group.sample_size(10);
    group.bench_function("build office (6 levels, 0.5 m hexagons)", |b| {
        b.iter(|| build_from_plan(&plan, &cfg, &mut |_| {}).unwrap())
    });
    group.bench_function("write + read office prior file", |b| {
        b.iter(|| prior::read_prior(&write_prior(&PriorFile::for_plan(&plan, map.clone()))).unwrap())
    });
    group.finish();
}

criterion_group!(benches, office);
criterion_main!(benches);
