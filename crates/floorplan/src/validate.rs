//! Floor-plan validation: errors and warnings naming the feature and level.
//!
//! [`validate`] lists every problem it finds; [`check`] turns the errors into one [`InvalidPlan`]
//! and hands back the warnings. The plane geometry the checks need (segment intersection, distance
//! to a segment, point in ring) is public: the prior pipeline rasterises plans with the same rules.

use std::fmt;

mod geometry;

pub use geometry::{distance_to_polyline, distance_to_segment, point_in_ring, segment_intersection};

use geometry::{cross, dist, norm, sub};

use crate::{Feature, FeatureKind, FloorPlan, Point2};

/// How bad an issue is: errors stop a prior build, warnings are reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

/// One problem, naming the feature (its id, or `#index` with its kind) and the level.
#[derive(Clone, Debug, PartialEq)]
pub struct Issue {
    pub severity: Severity,
    pub feature: Option<String>,
    pub level: Option<i32>,
    pub message: String,
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        write!(f, "{s}")?;
        if let Some(name) = &self.feature {
            write!(f, ": {name}")?;
        }
        if let Some(level) = self.level {
            write!(f, " on level {level}")?;
        }
        write!(f, ": {}", self.message)
    }
}

/// All the errors of a plan that cannot be built into a prior.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid floor plan: {}", .0.iter().map(|i| i.to_string()).collect::<Vec<_>>().join("; "))]
pub struct InvalidPlan(pub Vec<Issue>);

/// Distance within which a door's jamb counts as touching a wall, metres.
pub const DOOR_WALL_TOLERANCE: f64 = 0.3;

/// Validate the plan; Ok carries the warnings.
pub fn check(plan: &FloorPlan) -> Result<Vec<Issue>, InvalidPlan> {
    let (errors, warnings): (Vec<_>, Vec<_>) = validate(plan).into_iter().partition(|i| i.severity == Severity::Error);
    if errors.is_empty() {
        Ok(warnings)
    } else {
        Err(InvalidPlan(errors))
    }
}

/// Every issue of the plan, in the order found.
pub fn validate(plan: &FloorPlan) -> Vec<Issue> {
    let mut issues = Vec::new();
    check_levels(plan, &mut issues);
    for (i, f) in plan.features.iter().enumerate() {
        check_feature(plan, i, f, &mut issues);
    }
    check_doors_on_walls(plan, &mut issues);
    check_level_areas(plan, &mut issues);
    check_walkable(plan, &mut issues);
    issues
}

/// The name of feature `i` in messages: its id, else its index and kind.
pub fn feature_name(i: usize, f: &Feature) -> String {
    match &f.id {
        Some(id) => format!("{} '{id}'", kind_name(&f.kind)),
        None => format!("{} #{i}", kind_name(&f.kind)),
    }
}

fn kind_name(kind: &FeatureKind) -> &'static str {
    match kind {
        FeatureKind::Wall { .. } => "wall",
        FeatureKind::Door { .. } => "door",
        FeatureKind::Stairs { .. } => "stairs",
        FeatureKind::Room { .. } => "room",
        FeatureKind::Outline { .. } => "outline",
        FeatureKind::NotAllowed { .. } => "not_allowed area",
        FeatureKind::Gtp { .. } => "ground-truth point",
    }
}

fn error(feature: Option<String>, level: Option<i32>, message: String) -> Issue {
    Issue {
        severity: Severity::Error,
        feature,
        level,
        message,
    }
}

fn warning(feature: Option<String>, level: Option<i32>, message: String) -> Issue {
    Issue {
        severity: Severity::Warning,
        feature,
        level,
        message,
    }
}

/// Levels need a finite elevation and a positive height, and distinct numbers.
fn check_levels(plan: &FloorPlan, issues: &mut Vec<Issue>) {
    if plan.levels.is_empty() {
        issues.push(error(None, None, "the plan has no levels".into()));
    }
    for (i, l) in plan.levels.iter().enumerate() {
        let name = Some(format!("level '{}'", l.name));
        if !l.elevation.is_finite() {
            issues.push(error(name.clone(), Some(l.level), "the level has no elevation".into()));
        }
        if !(l.height.is_finite() && l.height > 0.0) {
            issues.push(error(
                name.clone(),
                Some(l.level),
                format!("height {} m is not positive", l.height),
            ));
        }
        if plan.levels[..i].iter().any(|o| o.level == l.level) {
            issues.push(error(name, Some(l.level), "the level number is used twice".into()));
        }
    }
    check_level_stack(plan, issues);
}

/// Two levels overlap when one's floor-to-ceiling space reaches more than this into the next one's,
/// metres (rounding in a plan's elevations).
pub const LEVEL_OVERLAP_TOLERANCE: f64 = 0.01;

