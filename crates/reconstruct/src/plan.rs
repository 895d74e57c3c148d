//! Per level, from the grid to walls and doors, and the levels together into a
//! [`floorplan::FloorPlan`] (walls interrupted at doors, a door line bridging each gap: the
//! convention of the Lantern GeoJSON plans).

use crate::doors::{self, Door};
use crate::grid::LevelGrid;
use crate::levels::LevelSpan;
use crate::operator::OperatorInput;
use crate::segment::Segment;
use crate::{Config, contour, lintels, rooms, stairs, walls};
use floorplan::{Feature, FeatureKind, FloorPlan, Level, Point2};

/// What was found on one level, kept for the picture and the report.
pub struct LevelResult {
    pub level: i32,
    pub span: LevelSpan,
    pub grid: LevelGrid,
    pub wall_cells: Vec<bool>,
    pub walls: Vec<[Point2; 2]>,
    /// Door lines, and whether the operator gave them.
    pub doors: Vec<([Point2; 2], bool)>,
    /// Staircases found rising from this level to the next.
    pub stairs: Vec<stairs::FoundStairs>,
}

pub struct Reconstruction {
    pub plan: FloorPlan,
    pub levels: Vec<LevelResult>,
    pub warnings: Vec<String>,
    pub points: u64,
}

/// Walls and doors of one level, grid-relative.
fn level_walls(
    grid: &LevelGrid,
    cfg: &Config,
    operator_doors: &[(Point2, f64)],
    warnings: &mut Vec<String>,
    level: i32,
) -> (Vec<bool>, Vec<Segment>, Vec<Door>) {
    let wall = walls::wall_cells(grid, cfg);
    let lines = walls::cell_lines(grid, &wall, cfg);
    let groups = walls::grow_regions(grid, &lines, cfg);
    let fragments = walls::fragments(grid, &groups, cfg);
    let mut segs = contour::merge_collinear(fragments, cfg);
    let mut found = doors::detect(&mut segs, grid, cfg);
    // Openings with a wall piece on one side only (glass, a corner) or wider than a door leaf,
    // marked by their lintel; before the bridging below, which would close them.
    let under_lintels = lintels::detect(&mut segs, &found, grid, &wall, cfg);
    found.extend(under_lintels);
    // Gaps wider than a door where the wall shows above a cupboard are closed before the
    // corners, door-wide ones only after the second door search (a door beside a T-junction).
    segs = contour::bridge_occluded(segs, grid, cfg, cfg.door_width.1 + 0.05);
    for &(p, width) in operator_doors {
        let rel = [p[0] - grid.origin[0], p[1] - grid.origin[1]];
        if !doors::add_operator_door(&mut segs, &mut found, rel, width) {
            warnings.push(format!(
                "operator door at ({:.2}, {:.2}) on level {level}: no wall within 0.6 m",
                p[0], p[1]
            ));
        }
    }
    contour::intersect_ends(&mut segs, cfg.corner_snap);
    // A door beside a T-junction shows its true width only once the wall reaches the junction.
    found.extend(doors::detect(&mut segs, grid, cfg));
    lintels::close_stubs(&mut segs, &found, cfg.corner_snap + 0.3, cfg);
    segs = contour::bridge_occluded(segs, grid, cfg, 0.0);
    (wall, segs, found)
}

