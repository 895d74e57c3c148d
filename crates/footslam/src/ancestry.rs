//! Every particle's full history as an ancestry tree: one node per pose, pointing to the pose
//! before it. Particles copied at resampling point to the same last pose, so the past they have in
//! common is stored once. All nodes of one filter live in one [`HistoryStore`] addressed by plain
//! indices; poses of lines that died out are found by marking back from the live particles
//! ([`HistoryStore::collect`]) whenever the store has grown eightfold since the last collection.

use crate::counts::grow_gently;

/// One stored pose, compact (single precision is centimetre-exact within kilometres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub heading: f32,
}

/// No node (the pose before the first).
const NONE: u32 = u32::MAX;
/// The store is collected when it has grown to this many times what was live after the last
/// collection: marking costs what is live, so collecting rarely keeps its share of the time small;
/// the price is memory (at most this factor over what is live; poses are small, so their store
/// may grow further than the maps').
const COLLECT_GROWTH: usize = 2;
/// The store is not collected before it holds this many poses.
const MIN_COLLECT_AT: usize = 1 << 16;

#[derive(Clone, Copy)]
struct Node {
    pose: Pose,
    before: u32,
}

/// A particle's history: its last pose in the [`HistoryStore`]. Copying it shares the past.
#[derive(Clone, Copy, Debug)]
pub struct History {
    last: u32,
}

impl Default for History {
    fn default() -> Self {
        History { last: NONE }
    }
}

/// The poses of every particle of one filter.
#[derive(Clone)]
pub struct HistoryStore {
    nodes: Vec<Node>,
    free: Vec<u32>,
    /// Collect when this many poses are in use ([`COLLECT_GROWTH`] times what was live after the last collection).
    collect_at: usize,
    live: Vec<bool>,
}

impl Default for HistoryStore {
    fn default() -> Self {
        Self::new()
    }
}

impl HistoryStore {
    pub fn new() -> Self {
        HistoryStore {
            nodes: Vec::new(),
            free: Vec::new(),
            collect_at: MIN_COLLECT_AT,
            live: Vec::new(),
        }
    }

    /// Appends `pose` to `history`.
    pub fn push(&mut self, history: &mut History, pose: Pose) {
        let node = Node {
            pose,
            before: history.last,
        };
        history.last = match self.free.pop() {
            Some(i) => {
                self.nodes[i as usize] = node;
                i
            }
            None => {
                grow_gently(&mut self.nodes);
                self.nodes.push(node);
                (self.nodes.len() - 1) as u32
            }
        };
    }

    /// Every pose of `history` from the first on, in order.
    pub fn poses(&self, history: &History) -> Vec<Pose> {
        let mut out = Vec::new();
        let mut next = history.last;
        while next != NONE {
            let node = &self.nodes[next as usize];
            out.push(node.pose);
            next = node.before;
        }
        out.reverse();
        out
    }

    /// Cuts every line of `histories` to its last `keep` poses; returns whether any was longer.
    /// All lines keep their poses at the same inputs, so the cut falls on the same input for all
    /// and a pose lines share is cut alike for each. The poses cut off go at the next collection.
    pub fn trim(&mut self, histories: impl Iterator<Item = History>, keep: usize) -> bool {
        let mut cut = false;
        for history in histories {
            let mut node = history.last;
            for _ in 1..keep {
                if node == NONE {
                    break;
                }
                node = self.nodes[node as usize].before;
            }
            if node != NONE && self.nodes[node as usize].before != NONE {
                self.nodes[node as usize].before = NONE;
                cut = true;
            }
        }
        cut
    }

    /// Whether enough poses may have become unreachable for [`Self::collect`] to be worth it.
    pub fn wants_collection(&self) -> bool {
        self.nodes.len() - self.free.len() >= self.collect_at
    }

    /// Frees every pose that none of `histories` reaches (all live histories must be given). When
    /// less than a third of the store is live, the live poses are moved to the front and the store
    /// shrinks.
    pub fn collect(&mut self, histories: &mut [&mut History]) {
        self.live.clear();
        self.live.resize(self.nodes.len(), false);
        let mut live = 0usize;
        for history in histories.iter() {
            // Walk back until a pose already marked: the rest of the line is marked too.
            let mut next = history.last;
            while next != NONE && !std::mem::replace(&mut self.live[next as usize], true) {
                live += 1;
                next = self.nodes[next as usize].before;
            }
        }
        if self.nodes.len() > MIN_COLLECT_AT && (COLLECT_GROWTH + 1) * live < self.nodes.len() {
            self.compact(histories);
        } else {
            // Free list in descending order, so that new poses come from the front of the store.
            self.free.clear();
            let marked = &self.live;
            self.free
                .extend((0..self.nodes.len() as u32).rev().filter(|&i| !marked[i as usize]));
        }
        self.collect_at = (COLLECT_GROWTH * live).max(MIN_COLLECT_AT);
    }

