//! Which floor a height belongs to. Recordings group hexagons per level, so a level can be
//! shown or hidden on its own; heights stay true in 3-D.

use footslam::{FilterConfig, StartPose};

/// Floors of `floor_height` metres counted from the start pose's level, as the filter counts them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Levels {
    pub start_level: i32,
    pub start_z: f64,
    pub floor_height: f64,
    /// Height of one prism layer: a floor's prisms start half a layer below its floor height.
    pub layer_height: f64,
}

impl Levels {
    pub fn new(start: &StartPose, config: &FilterConfig) -> Levels {
        let layers = config.layers_per_floor.max(1) as f64;
        Levels {
            start_level: start.level,
            start_z: start.z,
            floor_height: config.floor_height,
            layer_height: config.floor_height / layers,
        }
    }

    /// The level of a position (a particle, the estimate): the nearest floor, as the filter's
    /// estimate reports it.
    pub fn of_height(&self, z: f64) -> i32 {
        self.start_level + ((z - self.start_z) / self.floor_height).round() as i32
    }

    /// The level of a prism, from the height of its centre: the floor whose layers hold it.
    pub fn of_prism_centre(&self, z: f64) -> i32 {
        let above_first_layer = z - self.start_z + 0.5 * self.layer_height;
        self.start_level + (above_first_layer / self.floor_height).floor() as i32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_layers_of_a_floor_are_one_level() {
        let levels = Levels {
            start_level: 0,
            start_z: 0.0,
            floor_height: 3.0,
            layer_height: 0.5,
        };
        // Layer centres of floor 0 (grid origin half a layer below the start): 0.0, 0.5 .. 2.5.
        for k in 0..6 {
            assert_eq!(levels.of_prism_centre(k as f64 * 0.5), 0, "layer {k}");
        }
        assert_eq!(levels.of_prism_centre(3.0), 1);
        assert_eq!(levels.of_prism_centre(-0.5), -1);
        assert_eq!(levels.of_height(2.9), 1);
        assert_eq!(levels.of_height(-3.1), -1);
    }
}
