//! One FootSLAM run, message by message, into a recording.
//!
//! Per fused message (timelines `seq` and `t`): the NavShoe input (aligned at the start pose as the
//! filter anchors it), the real-time estimate and its 95 % disc, and the scalars (effective sample
//! size, heading-offset spread, 95 % radius). Every `every`-th fused message: the particle cloud,
//! one batch of points coloured by weight. Every `map_every`-th: the best particle's learned
//! counts per level. Rejected messages become text-log events. At the end: the paths as strips.

use std::collections::BTreeSet;

use ::rerun::{LineStrips3D, Points3D, RecordingStream, Scalars, TextLog};
use footslam::{Estimate, FilterConfig, FootSlam, InputError, NavShoeMessage, ParticleView, PriorMap, StartPose};

use super::levels::Levels;
use super::{hexagons, palette, paths};

/// How often the heavy entities are logged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecorderOptions {
    /// The particle cloud every this many fused messages (1: every message).
    pub every: u64,
    /// The learned hexagons every this many fused messages.
    pub map_every: u64,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            every: 1,
            map_every: 120,
        }
    }
}

/// Segments of the 95 % disc's outline.
const DISC_SEGMENTS: usize = 48;

/// Records one filter run. Call [`FilterRecorder::message`] after every `update`, then
/// [`FilterRecorder::finish`].
pub struct FilterRecorder {
    rec: RecordingStream,
    options: RecorderOptions,
    start: StartPose,
    levels: Levels,
    /// The first fused message: where the NavShoe frame is anchored at the start pose.
    anchor: Option<NavShoeMessage>,
    fused: u64,
    learned_levels: BTreeSet<i32>,
    realtime: Vec<[f32; 3]>,
    navshoe: Vec<[f32; 3]>,
}

impl FilterRecorder {
    pub fn new(rec: RecordingStream, start: &StartPose, config: &FilterConfig, options: RecorderOptions) -> Self {
        FilterRecorder {
            rec,
            options,
            start: start.clone(),
            levels: Levels::new(start, config),
            anchor: None,
            fused: 0,
            learned_levels: BTreeSet::new(),
            realtime: Vec::new(),
            navshoe: Vec::new(),
        }
    }

    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    pub fn levels(&self) -> &Levels {
        &self.levels
    }

    /// The prior's counters per level, static.
    pub fn log_prior(&self, prior: &PriorMap, slam: &FootSlam) -> anyhow::Result<()> {
        let grid = prior.grid.unwrap_or(slam.grid());
        for (level, hexagons) in hexagons::by_level(prior, &grid, &self.levels) {
            self.rec.log_static(paths::prior(level), &hexagons.points(&grid))?;
        }
        Ok(())
    }

    /// Logs what `slam` did with `m`; `result` is what its `update` returned.
    pub fn message(
        &mut self,
        slam: &FootSlam,
        m: &NavShoeMessage,
        result: &Result<Estimate, InputError>,
    ) -> anyhow::Result<()> {
        self.rec.set_time_sequence(paths::SEQ, m.seq as i64);
        self.rec
            .set_duration_secs(paths::T, if m.t.is_finite() { m.t } else { 0.0 });
        let e = match result {
            Ok(e) => e,
            Err(error) => {
                let level = match error {
                    InputError::Duplicate { .. } => "DEBUG",
                    _ => "WARN",
                };
                let text = format!("seq {}: not fused: {error}", m.seq);
                self.rec.log(paths::EVENTS, &TextLog::new(text).with_level(level))?;
                return Ok(());
            }
        };
        let anchor = self.anchor.get_or_insert_with(|| m.clone());
        let input = aligned(&self.start, anchor, m);
        self.navshoe.push(input);
        self.rec.log(
            paths::NAVSHOE,
            &Points3D::new([input])
                .with_colors([palette::NAVSHOE])
                .with_radii([0.15f32]),
        )?;
        let centre = [e.x as f32, e.y as f32, e.z as f32];
        self.realtime.push(centre);
        self.rec.log(
            paths::ESTIMATE,
            &Points3D::new([centre])
                .with_colors([palette::ESTIMATE])
                .with_radii([0.2f32]),
        )?;
        self.rec.log(
            paths::DISC95,
            &LineStrips3D::new([disc(centre, e.radius95 as f32)]).with_colors([palette::DISC]),
        )?;
        self.rec.log(paths::RADIUS95, &Scalars::single(e.radius95))?;
        self.rec
            .log(paths::ESS, &Scalars::single(slam.effective_sample_size()))?;

        let particles = slam.particles();
        self.rec
            .log(paths::OFFSET_SPREAD, &Scalars::single(offset_spread_deg(&particles)))?;
        if self.fused.is_multiple_of(self.options.every) {
            self.rec.log(paths::PARTICLES, &cloud(&particles))?;
        }
        if self.fused.is_multiple_of(self.options.map_every) {
            self.log_learned(slam)?;
        }
        self.fused += 1;
        Ok(())
    }

    /// The best particle's counts per level; a level it no longer has is emptied.
    fn log_learned(&mut self, slam: &FootSlam) -> anyhow::Result<()> {
        let grid = slam.grid();
        let learned = hexagons::by_level(&slam.learned_map(), &grid, &self.levels);
        for gone in self.learned_levels.iter().filter(|l| !learned.contains_key(l)) {
            self.rec
                .log(paths::learned(*gone), &Points3D::new(Vec::<[f32; 3]>::new()))?;
        }
        self.learned_levels = learned.keys().copied().collect();
        for (level, hexagons) in learned {
            self.rec.log(paths::learned(level), &hexagons.points(&grid))?;
        }
        Ok(())
    }

