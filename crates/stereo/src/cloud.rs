//! Disparities to metric points: each pixel with a disparity d becomes the point at depth baseline * f / (d + doffs)
//! on its ray through the left camera, coloured from the left image, and a rigid pose carries the points from the
//! camera's frame into the building's.

use crate::calib::Calibration;
use crate::disparity::DisparityMap;
use crate::image::Image;

/// A point (metres) with the colour of the pixel it was seen in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColouredPoint {
    pub position: [f64; 3],
    pub colour: [u8; 3],
}

/// A camera's pose: `building = rotation * camera + translation`, the camera frame being x right, y down, z
/// forward (the left camera's optical centre at its origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Row-major rotation matrix.
    pub rotation: [[f64; 3]; 3],
    pub translation: [f64; 3],
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// The camera-frame point `p` in the building frame.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        std::array::from_fn(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i])
    }
}

/// The points of every pixel with a disparity, in the left camera's frame. Pixels whose depth is not positive
/// and finite, or beyond `max_depth` metres, are left out.
pub fn points_from_disparity(
    map: &DisparityMap,
    calib: &Calibration,
    left: &Image,
    max_depth: f64,
) -> Vec<ColouredPoint> {
    let mut points = Vec::with_capacity(map.data.len());
    for y in 0..map.height {
        for x in 0..map.width {
            let Some(d) = map.get(x, y) else { continue };
            let z = calib.depth(d as f64);
            if !(z.is_finite() && z > 0.0 && z <= max_depth) {
                continue;
            }
            points.push(ColouredPoint {
                position: calib.point(x as f64, y as f64, d as f64),
                colour: left.rgb[y * left.width + x],
            });
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_point_lies_on_the_axis_at_the_calibrated_depth() {
        let calib = Calibration {
            focal: 500.0,
            cx: 2.0,
            cy: 1.0,
            doffs: 0.0,
            baseline: 0.1,
            width: 4,
            height: 3,
            ndisp: 2,
        };
        let mut map = DisparityMap::new(4, 3);
        map.data[4 + 2] = 25.0; // pixel (2, 1): z = 0.1 * 500 / 25 = 2 m
        map.data[0] = 50.0; // pixel (0, 0): z = 1 m, x = -2 / 500 m, y = -1 / 500 m
        let image = Image::from_rgb8(4, 3, vec![[7, 8, 9]; 12]);
        let points = points_from_disparity(&map, &calib, &image, 100.0);
        assert_eq!(points.len(), 2);
        assert_eq!(points[0].position, [-0.004, -0.002, 1.0]);
        assert_eq!(points[1].position, [0.0, 0.0, 2.0]);
        assert_eq!(points[1].colour, [7, 8, 9]);
        let pose = Pose {
            rotation: [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
            translation: [1.0, 2.0, 3.0],
        };
        // looking along building +x, camera right is building -y, camera down is building -z
        assert_eq!(pose.apply([0.5, 0.25, 2.0]), [3.0, 1.5, 2.75]);
    }
}
