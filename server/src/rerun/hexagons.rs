//! Counters per prism (a prior, or what the best particle learned) as points at the prism centres,
//! one batch per level, coloured by how much was counted there.

use std::collections::BTreeMap;

use ::rerun::Points3D;
use footslam::{HexGrid, PriorMap, PrismId};

use super::levels::Levels;
use super::palette;

/// One level's prisms: centres and colours, in prism order (deterministic).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LevelHexagons {
    pub centres: Vec<[f32; 3]>,
    pub colours: Vec<[u8; 4]>,
}

impl LevelHexagons {
    pub fn points(&self, grid: &HexGrid) -> Points3D {
        Points3D::new(self.centres.iter().copied())
            .with_colors(self.colours.iter().copied())
            .with_radii([(0.5 * grid.radius) as f32])
    }
}

/// The prisms of `map` with a non-zero counter, per level. Colour: the prism's total count on a
/// log scale relative to the largest; repelling (negative) prisms in red.
pub fn by_level(map: &PriorMap, grid: &HexGrid, levels: &Levels) -> BTreeMap<i32, LevelHexagons> {
    let mut prisms: Vec<(PrismId, f64)> = map
        .counters
        .iter()
        .map(|(id, c)| (*id, c.iter().map(|&v| v as f64).sum::<f64>()))
        .filter(|(_, total)| *total != 0.0)
        .collect();
    prisms.sort_by_key(|(id, _)| *id);
    let most = prisms.iter().map(|(_, t)| *t).fold(0.0f64, f64::max);
    let mut out: BTreeMap<i32, LevelHexagons> = BTreeMap::new();
    for (id, total) in prisms {
        let c = grid.centre(id);
        let level = out.entry(levels.of_prism_centre(c[2])).or_default();
        level.centres.push([c[0] as f32, c[1] as f32, c[2] as f32]);
        level.colours.push(if total < 0.0 {
            palette::REPEL
        } else {
            palette::ramp((1.0 + total).ln() / (1.0 + most).ln().max(f64::MIN_POSITIVE))
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prisms_are_grouped_per_level_and_coloured_by_count() {
        let grid = HexGrid::new(0.5, 0.5, -0.25);
        let levels = Levels {
            start_level: 0,
            start_z: 0.0,
            floor_height: 3.0,
            layer_height: 0.5,
        };
        let mut map = PriorMap {
            grid: Some(grid),
            counters: Default::default(),
        };
        map.counters.insert(
            PrismId { q: 0, r: 0, layer: 0 },
            [9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        map.counters.insert(PrismId { q: 1, r: 0, layer: 5 }, [0.0; 8]);
        map.counters.insert(PrismId { q: 2, r: 0, layer: 6 }, [1.0; 8]);
        map.counters.insert(PrismId { q: 3, r: 0, layer: 0 }, [-1.0; 8]);
        let levels = by_level(&map, &grid, &levels);
        assert_eq!(levels.keys().copied().collect::<Vec<_>>(), vec![0, 1]);
        assert_eq!(levels[&0].centres.len(), 2, "the all-zero prism is left out");
        assert_eq!(levels[&0].colours, vec![palette::ramp(1.0), palette::REPEL]);
        assert_eq!(levels[&1].centres, vec![[(2.0 * 3f64.sqrt() * 0.5) as f32, 0.0, 3.0]]);
    }
}
