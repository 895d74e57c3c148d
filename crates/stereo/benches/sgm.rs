//! Speed of the matcher: the Middlebury Motorcycle pair (or, without ../shared/data, a random-dot pair of its size)
//! at 8 paths on one and on two threads, in pixels and pixel-disparities per second, with the time of each stage;
//! then a 2-Mpixel random-dot pair with 256 disparities. Prints the host.

use std::path::Path;
use std::time::Instant;

use stereo::census::{census, cost_row};
use stereo::{Image, SgmParams, match_pair};

fn main() {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    println!(
        "host: {cpu}, {} logical cores; load average at start: {}",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        load_average()
    );

    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/stereo");
    let (left, right, name) = match (
        Image::read_png(&dir.join("motorcycle_left.png")),
        Image::read_png(&dir.join("motorcycle_right.png")),
    ) {
        (Ok(l), Ok(r)) => (l, r, "Motorcycle (Middlebury 2014, quarter)"),
        _ => {
            let (l, r) = random_dot_pair(741, 500, 40, 1);
            (l, r, "random-dot pair (../shared/data/stereo missing)")
        }
    };
    for threads in [1, 2] {
        run(&left, &right, 72, threads, name, 5);
    }
    let (l, r) = random_dot_pair(1920, 1080, 120, 2);
    for threads in [1, 2] {
        run(&l, &r, 256, threads, "random-dot 1920x1080", 2);
    }
    println!(
        "load average at the end: {} (other work on the machine slows the wall-clock figures)",
        load_average()
    );
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn run(left: &Image, right: &Image, ndisp: usize, threads: usize, name: &str, repeats: usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let params = SgmParams::new(ndisp);
        let (w, h) = (left.width, left.height);
        match_pair(left, right, &params).expect("match");
        let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeats {
            let (t, cpu) = (Instant::now(), cpu_seconds());
            std::hint::black_box(match_pair(left, right, &params).expect("match"));
            best = best.min(t.elapsed().as_secs_f64());
            best_cpu = best_cpu.min(cpu_seconds() - cpu);
        }
        // The census alone, once: the rest of the time is costs, aggregation and selection, streamed row by row.
        let t = Instant::now();
        std::hint::black_box((census(&left.gray, w, h), census(&right.gray, w, h)));
        let t_census = t.elapsed().as_secs_f64();
        // The costs alone, every row into one buffer (as the sweeps use them).
        let cl = census(&left.gray, w, h);
        let cr: Vec<u64> = census(&right.gray, w, h).chunks(w).flat_map(|r| r.iter().rev().copied()).collect();
        let mut row = vec![0u8; w * ndisp];
        let t = Instant::now();
        for y in 0..h {
            cost_row(&cl[y * w..][..w], &cr[y * w..][..w], 0, ndisp, &mut row);
            std::hint::black_box(&row);
        }
        let t_cost = t.elapsed().as_secs_f64();
        let mpix = (w * h) as f64 / 1e6;
        println!(
            "{name}: {w}x{h}, {ndisp} disparities, 8 paths, {threads} thread(s): {:.3} s = {:.1} Mpix/s, {:.0} Mpix*disp/s \
             (CPU time {:.3} s; census {:.3} s; one pass of costs {:.3} s)",
            best,
            mpix / best,
            mpix * ndisp as f64 / best,
            best_cpu,
            t_census,
            t_cost,
        );
    });
}

/// A pair of random-dot images whose right image is the left shifted by `shift` pixels (with a seeded generator).
fn random_dot_pair(w: usize, h: usize, shift: usize, seed: u64) -> (Image, Image) {
    let mut state = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 24) as u8
    };
    let wide: Vec<u8> = (0..(w + shift) * h).map(|_| next()).collect();
    let take = |offset: usize| -> Image {
        let rgb = (0..w * h)
            .map(|i| {
                let v = wide[(i / w) * (w + shift) + i % w + offset];
                [v, v, v]
            })
            .collect();
        Image::from_rgb8(w, h, rgb)
    };
    (take(0), take(shift))
}

/// CPU time of the whole process: with other work on the machine, wall time alone overstates a run.
fn cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the timespec it is given, which lives on this stack frame.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}