    /// Moves the marked poses to the front (keeping their order), rewrites the links, and releases
    /// the rest of the memory but for room to grow.
    fn compact(&mut self, histories: &mut [&mut History]) {
        // New places first: a reused slot may hold a pose that comes after one stored later.
        let mut new_index = vec![NONE; self.nodes.len()];
        let live = self.live.iter().enumerate().filter(|(_, l)| **l);
        for (next, (old, _)) in live.enumerate() {
            new_index[old] = next as u32;
        }
        let mut next = 0usize;
        for old in 0..self.nodes.len() {
            if self.live[old] {
                let mut node = self.nodes[old];
                if node.before != NONE {
                    node.before = new_index[node.before as usize];
                }
                self.nodes[next] = node;
                next += 1;
            }
        }
        self.nodes.truncate(next);
        self.nodes.shrink_to(COLLECT_GROWTH * next);
        for history in histories.iter_mut().filter(|h| h.last != NONE) {
            history.last = new_index[history.last as usize];
        }
        self.free = Vec::new();
        self.live = Vec::new();
    }

    /// Poses that `histories` reach (what a collection would keep), without collecting.
    pub fn reachable(&self, histories: impl Iterator<Item = History>) -> usize {
        let mut seen = vec![false; self.nodes.len()];
        let mut count = 0;
        for history in histories {
            let mut next = history.last;
            while next != NONE && !std::mem::replace(&mut seen[next as usize], true) {
                count += 1;
                next = self.nodes[next as usize].before;
            }
        }
        count
    }

    /// The weighted mean of the poses of `lines` (each a history and its weight) at every kept
    /// pose, first to last; headings as circular means. All lines keep their poses at the same
    /// inputs, so the k-th pose of one is the k-th of all. Lines that share a pose are merged
    /// before going one pose back: the work is what the lines reach, not lines times poses.
    pub fn weighted_means(&self, lines: &[(History, f64)]) -> Vec<Pose> {
        let mut level: Vec<(u32, f64)> = lines
            .iter()
            .filter(|(h, w)| h.last != NONE && *w > 0.0)
            .map(|(h, w)| (h.last, *w))
            .collect();
        let mut out = Vec::new();
        while !level.is_empty() {
            level.sort_unstable_by_key(|&(node, _)| node);
            level.dedup_by(|later, kept| {
                let same = later.0 == kept.0;
                if same {
                    kept.1 += later.1;
                }
                same
            });
            let (mut sum, mut total) = ([0.0f64; 5], 0.0);
            for &(node, w) in &level {
                let p = self.nodes[node as usize].pose;
                let (sin, cos) = f64::from(p.heading).sin_cos();
                for (s, v) in sum.iter_mut().zip([p.x.into(), p.y.into(), p.z.into(), sin, cos]) {
                    *s += w * v;
                }
                total += w;
            }
            out.push(Pose {
                x: (sum[0] / total) as f32,
                y: (sum[1] / total) as f32,
                z: (sum[2] / total) as f32,
                heading: sum[3].atan2(sum[4]) as f32,
            });
            level.retain_mut(|(node, _)| {
                *node = self.nodes[*node as usize].before;
                *node != NONE
            });
        }
        out.reverse();
        out
    }

    /// The weighted mean of the poses `back` poses before the last of each of `lines` (None if
    /// no line is that long or no weight is left).
    pub fn weighted_mean_back(&self, lines: &[(History, f64)], back: usize) -> Option<Pose> {
        let (mut sum, mut total) = ([0.0f64; 5], 0.0);
        for &(history, w) in lines {
            let mut node = history.last;
            for _ in 0..back {
                if node == NONE {
                    break;
                }
                node = self.nodes[node as usize].before;
            }
            if node == NONE {
                continue;
            }
            let p = self.nodes[node as usize].pose;
            let (sin, cos) = f64::from(p.heading).sin_cos();
            for (s, v) in sum.iter_mut().zip([p.x.into(), p.y.into(), p.z.into(), sin, cos]) {
                *s += w * v;
            }
            total += w;
        }
        (total > 0.0).then(|| Pose {
            x: (sum[0] / total) as f32,
            y: (sum[1] / total) as f32,
            z: (sum[2] / total) as f32,
            heading: sum[3].atan2(sum[4]) as f32,
        })
    }

    /// Poses in use (live, or dead and not yet collected).
    pub fn poses_in_use(&self) -> usize {
        self.nodes.len() - self.free.len()
    }

