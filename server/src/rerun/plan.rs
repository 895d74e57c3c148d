//! The floor plan as static geometry: per level, walls (glass in blue), doors, stairs outlines and
//! the named GTPs, at the level's floor height.

use std::collections::BTreeMap;

use ::rerun::{LineStrips3D, Points3D, RecordingStream};
use floorplan::{FeatureKind, FloorPlan, Point2};

use super::{palette, paths};

/// Line strips of one kind on one level.
#[derive(Default)]
struct Strips {
    lines: Vec<Vec<[f32; 3]>>,
    colours: Vec<[u8; 4]>,
}

impl Strips {
    fn push(&mut self, line: &[Point2], z: f64, colour: [u8; 4]) {
        self.lines
            .push(line.iter().map(|p| [p[0] as f32, p[1] as f32, z as f32]).collect());
        self.colours.push(colour);
    }
}

/// What was logged, per level: (walls, doors, stairs, gtps).
pub type PlanCounts = BTreeMap<i32, [usize; 4]>;

/// Logs the plan's walls, doors, stairs and GTPs as static entities `plan/level_N/...`.
pub fn log(rec: &RecordingStream, plan: &FloorPlan) -> anyhow::Result<PlanCounts> {
    let mut per_level: BTreeMap<i32, [Strips; 3]> = BTreeMap::new();
    let mut gtps: BTreeMap<i32, (Vec<[f32; 3]>, Vec<String>)> = BTreeMap::new();
    for f in &plan.features {
        let z = plan.elevation(f.level).unwrap_or(0.0);
        let [walls, doors, stairs] = per_level.entry(f.level).or_default();
        match &f.kind {
            FeatureKind::Wall { line, material } => {
                let glass = material.as_deref() == Some("glass");
                walls.push(line, z, if glass { palette::GLASS } else { palette::WALL });
            }
            FeatureKind::Door { line } => doors.push(line, z, palette::DOOR),
            FeatureKind::Stairs { polygon, .. } => stairs.push(polygon, z, palette::STAIRS),
            FeatureKind::Gtp { name, point } => {
                let (points, labels) = gtps.entry(f.level).or_default();
                points.push([point[0] as f32, point[1] as f32, z as f32]);
                labels.push(name.clone());
            }
            FeatureKind::Room { .. } | FeatureKind::Outline { .. } | FeatureKind::NotAllowed { .. } => {}
        }
    }
    let mut counts = PlanCounts::new();
    for (level, kinds) in per_level {
        let count = counts.entry(level).or_default();
        for (i, (strips, what)) in kinds.into_iter().zip(["walls", "doors", "stairs"]).enumerate() {
            if strips.lines.is_empty() {
                continue;
            }
            count[i] = strips.lines.len();
            rec.log_static(
                paths::plan(level, what),
                &LineStrips3D::new(strips.lines).with_colors(strips.colours),
            )?;
        }
    }
    for (level, (points, labels)) in gtps {
        counts.entry(level).or_default()[3] = points.len();
        rec.log_static(
            paths::plan(level, "gtps"),
            &Points3D::new(points)
                .with_labels(labels)
                .with_colors([palette::GTP])
                .with_radii([0.2f32]),
        )?;
    }
    Ok(counts)
}
