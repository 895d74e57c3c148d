//! The building's levels: which floor a height is on.
//!
//! Real buildings have floors of their own heights (a 4.5 m ground floor under 3.2 m offices), so a
//! level always comes from the building's own elevations, never from one global floor height. A
//! height belongs to the level whose floor elevation is nearest: half-way up a flight is the
//! boundary, and slabs between a floor-to-ceiling height and the next floor are allowed. Below the
//! lowest and above the highest level the table goes on with that level's own height, so a filter
//! without any building (one uniform level anchored at the start) reads exactly as before.
//!
//! The walking layer of a level (the prism layer holding its floor elevation) is one definition for
//! the prior, which puts a level's floor counters there, and for the filter, which holds a
//! particle's height at its floor's elevation on flat ground ([`Levels::floor_near`]).

use serde::{Deserialize, Serialize};

use crate::hexgrid::HexGrid;

/// Two levels whose floor-to-ceiling spaces overlap by more than this are a broken plan, metres.
pub const OVERLAP_TOLERANCE: f64 = 0.01;

/// A height is on a floor (and snaps to it on flat ground) within this share of the distance to
/// the next floor in its direction: a quarter of a 3 m floor, well above a few percent of stairs
/// scale error plus centimetres of offset, well below a half landing.
pub const SNAP_SHARE: f64 = 0.25;
/// ... and never further than this from the floor, metres (a 6 m lobby's mezzanine is no floor).
pub const SNAP_METRES: f64 = 0.75;

/// The prism layer of a walker standing on a floor at `elevation`.
pub fn walking_layer(grid: &HexGrid, elevation: f64) -> i32 {
    grid.layer_of(elevation)
}

/// A level number from a count of floors, saturated: absurd heights give absurd levels, not an
/// overflow.
fn level_number(base: i32, floors: f64) -> i32 {
    (f64::from(base) + floors.round()).clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
}

/// One level of a building.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Level {
    /// Level number: -1 basement, 0 ground floor, 1 first floor, ...
    pub level: i32,
    /// Floor elevation in the building frame, metres.
    pub elevation: f64,
    /// Floor-to-ceiling (or floor-to-next-floor) height, metres.
    pub height: f64,
}

/// Why a list of levels cannot be a building's.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LevelsError {
    #[error("a building needs at least one level")]
    Empty,
    #[error("level {level}: `{field}` = {value} must be a finite number{}", if *.field == "height" { " above 0" } else { "" })]
    Invalid {
        level: i32,
        field: &'static str,
        value: f64,
    },
    #[error("level {level} is listed twice")]
    Duplicate { level: i32 },
    #[error("level {upper} (elevation {upper_elevation} m) is not above level {lower} (elevation {lower_elevation} m)")]
    NotAscending {
        lower: i32,
        lower_elevation: f64,
        upper: i32,
        upper_elevation: f64,
    },
    #[error("level {lower} ({lower_top:.2} m at its ceiling) overlaps level {upper} (floor at {upper_elevation:.2} m)")]
    Overlap {
        lower: i32,
        lower_top: f64,
        upper: i32,
        upper_elevation: f64,
    },
}

/// The levels of a building, sorted by elevation (and so by level number).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Levels {
    levels: Vec<Level>,
}

impl Levels {
    /// A building's levels, checked: finite elevations, positive heights, level numbers and
    /// elevations rising together, no two levels overlapping.
    pub fn new(mut levels: Vec<Level>) -> Result<Levels, LevelsError> {
        if levels.is_empty() {
            return Err(LevelsError::Empty);
        }
        for l in &levels {
            if !l.elevation.is_finite() {
                return Err(LevelsError::Invalid {
                    level: l.level,
                    field: "elevation",
                    value: l.elevation,
                });
            }
            if !(l.height.is_finite() && l.height > 0.0) {
                return Err(LevelsError::Invalid {
                    level: l.level,
                    field: "height",
                    value: l.height,
                });
            }
        }
        levels.sort_by_key(|l| l.level);
        for pair in levels.windows(2) {
            let (lower, upper) = (pair[0], pair[1]);
            if lower.level == upper.level {
                return Err(LevelsError::Duplicate { level: lower.level });
            }
            if upper.elevation <= lower.elevation {
                return Err(LevelsError::NotAscending {
                    lower: lower.level,
                    lower_elevation: lower.elevation,
                    upper: upper.level,
                    upper_elevation: upper.elevation,
                });
            }
            if lower.elevation + lower.height > upper.elevation + OVERLAP_TOLERANCE {
                return Err(LevelsError::Overlap {
                    lower: lower.level,
                    lower_top: lower.elevation + lower.height,
                    upper: upper.level,
                    upper_elevation: upper.elevation,
                });
            }
        }
        Ok(Levels { levels })
    }

