//! How much faster shared maps make one update than the deep-copy baseline, after `minutes` of a
//! walk: the "at least 10x at 10,000 particles after 60 minutes", on any of the walks the
//! benchmarks know (`corridor`, `office`, `office-plan`: see `walks::walk`).
//!
//! The filter warms up with shared maps; then the same 600 updates are timed from that state with
//! shared maps and with deep copies in turns of 50 updates (`timing::side_by_side`), so that the
//! ratio holds on a machine whose speed drifts under other work. It also checks that both
//! variants give the same estimates bit for bit.
//!
//! Run: `cargo bench -p footslam-bench --bench sharing_ratio -- [walk] [minutes] [particles] [sensor seed]`
//! (default `office-plan 60 10000 1`).

use footslam::FootSlam;
use footslam_bench::timing::side_by_side;
use footslam_bench::walks::walk;

const MEASURED: usize = 600;
const BLOCK: usize = 50;

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let name = args.next().unwrap_or_else(|| "office-plan".into());
    let minutes: usize = args.next().map_or(60, |a| a.parse().expect("minutes: a number"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let sensor_seed: u64 = args.next().map_or(1, |a| a.parse().expect("sensor seed: a number"));
    let w = walk(&name, particles, minutes * 60 + MEASURED, sensor_seed);
    let warm_up = minutes * 60;
    assert!(
        w.messages.len() >= warm_up + MEASURED,
        "the {name} walk has {} messages: too few for {minutes} minutes and {MEASURED} measured",
        w.messages.len()
    );
    let mut slam = FootSlam::new(w.config, w.start, w.prior);
    for m in &w.messages[..warm_up] {
        slam.update(m).expect("walk messages are valid");
    }
    let memory = slam.memory_bytes() as f64 / 1e6;
    let r = side_by_side(&slam, &w.messages[warm_up..warm_up + MEASURED], BLOCK);
    println!(
        "{name}, sensor seed {sensor_seed}, {particles} particles, after {minutes} min ({memory:.1} MB): \
         shared {:.2} ms, deep copy {:.2} ms per update: {:.1}x (blocks of {BLOCK}: {:.1}x to {:.1}x, median {:.1}x)",
        r.shared,
        r.deep,
        r.ratio(),
        r.block_ratios[0],
        r.block_ratios[r.block_ratios.len() - 1],
        r.median_block_ratio()
    );
}
