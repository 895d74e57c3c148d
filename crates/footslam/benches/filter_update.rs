//! One filter update at 1,000 and 10,000 particles after 10 and 60 minutes of walking, with
//! shared maps and with the deep-copy baseline; prints the filter's memory after the warm-up.
//!
//! The walk is this crate's synthetic corridor-and-loops walk with consumer-grade drift
//! (`footslam::synthetic`). Both variants warm up with shared maps (a deep-copy warm-up of an hour
//! at 10,000 particles takes gigabytes and minutes); the baseline then deep-copies at every
//! resampling from the same state, which is its steady state after the first resampling.
//!
//! Each measured update is one of the 600 after the warm-up (the window restarts from a copy of the
//! warmed-up filter when used up). Times are the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`): the figure for one core, even on a
//! machine shared with other work.
//!
//! Run: `cargo bench -p footslam --bench filter_update`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use footslam::synthetic::{Drift, corridor_and_loops};
use footslam::{FilterConfig, FootSlam, MapCopy, NavShoeMessage, StartPose};

/// The synthetic walk starts at the origin heading +x, exactly known.
fn start() -> StartPose {
    StartPose::exact(0.0, 0.0, 0.0, 0.0, 0)
}

/// CPU time of this thread: one core's work, whatever else runs on the machine (the machines are
/// shared; wall time would measure the load).
fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the timespec we pass.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "CLOCK_THREAD_CPUTIME_ID is not available");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// A filter after `minutes` of the walk (maps copied on write), switched to `copy`.
fn warm_up(messages: &[NavShoeMessage], particles: usize, minutes: usize, copy: MapCopy) -> (FootSlam, usize) {
    let config = FilterConfig {
        particles,
        seed: 1,
        ..FilterConfig::default()
    };
    let mut slam = FootSlam::new(config, start(), None);
    let warm = minutes * 60;
    for m in &messages[..warm] {
        slam.update(m).expect("synthetic messages are valid");
    }
    eprintln!(
        "memory after {minutes} min, {particles} particles: {:.1} MB ({} resamplings)",
        slam.memory_bytes() as f64 / 1e6,
        slam.stats().resamplings
    );
    slam.set_map_copy(copy);
    (slam, warm)
}

/// Updates are measured over the ten minutes after the warm-up, again from the warmed-up state
/// whenever the window is used up, so that every measured update is "after N minutes".
const WINDOW: usize = 600;

/// The measured filter, the warmed-up state it restarts from, and where in the walk it is.
struct Window {
    slam: FootSlam,
    warm: FootSlam,
    at: usize,
    next: usize,
}

fn bench_updates(c: &mut Criterion) {
    let mut group = c.benchmark_group("filter_update");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8));
    for minutes in [10usize, 60] {
        let walk = corridor_and_loops(minutes * 60 + WINDOW, Drift::consumer(), 1);
        for particles in [1_000usize, 10_000] {
            for copy in [MapCopy::OnWrite, MapCopy::Deep] {
                // Warmed up on first use, so that a name filter skips the warm-up too.
                let mut state: Option<Window> = None;
                let name = format!("{particles}p_{minutes}min_{copy:?}");
                group.bench_function(name, |b| {
                    let w = state.get_or_insert_with(|| {
                        let (warm, at) = warm_up(&walk.messages, particles, minutes, copy);
                        Window {
                            slam: warm.clone(),
                            warm,
                            at,
                            next: at,
                        }
                    });
                    b.iter_custom(|iters| {
                        let mut spent = Duration::ZERO;
                        for _ in 0..iters {
                            if w.next == w.at + WINDOW {
                                // The window is used up: start it again (not timed).
                                w.slam = w.warm.clone();
                                w.next = w.at;
                            }
                            let m = &walk.messages[w.next];
                            let begin = thread_cpu_time();
                            black_box(w.slam.update(m).expect("synthetic messages are valid"));
                            spent += thread_cpu_time() - begin;
                            w.next += 1;
                        }
                        spent
                    })
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench_updates);
criterion_main!(benches);
