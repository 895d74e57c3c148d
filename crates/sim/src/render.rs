//! Pictures of the simulation: each level's plan with the true walks on it, and the drifted
//! NavShoe paths of a walk against its truth (like the paper's Figure 10). PNG bytes, no files.

use crate::walks::{StartPose, TrueWalk};
use floorplan::{FeatureKind, FloorPlan, Point2};
use footslam::NavShoeMessage;
use picture::{Bounds, Canvas, Color, PictureError, colormap};

const PX_PER_M: f64 = 14.0;

/// The plan of one level with the parts of the walks that are on it.
pub fn level_png(plan: &FloorPlan, level: i32, walks: &[&TrueWalk]) -> Result<Vec<u8>, PictureError> {
    // Frame the outline, the GTPs and every walk sample of this level.
    let mut pts: Vec<Point2> = Vec::new();
    for f in plan.features_on(level) {
        match &f.kind {
            FeatureKind::Outline { polygon } => pts.extend(polygon),
            FeatureKind::Gtp { point, .. } => pts.push(*point),
            _ => {}
        }
    }
    let on_level = |w: &TrueWalk| {
        w.samples
            .iter()
            .filter(|s| s.level == level)
            .map(|s| [s.x, s.y])
            .collect::<Vec<_>>()
    };
    for w in walks {
        pts.extend(on_level(w));
    }
    let bounds = Bounds::around(pts.iter(), 3.0);
    let mut c = canvas(bounds)?;
    draw_plan(&mut c, plan, level);
    for (i, w) in walks.iter().enumerate() {
        for run in runs_on_level(w, level) {
            c.polyline(&run, colormap::categorical(i).with_alpha(200), 1.5);
        }
    }
    let name = plan.level(level).map_or(String::new(), |l| l.name.clone());
    let walk_names: Vec<&str> = walks.iter().map(|w| w.name.as_str()).collect();
    c.title(&format!(
        "{} - level {level} ({name}) - walks: {}",
        plan.name,
        walk_names.join(", ")
    ));
    c.scale_bar();
    c.png()
}

fn canvas(bounds: Bounds) -> Result<Canvas, PictureError> {
    let w = (bounds.width() * PX_PER_M).clamp(200.0, 2400.0) as u32;
    let h = (bounds.height() * PX_PER_M).clamp(200.0, 2400.0) as u32 + 20;
    let mut c = Canvas::new(w, h, bounds)?;
    c.fill(Color::WHITE);
    Ok(c)
}

/// Areas first (outline, rooms, stairs), then walls and doors over them, then GTPs.
fn draw_plan(c: &mut Canvas, plan: &FloorPlan, level: i32) {
    for f in plan.features_on(level) {
        match &f.kind {
            FeatureKind::Outline { polygon } => c.polygon(polygon, Color::rgb(245, 245, 240)),
            FeatureKind::Room {
                polygon, closed: true, ..
            } => c.polygon(polygon, Color::LIGHT_GREY),
            FeatureKind::NotAllowed { polygon } => c.polygon(polygon, Color::RED.with_alpha(70)),
            FeatureKind::Stairs { polygon, .. } => c.polygon(polygon, Color::ORANGE.with_alpha(90)),
            _ => {}
        }
    }
    for f in plan.features_on(level) {
        match &f.kind {
            FeatureKind::Wall { line, material } => {
                let glass = material.as_deref() == Some("glass");
                c.polyline(line, if glass { Color::rgb(80, 170, 230) } else { Color::BLACK }, 2.0);
            }
            FeatureKind::Door { line } => c.polyline(line, Color::GREEN, 2.0),
            _ => {}
        }
    }
    for f in plan.features_on(level) {
        if let FeatureKind::Gtp { name, point } = &f.kind {
            c.dot(*point, 3.0, Color::RED);
            c.label(*point, name, Color::RED);
        }
    }
}

/// The stretches of a walk on one level, as separate polylines.
fn runs_on_level(w: &TrueWalk, level: i32) -> Vec<Vec<Point2>> {
    let mut runs: Vec<Vec<Point2>> = Vec::new();
    let mut current = Vec::new();
    for s in &w.samples {
        if s.level == level {
            current.push([s.x, s.y]);
        } else if !current.is_empty() {
            runs.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        runs.push(current);
    }
    runs
}

/// A message's position in the building frame, through the known start pose.
pub fn to_building(start: &StartPose, m: &NavShoeMessage) -> Point2 {
    start.to_building(m.x, m.y)
}

/// The true path of a walk (all levels, black) and each sensor's drifted path in colour.
pub fn drift_png(
    plan: &FloorPlan,
    walk: &TrueWalk,
    sensors: &[(String, Vec<NavShoeMessage>)],
) -> Result<Vec<u8>, PictureError> {
    let truth: Vec<Point2> = walk.samples.iter().map(|s| [s.x, s.y]).collect();
    let paths: Vec<Vec<Point2>> = sensors
        .iter()
        .map(|(_, m)| m.iter().map(|m| to_building(&walk.start, m)).collect())
        .collect();
    let bounds = Bounds::around(truth.iter().chain(paths.iter().flatten()), 5.0);
    let mut c = canvas(bounds)?;
    draw_plan(&mut c, plan, 0);
    c.polyline(&truth, Color::BLACK, 2.0);
    for (i, path) in paths.iter().enumerate() {
        let color = colormap::categorical(i);
        c.polyline(path, color, 1.2);
        let (x, y) = (10, 24 + 12 * i as i32);
        c.text_px(x, y, &sensors[i].0, color, 1);
    }
    c.title(&format!(
        "{} walk: true path (black) and NavShoe output aligned at the start",
        walk.name
    ));
    c.scale_bar();
    c.png()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::building::office;
    use crate::sensor::SensorModel;
    use crate::walks::short_walk;

    #[test]
    fn pictures_are_pngs_with_the_walk_drawn() {
        let plan = office();
        let walk = short_walk(&plan).unwrap();
        let png = level_png(&plan, 2, &[&walk]).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        assert!(png.len() > 5_000);
        let runs = runs_on_level(&walk, 2);
        assert!(!runs.is_empty() && runs.iter().map(Vec::len).sum::<usize>() > 1000);
        let msgs = SensorModel::mtw(1).messages(&walk);
        assert_eq!(
            walk.start.to_building(msgs[0].x, msgs[0].y),
            [walk.start.x, walk.start.y]
        );
        let png = drift_png(&plan, &walk, &[("mtw 1".into(), msgs)]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