/// Levels stacked by elevation must rise with their numbers and not overlap. A gap between one
/// level's height and the next floor (a slab, a plenum) is allowed: a height belongs to the level
/// whose floor is nearest (docs/formats.md, "Floor plan").
fn check_level_stack(plan: &FloorPlan, issues: &mut Vec<Issue>) {
    let mut levels: Vec<&crate::Level> = plan
        .levels
        .iter()
        .filter(|l| l.elevation.is_finite() && l.height.is_finite() && l.height > 0.0)
        .collect();
    levels.sort_by(|a, b| a.elevation.total_cmp(&b.elevation).then(a.level.cmp(&b.level)));
    for pair in levels.windows(2) {
        let (lower, upper) = (pair[0], pair[1]);
        if lower.level == upper.level {
            continue; // reported above as a number used twice
        }
        let top = lower.elevation + lower.height;
        if top > upper.elevation + LEVEL_OVERLAP_TOLERANCE {
            issues.push(error(
                Some(format!("level '{}'", lower.name)),
                Some(lower.level),
                format!(
                    "level {} ({:.2} m to {:.2} m) overlaps level {} '{}' (floor at {:.2} m)",
                    lower.level, lower.elevation, top, upper.level, upper.name, upper.elevation
                ),
            ));
        }
        if upper.level < lower.level {
            issues.push(error(
                Some(format!("level '{}'", upper.name)),
                Some(upper.level),
                format!(
                    "level {} (floor at {:.2} m) is above level {} (floor at {:.2} m): level numbers must rise with elevation",
                    upper.level, upper.elevation, lower.level, lower.elevation
                ),
            ));
        }
    }
}

fn level_known(plan: &FloorPlan, level: i32) -> bool {
    plan.levels.iter().any(|l| l.level == level)
}

/// Per feature: known level, finite coordinates, enough points, closed simple polygons.
fn check_feature(plan: &FloorPlan, i: usize, f: &Feature, issues: &mut Vec<Issue>) {
    let name = Some(feature_name(i, f));
    let lvl = Some(f.level);
    if !level_known(plan, f.level) {
        issues.push(error(name.clone(), lvl, format!("unknown level {}", f.level)));
    }
    if points(&f.kind).iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        issues.push(error(name.clone(), lvl, "a coordinate is not a finite number".into()));
        return;
    }
    match &f.kind {
        FeatureKind::Wall { line, .. } if line.len() < 2 => {
            issues.push(error(name, lvl, "a wall needs at least 2 points".into()));
        }
        FeatureKind::Door { line } if line.len() < 2 || dist(line[0], line[line.len() - 1]) < 1e-3 => {
            issues.push(error(name, lvl, "a door needs two distinct jambs".into()));
        }
        FeatureKind::Stairs {
            polygon,
            from_level,
            to_level,
            bottom_edge,
            top_edge,
        } => {
            check_ring(polygon, &name, lvl, issues);
            for (which, l) in [("from_level", from_level), ("to_level", to_level)] {
                if !level_known(plan, *l) {
                    issues.push(error(
                        name.clone(),
                        lvl,
                        format!("stairs {which} {l} is not a level of the plan"),
                    ));
                }
            }
            if from_level == to_level {
                issues.push(error(
                    name.clone(),
                    lvl,
                    format!("stairs lead from level {from_level} to itself"),
                ));
            }
            for (which, e) in [("bottom_edge", bottom_edge), ("top_edge", top_edge)] {
                if dist(e[0], e[1]) < 1e-3 {
                    issues.push(error(name.clone(), lvl, format!("stairs {which} has zero length")));
                }
            }
        }
        FeatureKind::Room { polygon, .. } | FeatureKind::Outline { polygon } | FeatureKind::NotAllowed { polygon } => {
            check_ring(polygon, &name, lvl, issues)
        }
        _ => {}
    }
}

fn points(kind: &FeatureKind) -> Vec<Point2> {
    match kind {
        FeatureKind::Wall { line, .. } | FeatureKind::Door { line } => line.clone(),
        FeatureKind::Stairs {
            polygon,
            bottom_edge,
            top_edge,
            ..
        } => polygon.iter().chain(bottom_edge).chain(top_edge).copied().collect(),
        FeatureKind::Room { polygon, .. } | FeatureKind::Outline { polygon } | FeatureKind::NotAllowed { polygon } => {
            polygon.clone()
        }
        FeatureKind::Gtp { point, .. } => vec![*point],
    }
}

/// A polygon is a closed ring of at least 3 distinct points whose edges do not cross.
fn check_ring(ring: &[Point2], name: &Option<String>, lvl: Option<i32>, issues: &mut Vec<Issue>) {
    if ring.len() < 4 {
        issues.push(error(
            name.clone(),
            lvl,
            format!("a polygon needs at least 4 points (closed ring), has {}", ring.len()),
        ));
        return;
    }
    if dist(ring[0], ring[ring.len() - 1]) > 1e-9 {
        issues.push(error(
            name.clone(),
            lvl,
            "the polygon is not closed (first point differs from last)".into(),
        ));
        return;
    }
    if let Some((a, b)) = self_intersection(ring) {
        issues.push(error(
            name.clone(),
            lvl,
            format!("the polygon intersects itself (edges {a} and {b})"),
        ));
    }
}

