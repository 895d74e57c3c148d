//! Throughput of the whole navigator (detector, strapdown, 15-state filter, messages) on real
//! recordings, in IMU samples per second on one core. Run: `cargo bench -p navshoe`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use navshoe::{Config, Format, navigate, read};
use std::hint::black_box;
use std::path::PathBuf;

fn recording(format: Format, rel: &str) -> navshoe::Recording {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/imu")
        .join(rel);
    read(
        format,
        &std::fs::read_to_string(path).expect("shared/data beside the repository"),
    )
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let config = Config::default();
    let mut group = c.benchmark_group("navigate");
    for (name, format, rel) in [
        ("openshoe_820hz", Format::OpenShoe, "openshoe/OpenShoeDataSet.txt"),
        ("xio_400hz", Format::Xio, "xio_gait_tracking/short_walk.csv"),
    ] {
        let rec = recording(format, rel);
        group.throughput(Throughput::Elements(rec.samples.len() as u64));
        group.bench_function(name, |b| b.iter(|| navigate(black_box(&rec), &config).unwrap()));
    }
    group.finish();
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/imu/openshoe/OpenShoeDataSet.txt"),
    )
    .unwrap();
    let mut group = c.benchmark_group("read");
    group.throughput(Throughput::Elements(51_055));
    group.bench_function("openshoe_text", |b| {
        b.iter(|| read(Format::OpenShoe, black_box(&text)).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
