//! Combining priors: a plan prior plus maps learned on earlier walks (the paper's remedy for
//! non-convergence), each with its own weight, summed counter by counter into one prior.

use footslam::{HexGrid, PriorMap, PrismMap};

use crate::PriorError;

/// Weighted sum of priors on the grid of the first prior that has one. A prior on another grid
/// is re-binned: each of its prisms adds to the prism holding its centre.
pub fn combine(priors: &[(&PriorMap, f64)]) -> PriorMap {
    let grid = priors.iter().find_map(|(p, _)| p.grid);
    let mut counters: PrismMap<[f32; 8]> = PrismMap::default();
    for (prior, weight) in priors {
        let rebin = match (grid, prior.grid) {
            (Some(to), Some(from)) if to != from => Some((from, to)),
            _ => None,
        };
        for (id, c) in &prior.counters {
            let target = match rebin {
                Some((from, to)) => to.prism_of(from.centre(*id)),
                None => *id,
            };
            let e = counters.entry(target).or_insert([0.0; 8]);
            for k in 0..8 {
                e[k] += (*weight as f32) * c[k];
            }
        }
    }
    PriorMap { grid, counters }
}

/// Like [`combine`], but priors on different grids are an error instead of being re-binned.
pub fn try_combine(priors: &[(&PriorMap, f64)]) -> Result<PriorMap, PriorError> {
    let grids: Vec<HexGrid> = priors.iter().filter_map(|(p, _)| p.grid).collect();
    if let Some(g) = grids.iter().find(|g| **g != grids[0]) {
        return Err(PriorError::Config(format!(
            "priors on different grids: {:?} and {:?}",
            grids[0], g
        )));
    }
    Ok(combine(priors))
}

#[cfg(test)]
mod tests {
    use super::*;
    use footslam::PrismId;

    fn map(grid: HexGrid, entries: &[(PrismId, [f32; 8])]) -> PriorMap {
        PriorMap {
            grid: Some(grid),
            counters: entries.iter().copied().collect(),
        }
    }

    #[test]
    fn weighted_sum_over_the_union_of_prisms() {
        let g = HexGrid::new(0.5, 0.5, -0.25);
        let (a, b) = (PrismId { q: 0, r: 0, layer: 0 }, PrismId { q: 1, r: 0, layer: 0 });
        let plan = map(g, &[(a, [10.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0])]);
        let learned = map(
            g,
            &[
                (a, [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                (b, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            ],
        );
        let c = combine(&[(&plan, 1.0), (&learned, 10.0)]);
        assert_eq!(c.counters[&a][0], 30.0);
        assert_eq!(c.counters[&a][3], 10.0);
        assert_eq!(c.counters[&b][1], 10.0);
        assert_eq!(c.counters.len(), 2);
        assert_eq!(c.grid, Some(g));
    }

    #[test]
    fn another_grid_is_rebinned_or_refused() {
        let g = HexGrid::new(0.5, 0.5, -0.25);
        let fine = HexGrid::new(0.25, 0.5, -0.25);
        let p = PrismId { q: 4, r: 0, layer: 0 }; // centre x = 4 * sqrt(3) * 0.25 = 1.732 m
        let learned = map(fine, &[(p, [1.0; 8])]);
        let plan = map(g, &[]);
        let c = combine(&[(&plan, 1.0), (&learned, 2.0)]);
        assert_eq!(c.counters.len(), 1);
        let (id, v) = c.counters.iter().next().unwrap();
        assert_eq!(*id, g.prism_of(fine.centre(p)));
        assert_eq!(*id, PrismId { q: 2, r: 0, layer: 0 });
        assert_eq!(v[5], 2.0);
        assert!(try_combine(&[(&plan, 1.0), (&learned, 2.0)]).is_err());
    }
}