    /// Logs the real-time, NavShoe and non-real-time paths at the last message's time and writes
    /// everything out. Returns the stream (still open, for a caller that adds more).
    pub fn finish(self, slam: &FootSlam) -> anyhow::Result<RecordingStream> {
        let strip = |points: &[[f32; 3]], colour| LineStrips3D::new([points.to_vec()]).with_colors([colour]);
        self.rec
            .log(paths::REALTIME_PATH, &strip(&self.realtime, palette::ESTIMATE))?;
        self.rec
            .log(paths::NAVSHOE_PATH, &strip(&self.navshoe, palette::NAVSHOE))?;
        let path: Vec<[f32; 3]> = slam
            .path()
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        self.rec.log(paths::PATH, &strip(&path, palette::PATH))?;
        self.rec.flush_blocking()?;
        Ok(self.rec)
    }
}

/// The particle cloud: one batch of positions and one of colours (relative weight).
fn cloud(particles: &[ParticleView]) -> Points3D {
    let most = particles.iter().map(|p| p.weight).fold(0.0f64, f64::max);
    let scale = if most > 0.0 { 1.0 / most } else { 0.0 };
    Points3D::new(particles.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]))
        .with_colors(particles.iter().map(|p| palette::ramp(p.weight * scale)))
        .with_radii([0.04f32])
}

/// Circle of radius `r` around `c` in its horizontal plane, closed.
pub fn disc(c: [f32; 3], r: f32) -> Vec<[f32; 3]> {
    (0..=DISC_SEGMENTS)
        .map(|i| {
            let a = i as f32 / DISC_SEGMENTS as f32 * std::f32::consts::TAU;
            [c[0] + r * a.cos(), c[1] + r * a.sin(), c[2]]
        })
        .collect()
}

/// Weighted circular standard deviation of the particles' heading offsets, degrees.
pub fn offset_spread_deg(particles: &[ParticleView]) -> f64 {
    let (s, c, w) = particles.iter().fold((0.0, 0.0, 0.0), |(s, c, w), p| {
        (
            s + p.weight * p.heading_offset.sin(),
            c + p.weight * p.heading_offset.cos(),
            w + p.weight,
        )
    });
    if w <= 0.0 {
        return 0.0;
    }
    let r = (s * s + c * c).sqrt() / w;
    (-2.0 * r.clamp(f64::MIN_POSITIVE, 1.0).ln()).sqrt().to_degrees()
}

/// A NavShoe position in the building frame, the way the filter anchors the unit's frame: the
/// first fused message sits at the start pose, its heading at the start heading.
pub fn aligned(start: &StartPose, anchor: &NavShoeMessage, m: &NavShoeMessage) -> [f32; 3] {
    let rotation = start.heading - anchor.heading;
    let (s, c) = rotation.sin_cos();
    let (dx, dy) = (m.x - anchor.x, m.y - anchor.y);
    [
        (start.x + c * dx - s * dy) as f32,
        (start.y + s * dx + c * dy) as f32,
        (start.z + m.z - anchor.z) as f32,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(offset: f64, weight: f64) -> ParticleView {
        ParticleView {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            heading: 0.0,
            heading_offset: offset,
            scale: 0.0,
            weight,
        }
    }

    #[test]
    fn spread_is_zero_for_one_offset_and_grows_with_the_spread() {
        assert!(offset_spread_deg(&[view(0.3, 0.5), view(0.3, 0.5)]) < 1e-3);
        // Two offsets +-5 degrees: a circular deviation of just about 5 degrees.
        let d = 5f64.to_radians();
        let spread = offset_spread_deg(&[view(-d, 0.5), view(d, 0.5)]);
        assert!((spread - 5.0).abs() < 0.01, "{spread}");
        // Wrapping at pi does not blow it up.
        let spread = offset_spread_deg(&[
            view(std::f64::consts::PI - d, 0.5),
            view(-std::f64::consts::PI + d, 0.5),
        ]);
        assert!((spread - 5.0).abs() < 0.01, "{spread}");
    }

    #[test]
    fn navshoe_input_is_anchored_at_the_start_pose() {
        let start = StartPose {
            x: 10.0,
            y: 5.0,
            z: 3.0,
            heading: std::f64::consts::FRAC_PI_2,
            level: 1,
            sigma_xy: 0.0,
            sigma_heading: 0.0,
        };
        let msg = |x: f64, y: f64| NavShoeMessage {
            seq: 0,
            t: 0.0,
            x,
            y,
            z: 0.0,
            heading: 0.0,
            stairs: Default::default(),
        };
        let anchor = msg(1.0, 1.0);
        assert_eq!(aligned(&start, &anchor, &anchor), [10.0, 5.0, 3.0]);
        // One metre along the unit's x axis is one metre north when the start faces north.
        let p = aligned(&start, &anchor, &msg(2.0, 1.0));
        assert!((p[0] - 10.0).abs() < 1e-6 && (p[1] - 6.0).abs() < 1e-6, "{p:?}");
    }

    #[test]
    fn disc_is_closed_at_the_radius() {
        let d = disc([1.0, 2.0, 3.0], 2.0);
        assert_eq!(d.len(), DISC_SEGMENTS + 1);
        assert_eq!(d[0], [3.0, 2.0, 3.0]);
        assert!((d[DISC_SEGMENTS][0] - 3.0).abs() < 1e-5);
    }
}
