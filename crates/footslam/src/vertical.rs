//! The vertical model: which floor each particle is on, and its height.
//!
//! A real NavShoe's height drifts: stairs come out a few percent long or short, each floor adds a
//! few centimetres of offset, landings are noisy. Integrated over a walk, that puts a fix on the
//! wrong floor. So each particle keeps the level it last stood on, and its height is the
//! NavShoe's only while it climbs:
//! - a step is a **climb** when the NavShoe's height changed by more than [`CLIMB_METRES`] since the
//!   last message, or by more than [`FLAGGED_CLIMB_METRES`] in the direction its stairs flag says;
//!   on a climb the particle's height follows the NavShoe's change;
//! - on **flat** ground the particle's height snaps to the floor it is near: the drift of the
//!   climb before is gone, and the particle is on that floor's walking layer, the layer the prior's
//!   counters are on. Near means within what the NavShoe's height can be wrong by since the particle
//!   last stood on a floor ([`snap_tolerance`]: a few percent of the height climbed since, plus a
//!   few centimetres), and never beyond [`Levels::floor_near`]. A pause five steps up a flight is
//!   not near the floor it left: snapping there would throw the climb away, and the particle would
//!   reach the next floor a metre short. Part-way up (a half landing) nothing snaps and the height
//!   is kept as it is;
//! - a **level change** is such a snap onto another floor than the particle's: it happens only after
//!   a climb, and only when the height gained is nearer to the other floor's elevation than to the
//!   particle's own. With a prior that has stairs, a particle that changed level without having
//!   stood in a stairs area (a hexagon with stairs counters, or next to one) during the climb is
//!   weighted by [`OFF_STAIRS_FACTOR`]: people change floors on stairs.
//!
//! The stairs flag can contradict the height (flag `up` with the height falling, a flag with no
//! height change, a climb without a flag). The height decides: it is what the NavShoe measured,
//! the flag only derives from it. Each contradiction is counted in `FilterStats::stairs_contradictions`.

use std::collections::HashSet;

use crate::hexgrid::{Face, HexGrid, PrismId};
use crate::levels::Levels;
use crate::message::Stairs;
use crate::prior_map::PriorMap;

/// A height change above this since the last message is a climb, flag or not, metres (the
/// NavShoe's own threshold for its flag).
pub const CLIMB_METRES: f64 = 0.1;
/// With the stairs flag agreeing, a height change above this is already a climb, metres (noise on
/// a flat floor is a few centimetres).
pub const FLAGGED_CLIMB_METRES: f64 = 0.05;
/// Weight factor of a particle that changed level without having been on stairs.
pub const OFF_STAIRS_FACTOR: f64 = 0.01;
/// How far off a floor the NavShoe's height may be with no climb since it stood on one, metres:
/// the offset the height update adds per floor (a few centimetres), stairs and landing noise.
pub const SNAP_BASE_METRES: f64 = 0.25;
/// How far off it may be per metre climbed since: a unit measures stairs a few percent long or
/// short (1-3 % for the units we model, up to about 5 % seen on real ones).
pub const SNAP_PER_METRE_CLIMBED: f64 = 0.06;

/// How far from a floor's elevation a particle's height may be and still be on that floor, after
/// `climbed` metres of height change since it last stood on a floor.
pub fn snap_tolerance(climbed: f64) -> f64 {
    SNAP_BASE_METRES + SNAP_PER_METRE_CLIMBED * climbed
}

/// What one NavShoe step is, vertically.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Vertical {
    /// On a floor (or standing): heights snap.
    Flat,
    /// Up or down stairs (or a lift): heights follow the NavShoe.
    Climb,
}

/// How a stairs flag disagrees with the height it came with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contradiction {
    /// The height rose or fell by more than [`CLIMB_METRES`] with no flag.
    ClimbWithoutFlag,
    /// A flag with a height change of at most [`FLAGGED_CLIMB_METRES`].
    FlagWithoutClimb,
    /// A flag against the direction the height changed in.
    FlagAgainstHeight,
}

/// Whether a step with height change `dz` and stairs flag `flag` is a climb, and how the flag
/// contradicts the height, if it does. The height decides.
pub fn classify(dz: f64, flag: Stairs) -> (Vertical, Option<Contradiction>) {
    let agrees = match flag {
        Stairs::None => None,
        Stairs::Up => Some(dz > 0.0),
        Stairs::Down => Some(dz < 0.0),
    };
    let size = dz.abs();
    let climb = size > CLIMB_METRES || (agrees == Some(true) && size > FLAGGED_CLIMB_METRES);
    let contradiction = match agrees {
        None if size > CLIMB_METRES => Some(Contradiction::ClimbWithoutFlag),
        Some(_) if size <= FLAGGED_CLIMB_METRES => Some(Contradiction::FlagWithoutClimb),
        Some(false) => Some(Contradiction::FlagAgainstHeight),
        _ => None,
    };
    (if climb { Vertical::Climb } else { Vertical::Flat }, contradiction)
}

