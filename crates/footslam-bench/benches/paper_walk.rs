//! One filter update at 10,000 particles in the simulator's office building, after 10 and after 60
//! minutes of walking, with shared maps and with the deep-copy baseline, without a prior and with
//! the office's plan prior. The walk is `sim::walks::hour_walk` (the paper's long walk that visits
//! rooms on all floors, then the short walk's round again: 80 minutes; mtw sensor seed 1). Unlike
//! `filter_update` (a synthetic corridor loop walked again and again), the learned map here covers
//! a whole building, so this is what a deep copy costs in the field.
//!
//! Both variants warm up with shared maps to the same state; then the same 600 updates (ten
//! minutes) are timed from it in each variant, in turns of 50 updates (`timing::side_by_side`:
//! thread CPU time, one core's work; the turns keep the ratio when the machine's speed drifts).
//!
//! A second table sets the adaptive particle count (KLD-sampling, `footslam::adaptive`, the
//! configuration's floor and ceiling) against the fixed count on the same walks: each filter
//! warms up on its own to 10 and 60 minutes, then both fuse the same 600 updates in turns of 50
//! (`timing::in_turns`).
//!
//! Run: `cargo bench -p footslam-bench --bench paper_walk -- [particles] [sensor seed]` (default 10000 1;
//! the seed picks the mtw unit's drift, as `lantern sim --seed` does).

use footslam::FootSlam;
use footslam_bench::timing::{in_turns, side_by_side};
use footslam_bench::walks::walk;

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
    println!();
    println!(
        "| prior | after | fixed {particles}, ms/update | adaptive, ms/update | adaptive / fixed | adaptive particles | memory fixed / adaptive, MB |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (kind, name) in [("none", "office"), ("plan", "office-plan")] {
        let (fixed, adaptive) = (
            walk(name, particles, usize::MAX, sensor_seed),
            walk(name, 0, usize::MAX, sensor_seed),
        );
        let messages = &fixed.messages;
        let mut filters = [
            FootSlam::new(fixed.config, fixed.start, fixed.prior),
            FootSlam::new(adaptive.config, adaptive.start, adaptive.prior),
        ];
        let mut fused = 0;
        for minutes in [10usize, 60] {
            let warm = (minutes * 60).min(messages.len() - MEASURED);
            for slam in filters.iter_mut() {
                for m in &messages[fused..warm] {
                    slam.update(m).expect("simulated messages are valid");
                }
            }
            let [a, b] = in_turns(&mut filters, &messages[warm..warm + MEASURED], BLOCK, &mut |_, _| {});
            fused = warm + MEASURED;
            let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3 / MEASURED as f64;
            println!(
                "| {kind} | {} min | {:.2} | {:.2} | {:.3} | {} ({}-{} so far) | {:.1} / {:.1} |",
                warm / 60,
                ms(a),
                ms(b),
                b.as_secs_f64() / a.as_secs_f64(),
                filters[1].particle_count(),
                filters[1].stats().particles_least,
                filters[1].stats().particles_most,
                filters[0].memory_bytes() as f64 / 1e6,
                filters[1].memory_bytes() as f64 / 1e6
            );
        }
    }
}