pub fn build(
    grids: Vec<LevelGrid>,
    cfg: &Config,
    operator: &OperatorInput,
    mut warnings: Vec<String>,
    points: u64,
) -> Reconstruction {
    let mut plan = FloorPlan {
        name: "Reconstructed from a point cloud".into(),
        ..FloorPlan::default()
    };
    let mut results = Vec::new();
    let floors: Vec<f64> = grids.iter().map(|g| g.span.floor).collect();
    for (k, grid) in grids.into_iter().enumerate() {
        let level = cfg.first_level + k as i32;
        let op_doors: Vec<(Point2, f64)> = operator
            .doors
            .iter()
            .filter(|d| d.level == level)
            .map(|d| (d.point, d.width))
            .collect();
        let (wall_cells, segs, found) = level_walls(&grid, cfg, &op_doors, &mut warnings, level);
        let to_plan = |p: [f64; 2]| grid.to_plan(p);
        let walls: Vec<[Point2; 2]> = segs
            .iter()
            .filter(|s| s.length() > 0.05)
            .map(|s| [to_plan(s.a()), to_plan(s.b())])
            .collect();
        let doors: Vec<([Point2; 2], bool)> = found
            .iter()
            .map(|d| ([to_plan(d.a), to_plan(d.b)], d.from_operator))
            .collect();
        // A storey's height is floor to next floor where there is one, floor to ceiling otherwise.
        let height = floors
            .get(k + 1)
            .map_or(grid.span.ceiling - grid.span.floor, |next| next - grid.span.floor);
        plan.levels.push(Level {
            level,
            name: format!("Level {level}"),
            elevation: grid.span.floor,
            height,
        });
        // Stairs up to the next level found in the cloud, unless the operator drew them.
        let found_stairs: Vec<stairs::FoundStairs> = match floors.get(k + 1) {
            Some(next) => stairs::detect(&grid, next - grid.span.floor)
                .into_iter()
                .filter(|s| !operator_has_stairs(operator, level, centroid(&s.polygon)))
                .collect(),
            None => Vec::new(),
        };
        // The prior pipeline needs a walkable area: the convex hull of the walls found (a concave
        // building gets its courtyards inside, where walls still block). First, so that pictures
        // drawing features in order put it under the walls.
        if let Some(polygon) = convex_hull(walls.iter().flatten().copied().collect()) {
            plan.features.push(Feature {
                id: Some(format!("L{level}-outline")),
                level,
                kind: FeatureKind::Outline { polygon },
            });
        }
        for (n, w) in walls.iter().enumerate() {
            let id = Some(format!("L{level}-wall-{n}"));
            plan.features.push(Feature {
                id,
                level,
                kind: FeatureKind::Wall {
                    line: w.to_vec(),
                    material: None,
                },
            });
        }
        for (n, (d, _)) in doors.iter().enumerate() {
            let id = Some(format!("L{level}-door-{n}"));
            plan.features.push(Feature {
                id,
                level,
                kind: FeatureKind::Door { line: d.to_vec() },
            });
        }
        let door_lines: Vec<[Point2; 2]> = doors.iter().map(|d| d.0).collect();
        let size = [grid.nx as f64 * grid.cell, grid.ny as f64 * grid.cell];
        for (n, polygon) in rooms::rectangular_rooms(&walls, &door_lines, grid.origin, size, grid.cell)
            .into_iter()
            .enumerate()
        {
            plan.features.push(Feature {
                id: Some(format!("L{level}-room-{n}")),
                level,
                kind: FeatureKind::Room {
                    polygon,
                    name: None,
                    closed: false,
                },
            });
        }
        results.push(LevelResult {
            level,
            span: grid.span,
            grid,
            wall_cells,
            walls,
            doors,
            stairs: found_stairs,
        });
    }
    // Stairs stacked in one stairwell share its footprint, so that each edge leads onto its level's
    // floor rather than into the footprint of the stairs below (the scan finds each slightly apart).
    stairs::align_stacked(&mut results.iter_mut().map(|r| &mut r.stairs).collect::<Vec<_>>());
    for r in &results {
        for (n, st) in r.stairs.iter().enumerate() {
            plan.features.push(Feature {
                id: Some(format!("L{}-stairs-{n}", r.level)),
                level: r.level,
                kind: FeatureKind::Stairs {
                    polygon: st.polygon.clone(),
                    from_level: r.level,
                    to_level: r.level + 1,
                    bottom_edge: st.bottom_edge,
                    top_edge: st.top_edge,
                },
            });
        }
    }
    let levels: Vec<i32> = plan.levels.iter().map(|l| l.level).collect();
    plan.features
        .extend(stairs::operator_stairs(operator, &levels, &mut warnings));
    for d in operator.doors.iter().filter(|d| !levels.contains(&d.level)) {
        warnings.push(format!(
            "operator door at ({:.2}, {:.2}): level {} was not found in the cloud",
            d.point[0], d.point[1], d.level
        ));
    }
    Reconstruction {
        plan,
        levels: results,
        warnings,
        points,
    }
}

/// Did the operator give stairs from `level` within 2 m of `p`?
fn operator_has_stairs(operator: &OperatorInput, level: i32, p: Point2) -> bool {
    operator.stairs.iter().any(|s| {
        let c = centroid(&s.polygon);
        s.from_level == level && (c[0] - p[0]).hypot(c[1] - p[1]) < 2.0
    })
}

/// The mean of a ring's distinct points.
fn centroid(ring: &[Point2]) -> Point2 {
    let pts = if ring.len() > 1 && ring.first() == ring.last() {
        &ring[..ring.len() - 1]
    } else {
        ring
    };
    let n = pts.len().max(1) as f64;
    let s = pts.iter().fold([0.0; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
    [s[0] / n, s[1] / n]
}

/// The convex hull of the points as a closed counter-clockwise ring (Andrew's monotone chain);
/// None when the points span no area.
fn convex_hull(mut pts: Vec<Point2>) -> Option<Vec<Point2>> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    let cross = |o: Point2, a: Point2, b: Point2| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let chain = |ordered: &mut dyn Iterator<Item = Point2>| {
        let mut h: Vec<Point2> = Vec::new();
        for p in ordered {
            while h.len() >= 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
        h
    };
    let mut hull = chain(&mut pts.iter().copied());
    hull.extend(chain(&mut pts.iter().rev().copied()));
    if hull.len() < 3 {
        return None;
    }
    hull.push(hull[0]);
    Some(hull)
}

#[cfg(test)]
mod tests {
    use super::convex_hull;

    #[test]
    fn hull_of_a_square_with_inner_points_is_the_square() {
        let pts = vec![
            [0.0, 0.0],
            [2.0, 0.0],
            [1.0, 1.0],
            [2.0, 2.0],
            [0.0, 2.0],
            [1.0, 0.0],
            [0.5, 1.5],
        ];
        let hull = convex_hull(pts).unwrap();
        assert_eq!(hull, vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 0.0]]);
        assert_eq!(
            convex_hull(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
            None,
            "collinear: no area"
        );
        assert_eq!(convex_hull(vec![]), None);
    }
}
