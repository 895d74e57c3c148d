//! Runs the filter over one walk and prints the thread CPU time per update in windows, the memory,
//! and fingerprints of every real-time estimate (all of it, and its position only) and of the
//! non-real-time path (to check that a faster engine gives the same numbers bit for bit).
//!
//! Walks: `corridor` (the crate's synthetic corridor loop, no prior; the default), `office` and
//! `office-plan` (the simulator's hour walk in its office building, mtw sensor seed 1, without a
//! prior and with the office's plan prior, as in `paper_walk`).
//!
//! Run: `cargo bench -p footslam --bench walk_timing -- [particles] [minutes] [walk]` (default
//! 10000 60 corridor).

mod common;
use common::{thread_cpu_time, walk};
use footslam::FootSlam;

fn main() {
    // `cargo bench` passes `--bench`; the numbers are ours.
    let mut args = std::env::args().skip(1).filter(|a| !a.starts_with("--"));
    let particles: usize = args.next().map_or(10_000, |a| a.parse().expect("particles: a number"));
    let minutes: usize = args.next().map_or(60, |a| a.parse().expect("minutes: a number"));
    let name = args.next().unwrap_or_else(|| "corridor".into());
    let common::Walk {
        config,
        start,
        prior,
        messages,
    } = walk(&name, particles, minutes * 60, 1);
    let mut slam = FootSlam::new(config, start, prior);
    let mut fingerprint = 0u64;
    // Positions only (a change to how the heading or the radius is summed leaves this one).
    let mut positions = 0u64;
    let mut window = thread_cpu_time();
    for (i, m) in messages.iter().enumerate() {
        let e = slam.update(m).expect("walk messages are valid");
        for v in [e.x, e.y, e.z, e.heading, e.radius95] {
            fingerprint = fingerprint.rotate_left(7) ^ v.to_bits();
        }
        for v in [e.x, e.y, e.z] {
            positions = positions.rotate_left(7) ^ v.to_bits();
        }
        if (i + 1) % 600 == 0 {
            let ms = (thread_cpu_time() - window).as_secs_f64() * 1e3 / 600.0;
            println!(
                "minute {:>3}: {ms:.2} ms/update, memory {:.1} MB, resamplings {}",
                (i + 1) / 60,
                slam.memory_bytes() as f64 / 1e6,
                slam.stats().resamplings
            );
            window = thread_cpu_time();
        }
    }
    println!("estimates fingerprint {fingerprint:016x} (positions only: {positions:016x})");
    let path = slam.path();
    let mut path_fingerprint = 0u64;
    for p in &path {
        path_fingerprint = path_fingerprint.rotate_left(3) ^ p.x.to_bits() ^ p.y.to_bits();
    }
    println!("path fingerprint {path_fingerprint:016x} ({} points)", path.len());
    println!("memory by part: {}", slam.memory());
}
