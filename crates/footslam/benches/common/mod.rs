//! What both benchmarks need: the start of the synthetic walk and a clock for one core's work.

use std::time::Duration;

use footslam::StartPose;

/// The synthetic walk starts at the origin heading +x, exactly known.
#[allow(dead_code)] // paper_walk starts where the simulator's walk does
pub fn start() -> StartPose {
    StartPose::exact(0.0, 0.0, 0.0, 0.0, 0)
}

/// CPU time of this thread: one core's work, whatever else runs on the machine (the machines are
/// shared; wall time would measure the load).
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the timespec we pass.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "CLOCK_THREAD_CPUTIME_ID is not available");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}