/// The first pair of non-adjacent edges of a closed ring that cross, if any.
pub fn self_intersection(ring: &[Point2]) -> Option<(usize, usize)> {
    let n = ring.len() - 1;
    for a in 0..n {
        for b in a + 2..n {
            if a == 0 && b == n - 1 {
                continue; // first and last edge share the closing point
            }
            if segment_intersection(ring[a], ring[a + 1], ring[b], ring[b + 1]).is_some() {
                return Some((a, b));
            }
        }
    }
    None
}

/// Each door's two jambs must touch a wall; a wall cutting across a door blocks it (warning).
fn check_doors_on_walls(plan: &FloorPlan, issues: &mut Vec<Issue>) {
    for (i, f) in plan.features.iter().enumerate() {
        let FeatureKind::Door { line } = &f.kind else { continue };
        if line.len() < 2 {
            continue;
        }
        let walls: Vec<&Vec<Point2>> = plan
            .features
            .iter()
            .filter(|w| w.level == f.level)
            .filter_map(|w| match &w.kind {
                FeatureKind::Wall { line, .. } => Some(line),
                _ => None,
            })
            .collect();
        let (a, b) = (line[0], line[line.len() - 1]);
        let near = |p: Point2| walls.iter().any(|w| distance_to_polyline(p, w) <= DOOR_WALL_TOLERANCE);
        if !(near(a) && near(b)) {
            issues.push(error(
                Some(feature_name(i, f)),
                Some(f.level),
                "the door is on no wall: a jamb is farther than 0.3 m from every wall".into(),
            ));
        }
        for (j, w) in plan.features.iter().enumerate().filter(|(_, w)| w.level == f.level) {
            let FeatureKind::Wall { line: wl, .. } = &w.kind else {
                continue;
            };
            if wl.windows(2).any(|s| crosses_door(s[0], s[1], a, b)) {
                issues.push(warning(
                    Some(feature_name(i, f)),
                    Some(f.level),
                    format!("{} crosses the door: the opening is blocked", feature_name(j, w)),
                ));
            }
        }
    }
}

/// A wall segment crosses a door when it cuts the door line well inside its jambs at an angle
/// (a wall running along the door line, drawn through the opening, is normal).
fn crosses_door(w0: Point2, w1: Point2, a: Point2, b: Point2) -> bool {
    let Some(p) = segment_intersection(w0, w1, a, b) else {
        return false;
    };
    let (dw, dd) = (sub(w1, w0), sub(b, a));
    let sin = (cross(dw, dd) / (norm(dw) * norm(dd))).abs();
    sin > 0.35 && dist(p, a) > 0.1 && dist(p, b) > 0.1
}

/// A level with no outline, open room or stairs gets no prior: worth a warning.
fn check_level_areas(plan: &FloorPlan, issues: &mut Vec<Issue>) {
    for l in &plan.levels {
        let stairs_here = plan.features.iter().any(|f| matches!(&f.kind, FeatureKind::Stairs { from_level, to_level, .. } if *from_level == l.level || *to_level == l.level));
        let area_here = plan.features.iter().any(|f| f.level == l.level && is_area(&f.kind));
        if !area_here && !stairs_here {
            issues.push(warning(
                Some(format!("level '{}'", l.name)),
                Some(l.level),
                "the level has no outline, room or stairs: it gets no prior".into(),
            ));
        }
    }
}

fn is_area(kind: &FeatureKind) -> bool {
    matches!(
        kind,
        FeatureKind::Outline { .. } | FeatureKind::Room { closed: false, .. }
    )
}

/// The plan needs some walkable area, and coordinates in metres (a building a few hundredths of
/// a unit wide whose coordinates fit latitude and longitude is in degrees).
fn check_walkable(plan: &FloorPlan, issues: &mut Vec<Issue>) {
    if !plan.features.iter().any(|f| is_area(&f.kind)) {
        issues.push(error(
            None,
            None,
            "the plan has no walkable area: no outline and no open room on any level".into(),
        ));
    }
    let all: Vec<Point2> = plan
        .features
        .iter()
        .flat_map(|f| points(&f.kind))
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    if all.len() < 3 {
        return;
    }
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in &all {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let lonlat = lo[0] >= -180.0 && hi[0] <= 180.0 && lo[1] >= -90.0 && hi[1] <= 90.0;
    if extent > 0.0 && extent < 0.5 && lonlat {
        let f = plan
            .features
            .iter()
            .enumerate()
            .find(|(_, f)| !points(&f.kind).is_empty());
        issues.push(error(
            f.map(|(i, f)| feature_name(i, f)),
            f.map(|(_, f)| f.level),
            format!("coordinates look like degrees (the whole plan spans {extent:.5} units, near {:.4}, {:.4}); the format declares metres in a local frame", lo[0], lo[1]),
        ));
    }
}