    /// No building known: one level of `floor_height` at the start, repeated up and down.
    pub fn uniform(floor_height: f64, level: i32, elevation: f64) -> Levels {
        Levels {
            levels: vec![Level {
                level,
                elevation,
                height: floor_height,
            }],
        }
    }

    /// The levels, lowest first.
    pub fn as_slice(&self) -> &[Level] {
        &self.levels
    }

    /// The level a foot at height `z` stands on: the one whose floor is nearest.
    pub fn level_of(&self, z: f64) -> i32 {
        let lowest = self.levels[0];
        let highest = self.levels[self.levels.len() - 1];
        if z <= lowest.elevation {
            return level_number(lowest.level, -(lowest.elevation - z) / lowest.height);
        }
        if z >= highest.elevation {
            return level_number(highest.level, (z - highest.elevation) / highest.height);
        }
        // Between two listed floors: the upper one from half-way up.
        let upper = self.levels.partition_point(|l| l.elevation <= z);
        let (below, above) = (self.levels[upper - 1], self.levels[upper]);
        if z - below.elevation < above.elevation - z {
            below.level
        } else {
            above.level
        }
    }

    /// The floor elevation of `level`: listed, or continued from the nearest end of the table.
    pub fn elevation(&self, level: i32) -> f64 {
        let lowest = self.levels[0];
        let highest = self.levels[self.levels.len() - 1];
        if level < lowest.level {
            return lowest.elevation - (i64::from(lowest.level) - i64::from(level)) as f64 * lowest.height;
        }
        if level > highest.level {
            return highest.elevation + (i64::from(level) - i64::from(highest.level)) as f64 * highest.height;
        }
        match self.levels.binary_search_by_key(&level, |l| l.level) {
            Ok(i) => self.levels[i].elevation,
            // A level number missing between two listed ones: half-way, so `level_of` stays monotone.
            Err(i) => 0.5 * (self.levels[i - 1].elevation + self.levels[i].elevation),
        }
    }

    /// The level whose floor `z` is on, if it is near enough to snap to it: within [`SNAP_SHARE`]
    /// of the distance to the neighbouring floor on its side, and [`SNAP_METRES`]. None on a half
    /// landing or part-way up a flight.
    pub fn floor_near(&self, z: f64) -> Option<i32> {
        let level = self.level_of(z);
        let floor = self.elevation(level);
        let spacing = if z >= floor {
            self.elevation(level.saturating_add(1)) - floor
        } else {
            floor - self.elevation(level.saturating_sub(1))
        };
        ((z - floor).abs() <= (SNAP_SHARE * spacing).min(SNAP_METRES)).then_some(level)
    }

    /// The prism layer a walker on `level` is in on `grid`: [`walking_layer`] of its elevation.
    pub fn walking_layer(&self, grid: &HexGrid, level: i32) -> i32 {
        walking_layer(grid, self.elevation(level))
    }

