//! Floors that share counts: where a corridor walked on one floor is evidence for another floor.
//!
//! Office and residential floors repeat, and the paper's maps got "more and more refined when an
//! area was explored twice, including same areas of different floors". A hall on the ground floor
//! does not repeat upstairs, so sharing counts everywhere carries a corridor into a hall. Counts
//! are shared by *folding* a prism onto the same place of a lower floor (the prism keeps its
//! height above its own floor, so floors of different heights fold correctly):
//! - with a prior, per hexagon: a hexagon of a floor folds onto the lowest floor whose prior at
//!   that hexagon says the same thing (both walkable, their faces' walkability alike within
//!   [`ALIKE_SHARE`]); where the floors' walls differ, each floor keeps its own counts;
//! - without a prior, nothing says where floors differ: every floor folds onto the start's floor
//!   (`floors_alike`), or none does. The suite measures both (docs/footslam.md).
//!
//! The prior map itself is never folded: it is the building as known.

use std::collections::HashMap;

use crate::hexgrid::{Face, HexGrid, PrismId};
use crate::levels::Levels;
use crate::prior_map::PriorMap;
use crate::transition::PrismHasher;

/// Two floors' priors at a hexagon say the same thing when the faces' shares of their counters
/// overlap by at least this much (sum over faces of the smaller share): a hexagon in a corridor
/// and the same hexagon in a hall overlap by about a half, the same corridor on two floors by
/// nearly one.
pub const ALIKE_SHARE: f64 = 0.8;

/// Floors beyond the building's listed levels that still fold (a filter without a building has
/// one listed level, its start's); further away, a prism keeps its own counts.
const TABLE_MARGIN_FLOORS: i32 = 10;

type HexMap<V> = HashMap<(i32, i32, i32), V, std::hash::BuildHasherDefault<PrismHasher>>;

/// Where each prism's learned counts are kept.
#[derive(Clone, Debug)]
pub struct FloorFold {
    /// The first layer of the table.
    lo: i32,
    /// Per layer from `lo`: its level and its offset above that level's walking layer.
    layers: Vec<(i32, i32)>,
    /// Walking layer of every level in the table (level -> layer), lowest level first.
    walking: Vec<(i32, i32)>,
    rule: Rule,
}

#[derive(Clone, Debug)]
enum Rule {
    /// Every floor onto one level.
    All { onto: i32 },
    /// Per hexagon and level, the level it folds onto (missing: its own).
    PerHexagon(HexMap<i32>),
}

impl FloorFold {
    /// Every floor folded onto `onto` (no prior: the start's level).
    pub fn all(grid: &HexGrid, levels: &Levels, onto: i32) -> FloorFold {
        FloorFold::table(grid, levels, Rule::All { onto })
    }

    /// Per hexagon, from the prior: a floor folds onto the lowest floor whose prior agrees there.
    pub fn from_prior(grid: &HexGrid, levels: &Levels, prior: &PriorMap) -> FloorFold {
        let mut fold = FloorFold::table(grid, levels, Rule::PerHexagon(HexMap::default()));
        let listed: Vec<(i32, i32)> = levels
            .as_slice()
            .iter()
            .map(|l| (l.level, levels.walking_layer(grid, l.level)))
            .collect();
        let mut onto = HexMap::default();
        for (k, &(level, layer)) in listed.iter().enumerate() {
            for (id, counters) in prior.counters.iter().filter(|(id, _)| id.layer == layer) {
                let lower = listed[..k].iter().find(|&&(_, below)| {
                    prior
                        .counters
                        .get(&PrismId { layer: below, ..*id })
                        .is_some_and(|other| alike(counters, other))
                });
                if let Some(&(target, _)) = lower {
                    onto.insert((id.q, id.r, level), target);
                }
            }
        }
        fold.rule = Rule::PerHexagon(onto);
        fold
    }

    fn table(grid: &HexGrid, levels: &Levels, rule: Rule) -> FloorFold {
        let listed = levels.as_slice();
        let first = listed[0].level.saturating_sub(TABLE_MARGIN_FLOORS);
        let last = listed[listed.len() - 1].level.saturating_add(TABLE_MARGIN_FLOORS);
        let walking: Vec<(i32, i32)> = (first..=last)
            .map(|level| (level, levels.walking_layer(grid, level)))
            .collect();
        let lo = walking[0].1;
        let hi = walking[walking.len() - 1].1;
        let layers = (lo..=hi)
            .map(|layer| {
                // The level whose walking layer is the highest at or below this layer.
                let k = walking.partition_point(|&(_, w)| w <= layer) - 1;
                (walking[k].0, layer - walking[k].1)
            })
            .collect();
        FloorFold {
            lo,
            layers,
            walking,
            rule,
        }
    }

    /// The level and offset of `layer`, if the table has it.
    fn place(&self, layer: i32) -> Option<(i32, i32)> {
        let i = usize::try_from(layer.checked_sub(self.lo)?).ok()?;
        self.layers.get(i).copied()
    }

    fn walking_layer(&self, level: i32) -> Option<i32> {
        let first = self.walking.first()?.0;
        let i = usize::try_from(level.checked_sub(first)?).ok()?;
        self.walking.get(i).map(|&(_, w)| w)
    }

