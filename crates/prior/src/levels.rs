//! A building's levels for the filter: the plan's and the prior file's levels as
//! [`footslam::Levels`], so that every level the engine and the tools report comes from the
//! building's own floor elevations and heights, never from one global floor height.

use floorplan::FloorPlan;
use footslam::{Level, Levels, LevelsError};

use crate::PriorFile;

/// The levels stored in a prior file (a version-1 file's heights are taken from its elevations).
pub fn levels_of(file: &PriorFile) -> Result<Levels, LevelsError> {
    Levels::new(file.levels.clone())
}

/// The levels of a floor plan.
pub fn plan_levels(plan: &FloorPlan) -> Result<Levels, LevelsError> {
    Levels::new(
        plan.levels
            .iter()
            .map(|l| Level {
                level: l.level,
                elevation: l.elevation,
                height: l.height,
            })
            .collect(),
    )
}
