//! Reconstruction quality against a reference plan: wall completeness, correctness and accuracy
//! within a 10 cm buffer (the ISPRS indoor-modelling benchmark's measures), the distances at
//! the building's four corners (the paper's Table 1) and doors found, missed and false.
//! Levels are matched by floor elevation (within 1 m).

use crate::segment::distance_to_segment;
use floorplan::{FeatureKind, FloorPlan, Point2};
use serde::Serialize;

/// Buffer around a wall within which the other plan's wall counts as the same, metres.
pub const BUFFER: f64 = 0.1;
/// Sample spacing along walls, metres.
const STEP: f64 = 0.05;
/// A found door matches a reference door when their centres are this close, metres.
const DOOR_MATCH: f64 = 0.5;

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct LevelQuality {
    pub reference_level: i32,
    pub level: Option<i32>,
    /// Share of reference wall length within the buffer of a reconstructed wall.
    pub completeness: f64,
    /// The same, leaving out glass walls (which a scan cannot see).
    pub completeness_without_glass: f64,
    /// Share of reconstructed wall length within the buffer of a reference wall.
    pub correctness: f64,
    /// Median distance of the reconstructed wall samples inside the buffer, metres.
    pub accuracy_median: f64,
    /// Mean distance of the same samples, metres.
    pub accuracy_mean: f64,
    /// Distances at the corners A (bottom left), B (bottom right), C (top right), D (top left);
    /// NaN where the scan did not see the corner (the summary gives the largest seen).
    pub corners: [f64; 4],
    pub doors_reference: usize,
    pub doors_found: usize,
    pub doors_missed: usize,
    pub doors_false: usize,
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Quality {
    pub levels: Vec<LevelQuality>,
}

impl Quality {
    /// Reference-length-weighted means over the matched levels, and door totals.
    pub fn summary(&self) -> LevelQuality {
        let matched: Vec<&LevelQuality> = self.levels.iter().filter(|l| l.level.is_some()).collect();
        let n = matched.len().max(1) as f64;
        let mean = |f: fn(&LevelQuality) -> f64| matched.iter().map(|l| f(l)).sum::<f64>() / n;
        let max_corner = |k: usize| {
            matched
                .iter()
                .map(|l| l.corners[k])
                .filter(|d| !d.is_nan())
                .fold(0.0, f64::max)
        };
        LevelQuality {
            reference_level: i32::MIN,
            level: None,
            completeness: mean(|l| l.completeness),
            completeness_without_glass: mean(|l| l.completeness_without_glass),
            correctness: mean(|l| l.correctness),
            accuracy_median: mean(|l| l.accuracy_median),
            accuracy_mean: mean(|l| l.accuracy_mean),
            corners: [max_corner(0), max_corner(1), max_corner(2), max_corner(3)],
            doors_reference: self.levels.iter().map(|l| l.doors_reference).sum(),
            doors_found: self.levels.iter().map(|l| l.doors_found).sum(),
            doors_missed: self.levels.iter().map(|l| l.doors_missed).sum(),
            doors_false: self.levels.iter().map(|l| l.doors_false).sum(),
        }
    }
}

struct LevelFeatures {
    walls: Vec<([Point2; 2], bool)>,
    doors: Vec<Point2>,
    outline: Option<Vec<Point2>>,
    /// Whether each corner A-D was in view of the scan.
    corner_seen: [bool; 4],
}

impl LevelFeatures {
    /// Keeps the wall pieces (cut every 5 cm), doors and corners that `seen` accepts.
    fn seen_only(mut self, level: i32, seen: &dyn Fn(i32, Point2) -> bool) -> Self {
        let mut walls = Vec::new();
        for (s, glass) in &self.walls {
            let len = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
            let n = (len / STEP).ceil().max(1.0) as usize;
            let at = |k: usize| {
                [
                    s[0][0] + k as f64 / n as f64 * (s[1][0] - s[0][0]),
                    s[0][1] + k as f64 / n as f64 * (s[1][1] - s[0][1]),
                ]
            };
            walls.extend(
                (0..n)
                    .filter(|&k| seen(level, at(k)) && seen(level, at(k + 1)))
                    .map(|k| ([at(k), at(k + 1)], *glass)),
            );
        }
        self.walls = walls;
        self.doors.retain(|d| seen(level, *d));
        self.corner_seen = self.corners().map(|c| seen(level, c));
        self
    }

    /// A (bottom left), B (bottom right), C (top right), D (top left) of the outline's (or the
    /// walls') bounding box.
    fn corners(&self) -> [Point2; 4] {
        let pts: Vec<Point2> = match &self.outline {
            Some(o) => o.clone(),
            None => self.walls.iter().flat_map(|(s, _)| *s).collect(),
        };
        let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p[0]), a.1.max(p[0]))
        });
        let (y0, y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p[1]), a.1.max(p[1]))
        });
        [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    }
}

fn features(plan: &FloorPlan, level: i32) -> LevelFeatures {
    let mut out = LevelFeatures {
        walls: Vec::new(),
        doors: Vec::new(),
        outline: None,
        corner_seen: [true; 4],
    };
    for f in plan.features.iter().filter(|f| f.level == level) {
        match &f.kind {
            FeatureKind::Wall { line, material } => {
                let glass = material.as_deref() == Some("glass");
                out.walls.extend(line.windows(2).map(|w| ([w[0], w[1]], glass)));
            }
            FeatureKind::Door { line } if line.len() >= 2 => {
                let (a, b) = (line[0], line[line.len() - 1]);
                out.doors.push([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]);
            }
            FeatureKind::Outline { polygon } => out.outline = Some(polygon.clone()),
            _ => {}
        }
    }
    out
}

