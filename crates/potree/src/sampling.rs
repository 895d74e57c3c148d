//! Level of detail: an inner node keeps a Poisson-disk subset of its children's points, no two
//! closer than the node's spacing; the accepted points leave the children (additive LOD: every
//! point is stored exactly once).

use rustc_hash::FxHashMap;

use crate::chunks::QPoint;

/// Accepted points so far, bucketed by cells as wide as the spacing: a too-close neighbour can
/// only be in the 27 cells around a candidate.
struct DiskGrid {
    spacing: f64,
    origin: [f64; 3],
    heads: FxHashMap<u32, u32>,
    next: Vec<u32>,
    accepted: Vec<[i32; 3]>,
}

impl DiskGrid {
    fn cell(&self, pos: [i32; 3]) -> [i32; 3] {
        // Cells run 0..=129 inside a node (128 spacings wide); clamp stray rounding.
        [0, 1, 2].map(|a| (((f64::from(pos[a]) - self.origin[a]) / self.spacing) as i32).clamp(0, 1000))
    }

    fn key(cell: [i32; 3]) -> u32 {
        ((cell[0] + 1) as u32) | (((cell[1] + 1) as u32) << 10) | (((cell[2] + 1) as u32) << 20)
    }

    /// True (and remembered) when no accepted point lies within the spacing.
    fn try_accept(&mut self, pos: [i32; 3]) -> bool {
        let cell = self.cell(pos);
        let limit = self.spacing * self.spacing;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let key = Self::key([cell[0] + dx, cell[1] + dy, cell[2] + dz]);
                    let mut at = self.heads.get(&key).copied();
                    while let Some(i) = at {
                        let other = self.accepted[i as usize];
                        let d2: f64 = (0..3).map(|a| (f64::from(pos[a]) - f64::from(other[a])).powi(2)).sum();
                        if d2 < limit {
                            return false;
                        }
                        at = (self.next[i as usize] != u32::MAX).then_some(self.next[i as usize]);
                    }
                }
            }
        }
        let index = self.accepted.len() as u32;
        let key = Self::key(cell);
        let previous = self.heads.insert(key, index).unwrap_or(u32::MAX);
        self.next.push(previous);
        self.accepted.push(pos);
        true
    }
}

/// Takes from `children` the points at least `spacing` grid steps apart and returns them as the
/// parent's points. `origin` is the parent's minimum corner in grid steps.
pub fn poisson_disk(children: &mut [&mut Vec<QPoint>], spacing: f64, origin: [f64; 3]) -> Vec<QPoint> {
    let mut grid = DiskGrid {
        spacing: spacing.max(f64::MIN_POSITIVE),
        origin,
        heads: FxHashMap::default(),
        next: Vec::new(),
        accepted: Vec::new(),
    };
    let mut parent = Vec::new();
    for child in children.iter_mut() {
        child.retain(|p| {
            let accepted = grid.try_accept(p.pos);
            if accepted {
                parent.push(*p);
            }
            !accepted
        });
    }
    parent
}
