//! Rendering rectified pairs of scenes with known geometry: a closed box room whose walls, floor and ceiling carry
//! different seeded noise textures, seen by a rectified stereo camera from given poses (ray casting, 2 x 2
//! samples per pixel, seeded Gaussian sensor noise). Every point the matcher returns can be scored by its distance
//! to the nearest surface of the box.

use crate::calib::Calibration;
use crate::cloud::Pose;
use crate::image::Image;
use rayon::prelude::*;

/// The inside of the box [0, size.x] x [0, size.y] x [0, size.z] (metres, z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxRoom {
    pub size: [f64; 3],
    /// Seed of the surface textures.
    pub seed: u64,
}

impl BoxRoom {
    /// Distance (metres) from `p` to the nearest of the six surfaces.
    pub fn distance_to_surface(&self, p: [f64; 3]) -> f64 {
        let inside = (0..3).all(|i| p[i] >= 0.0 && p[i] <= self.size[i]);
        if inside {
            (0..3)
                .map(|i| p[i].min(self.size[i] - p[i]))
                .fold(f64::INFINITY, f64::min)
        } else {
            let outside: f64 = (0..3)
                .map(|i| {
                    let e = (-p[i]).max(p[i] - self.size[i]).max(0.0);
                    e * e
                })
                .sum();
            outside.sqrt()
        }
    }

    /// Grey level (0..1) of the surface at point `p` on the wall of `axis` (0: x = const, ...), `side` 0 or 1.
    fn texture(&self, p: [f64; 3], axis: usize, side: usize) -> f64 {
        let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
        surface_texture(p[a], p[b], self.seed ^ ((axis * 2 + side) as u64) << 8)
    }

    /// Where the ray from `origin` along `dir` leaves the box, and the surface's grey level there.
    fn trace(&self, origin: [f64; 3], dir: [f64; 3]) -> f64 {
        let (mut t_hit, mut axis, mut side) = (f64::INFINITY, 0, 0);
        for i in 0..3 {
            if dir[i].abs() < 1e-12 {
                continue;
            }
            let (bound, s) = if dir[i] > 0.0 { (self.size[i], 1) } else { (0.0, 0) };
            let t = (bound - origin[i]) / dir[i];
            if t < t_hit {
                (t_hit, axis, side) = (t, i, s);
            }
        }
        let p: [f64; 3] = std::array::from_fn(|i| origin[i] + t_hit * dir[i]);
        self.texture(p, axis, side)
    }

    /// The rectified pair seen by a camera with `calib` at `pose` ([`render_pair`]).
    pub fn render_pair(&self, calib: &Calibration, pose: &Pose, noise: f64, noise_seed: u64) -> (Image, Image) {
        render_pair(&|o, d| Some(self.trace(o, d)), calib, pose, noise, noise_seed)
    }
}

/// The rectified pair seen by a camera with `calib` (the right camera `baseline` along the left's x axis) at
/// `pose`, with Gaussian noise of `noise` grey levels (8-bit) from `noise_seed`. `trace(origin, direction)`
/// gives the grey level (0..1) of the first surface a ray meets, `None` (black) when it meets none.
pub fn render_pair(
    trace: &(dyn Fn([f64; 3], [f64; 3]) -> Option<f64> + Sync),
    calib: &Calibration,
    pose: &Pose,
    noise: f64,
    noise_seed: u64,
) -> (Image, Image) {
    let right_origin = pose.apply([calib.baseline, 0.0, 0.0]);
    // Rows in parallel, each with its own noise stream (from the seed, the image and the row), so that the
    // pictures do not depend on the number of threads.
    let render = |origin: [f64; 3], cx: f64, image: u64| -> Image {
        let (w, h) = (calib.width, calib.height);
        let mut rgb = vec![[0u8; 3]; w * h];
        rgb.par_chunks_mut(w.max(1)).enumerate().for_each(|(v, row)| {
            let mut rng = SplitMix(noise_seed ^ (image << 62) ^ (v as u64).wrapping_mul(0xD6E8FEB86659FD93));
            for (u, pixel) in row.iter_mut().enumerate() {
                let mut sum = 0.0;
                for (su, sv) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                    // Pixel (u, v) covers [u - 0.5, u + 0.5): its centre is on the ray through (u, v).
                    let cam = [
                        (u as f64 + su - 0.5 - cx) / calib.focal,
                        (v as f64 + sv - 0.5 - calib.cy) / calib.focal,
                        1.0,
                    ];
                    let r = &pose.rotation;
                    let dir = std::array::from_fn(|i| r[i][0] * cam[0] + r[i][1] * cam[1] + r[i][2] * cam[2]);
                    sum += trace(origin, dir).unwrap_or(0.0);
                }
                let g = (255.0 * sum / 4.0 + noise * rng.gaussian()).round().clamp(0.0, 255.0) as u8;
                *pixel = [g, g, g];
            }
        });
        Image::from_rgb8(w, h, rgb)
    };
    rayon::join(
        || render(pose.translation, calib.cx, 0),
        || render(right_origin, calib.cx + calib.doffs, 1),
    )
}

