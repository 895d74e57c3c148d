//! One filter update at 10,000 particles in the simulator's office building, after 10 and after 60
//! minutes of walking, with shared maps and with the deep-copy baseline, without a prior and with
//! the office's plan prior. The walk is `sim::walks::hour_walk` (the paper's long walk that visits
//! rooms on all floors, then the short walk's round again: 80 minutes; mtw sensor seed 1). Unlike
//! `filter_update` (a synthetic corridor loop walked again and again), the learned map here covers
//! a whole building, so this is what a deep copy costs in the field.
//!
//! Both variants warm up with shared maps to the same state; then the same 600 updates (ten
//! minutes) are timed from it in each variant, in turns of 50 updates (`common::side_by_side`:
//! thread CPU time, one core's work; the turns keep the ratio when the machine's speed drifts).
//!
//! Run: `cargo bench -p footslam --bench paper_walk -- [particles] [sensor seed]` (default 10000 1;
//! the seed picks the mtw unit's drift, as `lantern sim --seed` does).

mod common;
use common::{side_by_side, walk};
use footslam::FootSlam;

const MEASURED: usize = 600;
const BLOCK: usize = 50;

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let sensor_seed: u64 = args.next().map_or(1, |a| a.parse().expect("sensor seed: a number"));
    println!("| prior | after | shared, ms/update | deep copy, ms/update | ratio | blocks of {BLOCK} | memory, MB |");
    println!("|---|---|---|---|---|---|---|");
    for (kind, name) in [("none", "office"), ("plan", "office-plan")] {
        let w = walk(name, particles, usize::MAX, sensor_seed);
        let messages = &w.messages;
        let mut slam = FootSlam::new(w.config, w.start, w.prior);
        let mut fused = 0;
        for minutes in [10usize, 60] {
            let warm = (minutes * 60).min(messages.len() - MEASURED);
            for m in &messages[fused..warm] {
                slam.update(m).expect("simulated messages are valid");
            }
            fused = warm;
            let r = side_by_side(&slam, &messages[warm..warm + MEASURED], BLOCK);
            println!(
                "| {kind} | {} min | {:.2} | {:.2} | {:.1}x | {:.1}-{:.1}x | {:.1} |",
                warm / 60,
                r.shared,
                r.deep,
                r.ratio(),
                r.block_ratios[0],
                r.block_ratios[r.block_ratios.len() - 1],
                slam.memory_bytes() as f64 / 1e6
            );
        }
    }
}