/// Points every 5 cm along the walls, each with its wall's glass flag.
fn samples(walls: &[([Point2; 2], bool)]) -> Vec<(Point2, bool)> {
    let mut out = Vec::new();
    for (s, glass) in walls {
        let len = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
        let n = (len / STEP).ceil().max(1.0) as usize;
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            out.push((
                [s[0][0] + t * (s[1][0] - s[0][0]), s[0][1] + t * (s[1][1] - s[0][1])],
                *glass,
            ));
        }
    }
    out
}

fn nearest(p: Point2, walls: &[([Point2; 2], bool)]) -> f64 {
    walls
        .iter()
        .map(|(s, _)| distance_to_segment(p, s))
        .fold(f64::INFINITY, f64::min)
}

fn share(hits: usize, total: usize) -> f64 {
    if total == 0 { 0.0 } else { hits as f64 / total as f64 }
}

/// Compares every level of the reference with the reconstructed level nearest in elevation.
pub fn evaluate(reconstructed: &FloorPlan, reference: &FloorPlan) -> Quality {
    evaluate_seen(reconstructed, reference, &|_, _| true)
}

/// As [`evaluate`], counting only the reference walls, doors and corners that the scan could
/// see: `seen(level, point)` (rooms that were not scanned cannot be reconstructed).
pub fn evaluate_seen(reconstructed: &FloorPlan, reference: &FloorPlan, seen: &dyn Fn(i32, Point2) -> bool) -> Quality {
    let mut levels = Vec::new();
    for rl in &reference.levels {
        let matched = reconstructed
            .levels
            .iter()
            .filter(|l| (l.elevation - rl.elevation).abs() < 1.0)
            .min_by(|a, b| {
                (a.elevation - rl.elevation)
                    .abs()
                    .total_cmp(&(b.elevation - rl.elevation).abs())
            });
        let reff = features(reference, rl.level).seen_only(rl.level, seen);
        let mut q = LevelQuality {
            reference_level: rl.level,
            doors_reference: reff.doors.len(),
            ..LevelQuality::default()
        };
        if let Some(ml) = matched {
            q.level = Some(ml.level);
            compare(&mut q, &features(reconstructed, ml.level), &reff);
        } else {
            q.doors_missed = reff.doors.len();
            q.corners = [f64::INFINITY; 4];
        }
        levels.push(q);
    }
    Quality { levels }
}

fn compare(q: &mut LevelQuality, rec: &LevelFeatures, reff: &LevelFeatures) {
    // Completeness: reference samples near a reconstructed wall.
    let ref_samples = samples(&reff.walls);
    let near: Vec<(bool, bool)> = ref_samples
        .iter()
        .map(|(p, glass)| (nearest(*p, &rec.walls) <= BUFFER, *glass))
        .collect();
    q.completeness = share(near.iter().filter(|n| n.0).count(), near.len());
    let solid: Vec<&(bool, bool)> = near.iter().filter(|n| !n.1).collect();
    q.completeness_without_glass = share(solid.iter().filter(|n| n.0).count(), solid.len());
    // Correctness and accuracy: reconstructed samples near a reference wall, and how near.
    let mut d: Vec<f64> = samples(&rec.walls)
        .iter()
        .map(|(p, _)| nearest(*p, &reff.walls))
        .collect();
    let total = d.len();
    d.retain(|&x| x <= BUFFER);
    q.correctness = share(d.len(), total);
    d.sort_by(f64::total_cmp);
    q.accuracy_median = d.get(d.len() / 2).copied().unwrap_or(f64::NAN);
    q.accuracy_mean = if d.is_empty() {
        f64::NAN
    } else {
        d.iter().sum::<f64>() / d.len() as f64
    };
    q.corners = corner_distances(rec, reff);
    // Doors: greedy matching of centres, nearest pairs first.
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, r) in reff.doors.iter().enumerate() {
        for (j, f) in rec.doors.iter().enumerate() {
            let dd = (r[0] - f[0]).hypot(r[1] - f[1]);
            if dd <= DOOR_MATCH {
                pairs.push((dd, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut used_r, mut used_f) = (vec![false; reff.doors.len()], vec![false; rec.doors.len()]);
    for (_, i, j) in pairs {
        if !used_r[i] && !used_f[j] {
            used_r[i] = true;
            used_f[j] = true;
        }
    }
    q.doors_found = used_r.iter().filter(|u| **u).count();
    q.doors_missed = reff.doors.len() - q.doors_found;
    q.doors_false = rec.doors.len() - q.doors_found;
}

/// Table 1: each corner of the reference building (its outline's bounding box, or its walls')
/// against the nearest end of a reconstructed wall; NaN for a corner the scan did not see.
fn corner_distances(rec: &LevelFeatures, reff: &LevelFeatures) -> [f64; 4] {
    if reff.outline.is_none() && reff.walls.is_empty() {
        return [f64::NAN; 4];
    }
    let ends: Vec<Point2> = rec.walls.iter().flat_map(|(s, _)| *s).collect();
    let corners = reff.corners();
    std::array::from_fn(|k| {
        let c = corners[k];
        if !reff.corner_seen[k] {
            return f64::NAN;
        }
        ends.iter()
            .map(|e| (e[0] - c[0]).hypot(e[1] - c[1]))
            .fold(f64::INFINITY, f64::min)
    })
}