    /// Heap bytes held by the store, unreachable poses not yet collected included.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
            + self.free.capacity() * std::mem::size_of::<u32>()
            + self.live.capacity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(i: usize) -> Pose {
        Pose {
            x: i as f32,
            y: 0.0,
            z: 0.0,
            heading: 0.0,
        }
    }

    #[test]
    fn the_weighted_mean_of_lines_merges_shared_poses_and_averages_the_rest() {
        let mut store = HistoryStore::new();
        let at = |x: f32, heading: f32| Pose {
            x,
            y: 2.0 * x,
            z: 0.0,
            heading,
        };
        // A common trunk of two poses, then two branches of one pose each (0.75 and 0.25 of the
        // weight), the second branch shared by two lines.
        let mut trunk = History::default();
        store.push(&mut trunk, at(0.0, 0.0));
        store.push(&mut trunk, at(1.0, 0.0));
        let (mut a, mut b) = (trunk, trunk);
        store.push(&mut a, at(4.0, 3.0));
        store.push(&mut b, at(0.0, -3.0));
        let means = store.weighted_means(&[(a, 0.75), (b, 0.125), (b, 0.125)]);
        assert_eq!(means.len(), 3);
        assert_eq!(means[0], at(0.0, 0.0));
        assert_eq!(means[1], at(1.0, 0.0));
        assert!(
            (means[2].x - 3.0).abs() < 1e-6 && (means[2].y - 6.0).abs() < 1e-6,
            "{:?}",
            means[2]
        );
        // Across the seam at +-pi: near pi, not near 0.
        assert!(means[2].heading.abs() > 3.0, "{:?}", means[2]);
        assert!(store.weighted_means(&[]).is_empty());
    }

    #[test]
    fn copies_share_the_past_and_keep_their_own_futures() {
        let mut store = HistoryStore::new();
        let mut parent = History::default();
        (0..3).for_each(|i| store.push(&mut parent, pose(i)));
        let (mut a, mut b) = (parent, parent);
        store.push(&mut a, pose(10));
        store.push(&mut b, pose(20));
        store.push(&mut b, pose(21));
        let xs = |h: &History| store.poses(h).iter().map(|p| p.x).collect::<Vec<_>>();
        assert_eq!(xs(&a), vec![0.0, 1.0, 2.0, 10.0]);
        assert_eq!(xs(&b), vec![0.0, 1.0, 2.0, 20.0, 21.0]);
        assert_eq!(store.nodes.len(), 6, "the common past is stored once");
    }

    #[test]
    fn collection_frees_dead_lines_and_keeps_live_ones() {
        let mut store = HistoryStore::new();
        let mut trunk = History::default();
        (0..1000).for_each(|i| store.push(&mut trunk, pose(i)));
        // 500 lines branch off and die out.
        for i in 0..500 {
            let mut dead = trunk;
            (0..10).for_each(|k| store.push(&mut dead, pose(10_000 + 10 * i + k)));
        }
        let mut alive = trunk;
        store.push(&mut alive, pose(7));
        store.collect(&mut [&mut alive]);
        assert_eq!(store.nodes.len() - store.free.len(), 1001);
        let mut reused = alive;
        (0..100).for_each(|i| store.push(&mut reused, pose(i)));
        assert_eq!(store.nodes.len(), 1000 + 5000 + 1, "freed poses are reused first");
        let path = store.poses(&alive);
        assert_eq!(path.len(), 1001);
        assert_eq!(path[999].x, 999.0);
        assert_eq!(path[1000].x, 7.0);
        assert_eq!(store.poses(&reused).len(), 1101);
    }

    #[test]
    fn a_store_that_is_nearly_all_garbage_is_compacted_and_keeps_its_lines() {
        let mut store = HistoryStore::new();
        // A dead line first, then the trunk: after a collection the trunk's continuation is
        // stored in the freed slots below the trunk.
        let mut early = History::default();
        (0..200).for_each(|i| store.push(&mut early, pose(i)));
        let mut trunk = History::default();
        (0..100).for_each(|i| store.push(&mut trunk, pose(i)));
        store.collect(&mut [&mut trunk]);
        let mut alive = trunk;
        (0..50).for_each(|i| store.push(&mut alive, pose(1000 + i)));
        assert!(alive.last < 200, "the continuation went into a reused slot");
        for _ in 0..2_000 {
            let mut dead = trunk;
            (0..50).for_each(|i| store.push(&mut dead, pose(i)));
        }
        let expected = store.poses(&alive);
        store.collect(&mut [&mut alive]);
        assert!(store.free.is_empty(), "compaction leaves no free list");
        assert_eq!(store.nodes.len(), 150);
        assert_eq!(store.poses(&alive), expected);
    }
}
