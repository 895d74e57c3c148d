//! A clock for one core's work, and two ways of timing two filters on the same messages: shared
//! maps against the deep-copy baseline from one state, and two filters (an adaptive particle count
//! against a fixed one) in turns.

use std::hint::black_box;
use std::time::Duration;

use footslam::{Estimate, FootSlam, MapCopy, NavShoeMessage};

/// CPU time of this thread: one core's work, whatever else runs on the machine (the machines are
/// shared; wall time would measure the load).
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the timespec we pass.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "CLOCK_THREAD_CPUTIME_ID is not available");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// Shared maps against the deep-copy baseline over the same messages from the same state.
pub struct SideBySide {
    /// Milliseconds of thread CPU time per update, with shared maps and with deep copies.
    pub shared: f64,
    pub deep: f64,
    /// Deep over shared in each block, sorted.
    pub block_ratios: Vec<f64>,
}

impl SideBySide {
    pub fn ratio(&self) -> f64 {
        self.deep / self.shared
    }

    /// The middle of the blocks' ratios.
    pub fn median_block_ratio(&self) -> f64 {
        let n = self.block_ratios.len();
        (self.block_ratios[(n - 1) / 2] + self.block_ratios[n / 2]) / 2.0
    }
}

/// Times `window` from `warm`'s state with shared maps and with deep copies, in turns of `block`
/// updates (the two filters take turns going first), so that a machine whose speed drifts under
/// other work slows both alike: measured one after the other, a host that changed speed between
/// the two runs moved their ratio by a third. Both filters must give the same estimates bit for
/// bit (how maps are copied must not change what they hold): this panics if they do not.
pub fn side_by_side(warm: &FootSlam, window: &[NavShoeMessage], block: usize) -> SideBySide {
    let mut filters = [warm.clone(), warm.clone()];
    filters[0].set_map_copy(MapCopy::OnWrite);
    filters[1].set_map_copy(MapCopy::Deep);
    let mut spent = [Duration::ZERO; 2];
    let mut block_ratios = Vec::new();
    for (k, chunk) in window.chunks(block).enumerate() {
        let mut in_block = [Duration::ZERO; 2];
        let mut estimates: [Vec<_>; 2] = Default::default();
        for turn in 0..2 {
            let f = (k + turn) % 2;
            let begin = thread_cpu_time();
            for m in chunk {
                estimates[f].push(black_box(filters[f].update(m).expect("walk messages are valid")));
            }
            in_block[f] = thread_cpu_time() - begin;
        }
        assert_eq!(
            estimates[0], estimates[1],
            "deep copies changed the estimates in block {k}"
        );
        spent[0] += in_block[0];
        spent[1] += in_block[1];
        block_ratios.push(in_block[1].as_secs_f64() / in_block[0].as_secs_f64());
    }
    block_ratios.sort_by(f64::total_cmp);
    let ms = |d: Duration| d.as_secs_f64() * 1e3 / window.len() as f64;
    SideBySide {
        shared: ms(spent[0]),
        deep: ms(spent[1]),
        block_ratios,
    }
}

/// Two filters fed the same messages in turns of `block` (the two take turns going first, so that
/// a host whose speed drifts slows both alike); returns each one's thread CPU time. `seen` gets
/// every estimate with its filter's index, outside the timed part.
pub fn in_turns(
    filters: &mut [FootSlam; 2],
    messages: &[NavShoeMessage],
    block: usize,
    seen: &mut impl FnMut(usize, &Estimate),
) -> [Duration; 2] {
    let mut spent = [Duration::ZERO; 2];
    let mut estimates = Vec::with_capacity(block);
    for (k, chunk) in messages.chunks(block).enumerate() {
        for turn in 0..2 {
            let f = (k + turn) % 2;
            estimates.clear();
            let begin = thread_cpu_time();
            for m in chunk {
                estimates.push(black_box(filters[f].update(m).expect("walk messages are valid")));
            }
            spent[f] += thread_cpu_time() - begin;
            for e in &estimates {
                seen(f, e);
            }
        }
    }
    spent
}