    /// The listed level `level`, if the building has it.
    pub fn get(&self, level: i32) -> Option<&Level> {
        self.levels
            .binary_search_by_key(&level, |l| l.level)
            .ok()
            .map(|i| &self.levels[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The building: floors 4.5, 3.2, 3.2 and 3.8 m high.
    fn uneven() -> Levels {
        let heights = [4.5, 3.2, 3.2, 3.8];
        let mut elevation = 0.0;
        let mut out = Vec::new();
        for (level, h) in heights.iter().enumerate() {
            out.push(Level {
                level: level as i32,
                elevation,
                height: *h,
            });
            elevation += h;
        }
        Levels::new(out).unwrap()
    }

    #[test]
    fn uneven_floors_give_the_right_level_where_one_floor_height_does_not() {
        let levels = uneven();
        // Level 3's floor is at 4.5 + 3.2 + 3.2 = 10.9 m: a global 3 m rule says level 4.
        assert_eq!(levels.level_of(10.9), 3);
        assert_eq!((10.9_f64 / 3.0).round() as i32, 4);
        assert_eq!(levels.level_of(4.5 + 0.3), 1);
        assert_eq!(levels.level_of(4.5 - 0.3), 1, "near the first floor, from below");
        assert_eq!(levels.level_of(2.2), 0, "half-way up the 4.5 m flight, less than half");
        assert_eq!(levels.level_of(2.3), 1);
        assert_eq!(levels.level_of(-0.4), 0);
        assert_eq!(
            levels.level_of(-4.0),
            -1,
            "below the table: the ground floor's height goes on"
        );
        assert_eq!(levels.level_of(10.9 + 3.8), 4, "above: the top floor's height goes on");
        assert!((levels.elevation(3) - 10.9).abs() < 1e-12);
        assert!((levels.elevation(5) - (10.9 + 7.6)).abs() < 1e-12);
    }

    #[test]
    fn heights_snap_to_a_floor_only_near_it() {
        let levels = uneven();
        // Stairs 3 % long over the 4.5 m flight and 5 cm of offset: still the first floor.
        assert_eq!(levels.floor_near(4.5 * 1.03 + 0.05), Some(1));
        assert_eq!(levels.floor_near(4.5 * 0.97 - 0.05), Some(1));
        // A half landing of the 4.5 m flight, and of a 3.2 m one, is on no floor.
        assert_eq!(levels.floor_near(2.25), None);
        assert_eq!(levels.floor_near(4.5 + 1.6), None);
        // A quarter of the 3.2 m floor above level 2 is 0.8 m, capped at 0.75 m.
        assert_eq!(levels.floor_near(7.7 + 0.74), Some(2));
        assert_eq!(levels.floor_near(7.7 + 0.76), None);
        // Below the ground floor, the basement spacing is the ground floor's own height.
        assert_eq!(levels.floor_near(-0.5), Some(0));
    }

    #[test]
    fn absurd_heights_saturate_instead_of_overflowing() {
        let levels = uneven();
        assert_eq!(levels.level_of(1e300), i32::MAX);
        assert_eq!(levels.level_of(-1e300), i32::MIN);
        assert!(levels.elevation(i32::MAX).is_finite());
        assert!(levels.elevation(i32::MIN).is_finite());
        assert_eq!(
            levels.floor_near(1e12),
            None,
            "far above the last level the table can number"
        );
    }

    #[test]
    fn uniform_levels_read_as_one_floor_height_from_the_start() {
        let levels = Levels::uniform(3.0, 1, 3.2);
        for (z, level) in [(3.2, 1), (4.6, 1), (4.8, 2), (0.2, 0), (-2.9, -1), (15.2, 5)] {
            assert_eq!(levels.level_of(z), level, "z = {z}");
            assert_eq!(level, 1 + ((z - 3.2) / 3.0_f64).round() as i32);
        }
    }

    #[test]
    fn broken_level_lists_are_refused_with_the_level_named() {
        let l = |level, elevation, height| Level {
            level,
            elevation,
            height,
        };
        assert_eq!(Levels::new(vec![]), Err(LevelsError::Empty));
        let e = Levels::new(vec![l(0, 0.0, 4.0), l(1, 3.5, 3.0)]).unwrap_err();
        assert!(matches!(e, LevelsError::Overlap { lower: 0, upper: 1, .. }), "{e}");
        assert!(e.to_string().contains("level 0"), "{e}");
        let e = Levels::new(vec![l(0, 0.0, 3.0), l(1, -3.0, 3.0)]).unwrap_err();
        assert!(matches!(e, LevelsError::NotAscending { .. }), "{e}");
        let e = Levels::new(vec![l(0, 0.0, 3.0), l(0, 3.0, 3.0)]).unwrap_err();
        assert_eq!(e, LevelsError::Duplicate { level: 0 });
        let e = Levels::new(vec![l(2, f64::NAN, 3.0)]).unwrap_err();
        assert!(e.to_string().contains("`elevation`"), "{e}");
        let e = Levels::new(vec![l(2, 0.0, -1.0)]).unwrap_err();
        assert!(
            e.to_string().contains("`height` = -1 must be a finite number above 0"),
            "{e}"
        );
        // A slab between a floor-to-ceiling height and the next floor is a gap, not an error.
        let levels = Levels::new(vec![l(0, 0.0, 2.7), l(1, 3.0, 2.7)]).unwrap();
        assert_eq!(levels.level_of(2.8), 1);
    }
}