    /// The level `level`'s hexagon (q, r) folds onto.
    fn target(&self, q: i32, r: i32, level: i32) -> i32 {
        match &self.rule {
            Rule::All { onto } => *onto,
            Rule::PerHexagon(onto) => onto.get(&(q, r, level)).copied().unwrap_or(level),
        }
    }

    /// The prism whose counters `id`'s crossings are counted on.
    pub fn key(&self, id: PrismId) -> PrismId {
        let Some((level, offset)) = self.place(id.layer) else {
            return id;
        };
        let target = self.target(id.q, id.r, level);
        if target == level {
            return id;
        }
        match self.walking_layer(target) {
            // A taller floor's layers beyond the lower floor's height stay its own.
            Some(w) if self.place(w + offset).is_some_and(|(l, _)| l == target) => PrismId {
                layer: w + offset,
                ..id
            },
            _ => id,
        }
    }

    /// Every prism of the table whose counts are kept on `key` (the prisms standing for it).
    pub fn unfold(&self, key: PrismId, mut f: impl FnMut(PrismId)) {
        let Some((target, offset)) = self.place(key.layer) else {
            return f(key);
        };
        for &(level, w) in &self.walking {
            let id = PrismId {
                layer: w + offset,
                ..key
            };
            if level == target || (self.place(id.layer).is_some_and(|(l, _)| l == level) && self.key(id) == key) {
                f(id);
            }
        }
    }
}

/// Whether two prisms' prior counters say the same thing about their faces.
fn alike(a: &[f32; Face::COUNT], b: &[f32; Face::COUNT]) -> bool {
    let share = |c: &[f32; Face::COUNT]| {
        let total: f64 = c.iter().map(|&v| f64::from(v.max(0.0))).sum();
        (total > 0.0).then(|| c.map(|v| f64::from(v.max(0.0)) / total))
    };
    match (share(a), share(b)) {
        (Some(a), Some(b)) => a.iter().zip(&b).map(|(x, y)| x.min(*y)).sum::<f64>() >= ALIKE_SHARE,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::levels::Level;

    fn uneven() -> Levels {
        Levels::new(vec![
            Level {
                level: 0,
                elevation: 0.0,
                height: 4.5,
            },
            Level {
                level: 1,
                elevation: 4.5,
                height: 3.2,
            },
            Level {
                level: 2,
                elevation: 7.7,
                height: 3.2,
            },
        ])
        .expect("valid levels")
    }

    #[test]
    fn floors_of_different_heights_fold_floor_onto_floor() {
        let grid = HexGrid::new(0.5, 0.5, -0.25);
        let levels = uneven();
        let fold = FloorFold::all(&grid, &levels, 0);
        for level in [1, 2] {
            let w = levels.walking_layer(&grid, level);
            let id = PrismId { q: 3, r: -1, layer: w };
            // On the floor: onto the ground floor's walking layer, not `layer mod 6`.
            assert_eq!(fold.key(id).layer, levels.walking_layer(&grid, 0), "level {level}");
            // One layer up (stairs): one layer above the ground floor's.
            assert_eq!(
                fold.key(PrismId { layer: w + 1, ..id }).layer,
                levels.walking_layer(&grid, 0) + 1
            );
        }
        // The ground floor's 9 layers: the top ones have no counterpart on a 3.2 m floor and
        // fold onto nothing; every unfolded prism maps back onto its key.
        let key = PrismId {
            q: 3,
            r: -1,
            layer: levels.walking_layer(&grid, 0),
        };
        let mut back = Vec::new();
        fold.unfold(key, |id| back.push(id.layer));
        assert_eq!(
            back.len(),
            levels.as_slice().len() + 2 * TABLE_MARGIN_FLOORS as usize,
            "{back:?}"
        );
        for layer in back {
            assert_eq!(fold.key(PrismId { layer, ..key }), key);
        }
    }

    #[test]
    fn a_hall_does_not_fold_onto_the_corridor_below() {
        let grid = HexGrid::new(0.5, 0.5, -0.25);
        let levels = uneven();
        let [w0, w1, w2] = [0, 1, 2].map(|l| levels.walking_layer(&grid, l));
        let corridor = [50.0, 0.0, 0.0, 50.0, 0.0, 0.0, 0.0, 0.0];
        let hall = [
            100.0 / 6.0,
            100.0 / 6.0,
            100.0 / 6.0,
            100.0 / 6.0,
            100.0 / 6.0,
            100.0 / 6.0,
            0.0,
            0.0,
        ];
        let mut prior = PriorMap::default();
        // Hexagon A: corridor on every floor. Hexagon B: corridor on 0, hall on 1, corridor on 2.
        for (q, layers) in [(0, [corridor, corridor, corridor]), (1, [corridor, hall, corridor])] {
            for (w, c) in [w0, w1, w2].into_iter().zip(layers) {
                prior.counters.insert(PrismId { q, r: 0, layer: w }, c);
            }
        }
        let fold = FloorFold::from_prior(&grid, &levels, &prior);
        let at = |q, layer| fold.key(PrismId { q, r: 0, layer }).layer;
        assert_eq!([at(0, w1), at(0, w2)], [w0, w0]);
        assert_eq!(at(1, w1), w1, "the hall keeps its own counts");
        assert_eq!(at(1, w2), w0, "the corridor above the hall is the ground floor's");
        // A hexagon with no prior on the floor keeps its own counts.
        assert_eq!(at(7, w2), w2);
    }
}
