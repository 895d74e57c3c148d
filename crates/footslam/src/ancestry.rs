//! Each particle's full history, kept cheaply as an ancestry tree: between resamplings a particle
//! appends poses to its own tail; at resampling a parent's tail is frozen into a shared chunk that
//! all its children point to. Chunks of lines that die out are freed by reference counting.

use std::collections::HashSet;
use std::sync::Arc;

/// One stored pose, compact (single precision is centimetre-exact within kilometres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub heading: f32,
}

struct Chunk {
    poses: Vec<Pose>,
    parent: Option<Arc<Chunk>>,
}

/// A particle's history: shared ancestors plus its own tail.
#[derive(Clone, Default)]
pub struct History {
    frozen: Option<Arc<Chunk>>,
    tail: Vec<Pose>,
}

impl History {
    pub fn push(&mut self, pose: Pose) {
        self.tail.push(pose);
    }

    /// Freezes the tail so that copies share it (called once per parent at resampling).
    pub fn freeze(&mut self) {
        if !self.tail.is_empty() {
            let poses = std::mem::take(&mut self.tail);
            self.frozen = Some(Arc::new(Chunk {
                poses,
                parent: self.frozen.take(),
            }));
        }
    }

    /// Every pose from the first message on, in order.
    pub fn poses(&self) -> Vec<Pose> {
        let mut chunks = Vec::new();
        let mut next = self.frozen.as_deref();
        while let Some(chunk) = next {
            chunks.push(&chunk.poses);
            next = chunk.parent.as_deref();
        }
        let mut out: Vec<Pose> = chunks.iter().rev().flat_map(|c| c.iter().copied()).collect();
        out.extend_from_slice(&self.tail);
        out
    }

    /// Bytes held by this history not yet counted in `seen` (shared chunks count once).
    pub fn count_new_bytes(&self, seen: &mut HashSet<usize>) -> usize {
        let mut bytes = self.tail.capacity() * std::mem::size_of::<Pose>();
        let mut next = self.frozen.as_ref();
        while let Some(chunk) = next {
            if !seen.insert(Arc::as_ptr(chunk) as usize) {
                break;
            }
            bytes += std::mem::size_of::<Chunk>() + chunk.poses.capacity() * std::mem::size_of::<Pose>();
            next = chunk.parent.as_ref();
        }
        bytes
    }
}

impl Drop for Chunk {
    /// Long lines of single-child chunks are freed iteratively, not by deep recursion.
    fn drop(&mut self) {
        let mut next = self.parent.take();
        while let Some(chunk) = next {
            match Arc::try_unwrap(chunk) {
                Ok(mut owned) => next = owned.parent.take(),
                Err(_) => break,
            }
        }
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
    fn children_share_the_frozen_past_and_keep_their_own_tails() {
        let mut parent = History::default();
        (0..3).for_each(|i| parent.push(pose(i)));
        parent.freeze();
        let mut a = parent.clone();
        let mut b = parent.clone();
        a.push(pose(10));
        b.push(pose(20));
        b.freeze();
        b.push(pose(21));
        let xs = |h: &History| h.poses().iter().map(|p| p.x).collect::<Vec<_>>();
        assert_eq!(xs(&a), vec![0.0, 1.0, 2.0, 10.0]);
        assert_eq!(xs(&b), vec![0.0, 1.0, 2.0, 20.0, 21.0]);
        let mut seen = HashSet::new();
        let first = a.count_new_bytes(&mut seen);
        let second = b.count_new_bytes(&mut seen);
        // b's shared root chunk is not counted again.
        assert!(second < first + 3 * std::mem::size_of::<Pose>());
    }

    #[test]
    fn a_very_long_line_drops_without_overflowing_the_stack() {
        let mut h = History::default();
        for i in 0..200_000 {
            h.push(pose(i));
            h.freeze();
        }
        assert_eq!(h.poses().len(), 200_000);
        drop(h);
    }
}