/// The hexagons of a prior's stairs (a prism with counters on its top or bottom face), with the
/// ring around them: a particle a hexagon off the flight is still on it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StairsAreas {
    hexagons: HashSet<(i32, i32)>,
}

impl StairsAreas {
    /// The stairs areas of `prior`, or None if it has none (no level change can be checked).
    pub fn of(prior: &PriorMap) -> Option<StairsAreas> {
        let grid = prior.grid.unwrap_or(HexGrid::new(1.0, 1.0, 0.0));
        let mut hexagons = HashSet::new();
        for (id, c) in &prior.counters {
            if c[Face::TOP.index()] > 0.0 || c[Face::BOTTOM.index()] > 0.0 {
                hexagons.insert((id.q, id.r));
                for k in 0..6 {
                    let n = grid.neighbour(*id, Face(k));
                    hexagons.insert((n.q, n.r));
                }
            }
        }
        (!hexagons.is_empty()).then_some(StairsAreas { hexagons })
    }

    pub fn contains(&self, prism: PrismId) -> bool {
        self.hexagons.contains(&(prism.q, prism.r))
    }
}

/// What the vertical model needs to know of the building, once per message.
#[derive(Clone, Copy)]
pub struct Building<'a> {
    pub levels: &'a Levels,
    pub stairs: Option<&'a StairsAreas>,
}

/// A particle's vertical state: the level it last stood on, whether it has been in a stairs area
/// since, and how much height it has climbed (up or down) since.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Floor {
    pub level: i32,
    pub on_stairs: bool,
    pub climbed: f64,
}

