//! Runs the filter over one walk with a fixed particle count and with the adaptive count
//! (KLD-sampling, `footslam::adaptive`) side by side, and prints per ten minutes the thread CPU
//! time per update of each, their ratio, the adaptive cloud's size and both memories; then the
//! means over the whole walk, and fingerprints of every real-time estimate (all of it, and its
//! position only) and of the non-real-time path of the fixed-count filter (to check that a faster
//! engine gives the same numbers bit for bit).
//!
//! The two filters take turns of 60 updates on the same messages (`timing::in_turns`: each turn
//! timed on this thread's CPU clock, the turns keep the ratio when the host's speed drifts).
//!
//! Walks: `corridor` (the engine's synthetic corridor loop, no prior; the default), `office` and
//! `office-plan` (the simulator's hour walk in its office building, mtw sensor seed 1, without a
//! prior and with the office's plan prior, as in `paper_walk`).
//!
//! Run: `cargo bench -p footslam-bench --bench walk_timing -- [particles] [minutes] [walk]` (default
//! 10000 60 corridor; the adaptive filter's floor and ceiling are the configuration's defaults).
//! With `SMOOTHING_LAG=N` the "adaptive" columns are the fixed count with the smoother's lag at N.

use footslam::{FootSlam, PathPoint};
use footslam_bench::timing::in_turns;
use footslam_bench::walks::walk;

const TURN: usize = 60;
const WINDOW: usize = 600;

fn fingerprint(path: &[PathPoint]) -> u64 {
    path.iter()
        .fold(0u64, |f, p| f.rotate_left(3) ^ p.x.to_bits() ^ p.y.to_bits())
}

fn main() {
    // `cargo bench` passes `--bench`; the numbers are ours.
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let minutes: usize = args.next().map_or(60, |a| a.parse().expect("minutes: a number"));
    let name = args.next().unwrap_or_else(|| "corridor".into());
    let fixed = walk(&name, particles, minutes * 60, 1);
    // `SMOOTHING_LAG=N`: the second filter is the first with the smoother's lag at N kept poses
    // instead of the adaptive count (the smoother's cost side by side).
    let lag: Option<u32> = std::env::var("SMOOTHING_LAG")
        .ok()
        .map(|v| v.parse().expect("SMOOTHING_LAG: a number of kept poses"));
    let adaptive = match lag {
        Some(lag) => {
            let mut second = walk(&name, particles, minutes * 60, 1);
            second.config.smoothing_lag = lag;
            println!(
                "second filter: smoothing lag {lag} (first: {})",
                fixed.config.smoothing_lag
            );
            second
        }
        None => walk(&name, 0, minutes * 60, 1),
    };
    let messages = fixed.messages;
    let mut filters = [
        FootSlam::new(fixed.config, fixed.start, fixed.prior),
        FootSlam::new(adaptive.config, adaptive.start, adaptive.prior),
    ];
    let mut fingerprints = [0u64; 2];
    // Positions only (a change to how the heading or the radius is summed leaves this one).
    let mut positions = [0u64; 2];
    let mut seen = |f: usize, e: &footslam::Estimate| {
        for v in [e.x, e.y, e.z, e.heading, e.radius95] {
            fingerprints[f] = fingerprints[f].rotate_left(7) ^ v.to_bits();
        }
        for v in [e.x, e.y, e.z] {
            positions[f] = positions[f].rotate_left(7) ^ v.to_bits();
        }
    };
    let mut total = [0.0f64; 2];
    println!(
        "{name}, {minutes} min: fixed {particles} against {}",
        filters[1].config().particle_count()
    );
    println!(
        "| minute | fixed, ms/update | adaptive, ms/update | ratio | adaptive particles (mean, least-most) | memory fixed / adaptive, MB | resamplings fixed / adaptive |"
    );
    println!("|---|---|---|---|---|---|---|");
    for window in messages.chunks(WINDOW) {
        let mut spent = [0.0f64; 2];
        let (mut count_sum, mut least, mut most) = (0usize, usize::MAX, 0usize);
        for turn in window.chunks(TURN) {
            let t = in_turns(&mut filters, turn, TURN, &mut seen);
            for (s, d) in spent.iter_mut().zip(t) {
                *s += d.as_secs_f64();
            }
            let n = filters[1].particle_count();
            count_sum += n * turn.len();
            least = least.min(n);
            most = most.max(n);
        }
        let ms = |s: f64| s * 1e3 / window.len() as f64;
        total[0] += spent[0];
        total[1] += spent[1];
        if window.len() < TURN {
            // The message at the end of the last whole minute: in the totals, not a row of its own.
            continue;
        }
        println!(
            "| {:>3} | {:.2} | {:.2} | {:.2} | {} ({least}-{most}) | {:.1} / {:.1} | {} / {} |",
            filters[0].stats().fused / 60,
            ms(spent[0]),
            ms(spent[1]),
            spent[1] / spent[0],
            count_sum / window.len(),
            filters[0].memory_bytes() as f64 / 1e6,
            filters[1].memory_bytes() as f64 / 1e6,
            filters[0].stats().resamplings,
            filters[1].stats().resamplings,
        );
    }
    let n = messages.len() as f64;
    println!(
        "whole walk: fixed {:.2} ms/update, adaptive {:.2} ms/update, adaptive / fixed {:.3}",
        total[0] * 1e3 / n,
        total[1] * 1e3 / n,
        total[1] / total[0]
    );
    for (f, (label, slam)) in ["fixed", "adaptive"].iter().zip(&filters).enumerate() {
        println!(
            "{label}: estimates fingerprint {:016x} (positions only: {:016x})",
            fingerprints[f], positions[f]
        );
        let path = slam.path();
        println!(
            "{label}: path fingerprint {:016x} ({} points)",
            fingerprint(&path),
            path.len()
        );
        println!("{label}: memory by part: {}", slam.memory());
    }
}