/// A horizontal camera at `position` looking along the compass direction `yaw` (radians from building +x,
/// counter-clockwise) and `pitch` radians down.
pub fn level_camera(position: [f64; 3], yaw: f64, pitch: f64) -> Pose {
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let forward = [cy * cp, sy * cp, -sp];
    let right = [sy, -cy, 0.0];
    // down = forward x right
    let down = [
        forward[1] * right[2] - forward[2] * right[1],
        forward[2] * right[0] - forward[0] * right[2],
        forward[0] * right[1] - forward[1] * right[0],
    ];
    Pose {
        rotation: std::array::from_fn(|i| [right[i], down[i], forward[i]]),
        translation: position,
    }
}

/// Grey level (0..1) at surface coordinates (a, b) metres: five octaves of value noise, from 17 cm to 1 cm, so
/// that matching windows find texture at any distance of a few metres.
pub(crate) fn surface_texture(a: f64, b: f64, seed: u64) -> f64 {
    let mut value = 0.0;
    let mut amplitude = 0.5;
    let mut frequency = 6.0;
    for octave in 0..5u64 {
        value += amplitude * value_noise(a * frequency, b * frequency, seed ^ (octave << 16));
        amplitude *= 0.55;
        frequency *= 2.1;
    }
    (0.5 + 0.8 * (value - 0.5)).clamp(0.0, 1.0)
}

/// Smooth value noise in [0, 1] on a unit lattice.
fn value_noise(x: f64, y: f64, seed: u64) -> f64 {
    let (xi, yi) = (x.floor(), y.floor());
    let (fx, fy) = (x - xi, y - yi);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let corner = |dx: i64, dy: i64| lattice(xi as i64 + dx, yi as i64 + dy, seed);
    let top = corner(0, 0) + sx * (corner(1, 0) - corner(0, 0));
    let bottom = corner(0, 1) + sx * (corner(1, 1) - corner(0, 1));
    top + sy * (bottom - top)
}

fn lattice(x: i64, y: i64, seed: u64) -> f64 {
    let mut h =
        SplitMix(seed ^ (x as u64).wrapping_mul(0x9E3779B97F4A7C15) ^ (y as u64).wrapping_mul(0xC2B2AE3D27D4EB4F));
    (h.next() >> 11) as f64 / (1u64 << 53) as f64
}

/// SplitMix64: a small seeded generator, enough for textures and sensor noise.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self) -> f64 {
        ((self.next() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Box-Muller.
    fn gaussian(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_axes_and_surface_distance() {
        let pose = level_camera([1.0, 2.0, 1.5], std::f64::consts::FRAC_PI_2, 0.0);
        // looking along +y: forward (camera z) is building +y, right is +x, down is -z
        let p = pose.apply([0.5, 0.25, 2.0]);
        assert!(
            (p[0] - 1.5).abs() < 1e-12 && (p[1] - 4.0).abs() < 1e-12 && (p[2] - 1.25).abs() < 1e-12,
            "{p:?}"
        );
        let room = BoxRoom {
            size: [5.0, 4.0, 2.6],
            seed: 1,
        };
        assert!((room.distance_to_surface([1.0, 3.9, 1.3]) - 0.1).abs() < 1e-12);
        assert!((room.distance_to_surface([1.0, 4.2, 1.3]) - 0.2).abs() < 1e-12);
    }
}