impl Floor {
    /// The particle's height after a step of `dz` from height `z` (in prism `prism`), and the
    /// weight factor of what it did (1 unless it changed level off the stairs).
    pub fn settle(&mut self, z: f64, dz: f64, step: Vertical, prism: PrismId, building: Building) -> (f64, f64) {
        if step == Vertical::Climb {
            if let Some(stairs) = building.stairs {
                self.on_stairs |= stairs.contains(prism);
            }
            self.climbed += dz.abs();
            return (z + dz, 1.0);
        }
        let floor = building.levels.elevation(self.level);
        if z == floor {
            return (z, 1.0);
        }
        let near = building
            .levels
            .floor_near(z)
            .filter(|&l| (z - building.levels.elevation(l)).abs() <= snap_tolerance(self.climbed));
        let Some(level) = near else {
            // Part-way between floors: the height as measured (a slow step up a flight too).
            self.climbed += dz.abs();
            return (z + dz, 1.0);
        };
        let factor = if level != self.level && building.stairs.is_some() && !self.on_stairs {
            OFF_STAIRS_FACTOR
        } else {
            1.0
        };
        self.level = level;
        self.on_stairs = false;
        self.climbed = 0.0;
        (building.levels.elevation(level), factor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::levels::Level;

    fn uneven() -> Levels {
        let mut elevation = 0.0;
        let mut out = Vec::new();
        for (level, h) in [4.5, 3.2, 3.2, 3.8].into_iter().enumerate() {
            out.push(Level {
                level: level as i32,
                elevation,
                height: h,
            });
            elevation += h;
        }
        Levels::new(out).unwrap()
    }

    #[test]
    fn the_height_decides_and_every_contradicting_flag_is_named() {
        use Contradiction::*;
        use Vertical::*;
        assert_eq!(classify(0.3, Stairs::Up), (Climb, None));
        assert_eq!(classify(-0.3, Stairs::Down), (Climb, None));
        assert_eq!(
            classify(0.07, Stairs::Up),
            (Climb, None),
            "a slow climb the flag confirms"
        );
        assert_eq!(classify(0.07, Stairs::None), (Flat, None), "landing noise");
        assert_eq!(classify(0.0, Stairs::None), (Flat, None));
        assert_eq!(classify(0.3, Stairs::None), (Climb, Some(ClimbWithoutFlag)));
        assert_eq!(classify(0.01, Stairs::Up), (Flat, Some(FlagWithoutClimb)));
        assert_eq!(classify(-0.3, Stairs::Up), (Climb, Some(FlagAgainstHeight)));
        assert_eq!(classify(0.07, Stairs::Down), (Flat, Some(FlagAgainstHeight)));
    }

    /// A flight of `rise` metres in one-second steps, then flat steps with centimetre noise.
    fn climb(floor: &mut Floor, z: f64, rise: f64, building: Building, prism: PrismId) -> (f64, f64) {
        let (mut z, mut factor) = (z, 1.0);
        let steps = (rise.abs() / 0.4).ceil() as usize;
        for _ in 0..steps {
            let (nz, f) = floor.settle(z, rise / steps as f64, Vertical::Climb, prism, building);
            z = nz;
            factor *= f;
        }
        for noise in [0.02, -0.03, 0.01] {
            let (nz, f) = floor.settle(z, noise, Vertical::Flat, prism, building);
            z = nz;
            factor *= f;
        }
        (z, factor)
    }

    #[test]
    fn stairs_measured_long_or_short_end_on_the_right_floor_at_its_elevation() {
        let levels = uneven();
        let building = Building {
            levels: &levels,
            stairs: None,
        };
        let prism = PrismId { q: 0, r: 0, layer: 0 };
        for scale in [0.95, 1.0, 1.03, 1.05] {
            let mut floor = Floor::default();
            let mut z = 0.0;
            // Up through every floor, with 4 cm of offset per flight, and back down.
            for (level, rise) in [(1, 4.5), (2, 3.2), (3, 3.2)] {
                (z, _) = climb(&mut floor, z, scale * rise + 0.04, building, prism);
                assert_eq!(floor.level, level, "scale {scale}");
                assert_eq!(z, levels.elevation(level), "snapped to the floor");
            }
            for (level, rise) in [(2, -3.2), (1, -3.2), (0, -4.5)] {
                (z, _) = climb(&mut floor, z, scale * rise + 0.04, building, prism);
                assert_eq!((floor.level, z), (level, levels.elevation(level)), "scale {scale}");
            }
        }
    }

    #[test]
    fn a_pause_a_few_steps_up_a_flight_keeps_the_climb() {
        let levels = uneven();
        let building = Building {
            levels: &levels,
            stairs: None,
        };
        let prism = PrismId { q: 0, r: 0, layer: 0 };
        // Up the 3.2 m flight from level 1, stairs 2.5 % short, with one slow step (9 cm, no
        // flag: flat) after 0.7 m, then the rest of the flight and a pause at its top.
        let mut floor = Floor {
            level: 1,
            ..Floor::default()
        };
        let mut z = levels.elevation(1);
        for dz in [0.2, 0.25, 0.25] {
            (z, _) = floor.settle(z, dz * 0.975, Vertical::Climb, prism, building);
        }
        (z, _) = floor.settle(z, 0.09, Vertical::Flat, prism, building);
        assert!((z - levels.elevation(1) - 0.77).abs() < 0.02, "the climb is kept: {z}");
        assert_eq!(floor.level, 1);
        while z < levels.elevation(2) - 0.1 {
            (z, _) = floor.settle(z, 0.3 * 0.975, Vertical::Climb, prism, building);
        }
        (z, _) = floor.settle(z, 0.01, Vertical::Flat, prism, building);
        assert_eq!((floor.level, z), (2, levels.elevation(2)));
        // Near the floor it left, with no climb to speak of, a particle still snaps back.
        let mut floor = Floor::default();
        assert_eq!(floor.settle(0.2, 0.02, Vertical::Flat, prism, building), (0.0, 1.0));
    }

    #[test]
    fn a_half_landing_keeps_its_height_and_the_level() {
        let levels = uneven();
        let building = Building {
            levels: &levels,
            stairs: None,
        };
        let prism = PrismId { q: 0, r: 0, layer: 0 };
        let mut floor = Floor::default();
        let (z, _) = climb(&mut floor, 0.0, 2.3, building, prism);
        assert_eq!(floor.level, 0);
        assert!((z - 2.3).abs() < 0.05, "{z}");
        let (z, _) = climb(&mut floor, z, 2.2, building, prism);
        assert_eq!((floor.level, z), (1, 4.5));
    }

    #[test]
    fn a_level_change_off_the_prior_s_stairs_is_weighted_down() {
        let levels = uneven();
        let grid = HexGrid::new(0.5, 0.5, -0.25);
        let on = grid.prism_of([5.0, 1.0, 1.0]);
        let mut prior = PriorMap {
            grid: Some(grid),
            counters: Default::default(),
        };
        prior.counters.insert(on, [12.5, 12.5, 0.0, 0.0, 0.0, 12.5, 25.0, 25.0]);
        let stairs = StairsAreas::of(&prior).unwrap();
        let building = Building {
            levels: &levels,
            stairs: Some(&stairs),
        };
        let next_to = grid.neighbour(on, Face(2));
        let far = grid.prism_of([15.0, 1.0, 0.0]);
        for (prism, want) in [(on, 1.0), (next_to, 1.0), (far, OFF_STAIRS_FACTOR)] {
            let mut floor = Floor::default();
            let (z, factor) = climb(&mut floor, 0.0, 4.6, building, prism);
            assert_eq!((floor.level, z, factor), (1, 4.5, want), "{prism:?}");
        }
        // Staying on the floor costs nothing, wherever.
        let mut floor = Floor::default();
        assert_eq!(floor.settle(0.0, 0.03, Vertical::Flat, far, building), (0.0, 1.0));
    }
}
