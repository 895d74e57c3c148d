//! Level floors and stairs from the height change between strides (the paper's HUPT).
//!
//! At each stance the foot's height is compared with its height at the previous stance: a change
//! of less than one stair rise per stride means a level floor, whose height is then held by a
//! height update (removing vertical drift); more means stairs, and the next level stance starts a
//! new floor at its own height.

use navshoe_message::Stairs;

/// The floor the foot is on, or the stairs it is climbing.
pub struct FloorTracker {
    rise: f64,
    floor_height: Option<f64>,
    last_stance_height: Option<f64>,
    pub stairs: Stairs,
}

impl FloorTracker {
    /// `rise`: the height change per stride (m) above which a stride is on stairs.
    pub fn new(rise: f64) -> Self {
        FloorTracker {
            rise,
            floor_height: None,
            last_stance_height: None,
            stairs: Stairs::None,
        }
    }

    /// Records one stance at height `z`; returns the floor height to hold if the floor is level.
    pub fn stance(&mut self, z: f64) -> Option<f64> {
        let change = z - self.last_stance_height.unwrap_or(z);
        self.last_stance_height = Some(z);
        self.stairs = if change > self.rise {
            Stairs::Up
        } else if change < -self.rise {
            Stairs::Down
        } else {
            Stairs::None
        };
        if self.stairs == Stairs::None {
            // Level: keep the floor we are on, or start a new one here after stairs.
            Some(*self.floor_height.get_or_insert(z))
        } else {
            self.floor_height = None;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_then_up_two_flights_then_level() {
        let mut floor = FloorTracker::new(0.15);
        assert_eq!(floor.stance(0.0), Some(0.0));
        assert_eq!(floor.stance(0.03), Some(0.0)); // drift on a level floor is held at 0
        assert_eq!(floor.stance(0.36), None);
        assert_eq!(floor.stairs, Stairs::Up);
        assert_eq!(floor.stance(0.70), None);
        assert_eq!(floor.stance(0.72), Some(0.72)); // new floor
        assert_eq!(floor.stairs, Stairs::None);
        assert_eq!(floor.stance(0.40), None);
        assert_eq!(floor.stairs, Stairs::Down);
    }
}
