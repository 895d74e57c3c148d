//! Pictures of a prior (PNG bytes; the caller writes them): per level the hexagon counters coloured
//! as in the paper's Figure 8 (black low, yellow medium, white high; each hexagon split into its six
//! side triangles; blue where a counter repels), the gas of one waypoint per level (Figure 5, log
//! scale, jet) and that waypoint's angular PDF as a polar plot (Figure 6).

use floorplan::{FeatureKind, FloorPlan, Point2};
use footslam::{HexGrid, PriorMap, PrismId};
use picture::{Bounds, Canvas, Color, PictureError, colormap};

use crate::inspect::WaypointView;

/// Width of the map pictures, pixels.
const WIDTH: u32 = 1600;

/// Figure 8's colours: black (0) -> yellow (0.5) -> white (1).
fn counter_colour(v: f64) -> Color {
    let v = v.clamp(0.0, 1.0);
    let (r, g, b) = if v < 0.5 {
        (2.0 * v, 2.0 * v * 0.85, 0.0)
    } else {
        (1.0, 0.85 + 0.3 * (v - 0.5), 2.0 * (v - 0.5))
    };
    Color::rgb((r * 255.0) as u8, (g.min(1.0) * 255.0) as u8, (b * 255.0) as u8)
}

/// A canvas framing level `level` of the plan.
fn level_canvas(plan: &FloorPlan, level: i32) -> Result<Canvas, PictureError> {
    let pts: Vec<Point2> = plan
        .features
        .iter()
        .filter(|f| f.level == level)
        .flat_map(|f| outline_points(&f.kind))
        .collect();
    let b = Bounds::around(pts.iter(), 1.0);
    let height = ((f64::from(WIDTH) * b.height() / b.width().max(1e-9)) as u32 + 60).clamp(200, 2400);
    let mut c = Canvas::new(WIDTH, height, b)?;
    c.fill(Color::WHITE);
    Ok(c)
}

fn outline_points(kind: &FeatureKind) -> Vec<Point2> {
    match kind {
        FeatureKind::Wall { line, .. } | FeatureKind::Door { line } => line.clone(),
        FeatureKind::Outline { polygon } | FeatureKind::Room { polygon, .. } | FeatureKind::Stairs { polygon, .. } => {
            polygon.clone()
        }
        _ => Vec::new(),
    }
}

/// Walls in blue, doors in orange, stairs outlines in green, over the picture.
fn draw_plan(c: &mut Canvas, plan: &FloorPlan, level: i32) {
    for f in plan.features.iter().filter(|f| f.level == level) {
        match &f.kind {
            FeatureKind::Wall { line, .. } => c.polyline(line, Color::BLUE, 1.5),
            FeatureKind::Door { line } => c.polyline(line, Color::ORANGE, 2.5),
            FeatureKind::Stairs { polygon, .. } => c.polyline(polygon, Color::GREEN, 1.5),
            _ => {}
        }
    }
}

/// The layers of level `index` of the plan: from its floor up to the next level's floor.
fn level_layers(plan: &FloorPlan, grid: &HexGrid, index: usize) -> std::ops::Range<i32> {
    let l = &plan.levels[index];
    let bottom = grid.layer_of(l.elevation);
    let next = plan
        .levels
        .iter()
        .map(|o| o.elevation)
        .filter(|&e| e > l.elevation)
        .fold(l.elevation + l.height, f64::min);
    bottom..grid.layer_of(next).max(bottom + 1)
}

/// Figure 8 for one level: each hexagon's six side counters (its lowest prism in the level's
/// layers), and for stairs prisms a green dot sized by the top and bottom counters.
pub fn counters_png(plan: &FloorPlan, map: &PriorMap, level_index: usize) -> Result<Vec<u8>, PictureError> {
    let grid = map.grid.unwrap_or(HexGrid::new(0.5, 0.5, -0.25));
    let level = plan.levels[level_index].level;
    let layers = level_layers(plan, &grid, level_index);
    let mut c = level_canvas(plan, level)?;
    let mut lowest: std::collections::BTreeMap<(i32, i32), (i32, [f32; 8])> = Default::default();
    for (id, counters) in map.counters.iter().filter(|(id, _)| layers.contains(&id.layer)) {
        let e = lowest.entry((id.q, id.r)).or_insert((id.layer, *counters));
        if id.layer < e.0 {
            *e = (id.layer, *counters);
        }
    }
    // Normalise by a side's share of a prism whose sides split evenly, doubled: 1/3 of the total.
    let full = map
        .counters
        .values()
        .map(|v| v.iter().map(|x| x.abs()).sum::<f32>())
        .fold(0.0f32, f32::max)
        .max(1e-6) as f64
        / 3.0;
    for (&(q, r), (layer, v)) in &lowest {
        let id = PrismId { q, r, layer: *layer };
        let centre = grid.centre_xy(id);
        let corner = |i: i32| {
            let a = (30.0 + 60.0 * f64::from(i)).to_radians();
            [centre[0] + grid.radius * a.cos(), centre[1] + grid.radius * a.sin()]
        };
        for (k, &side) in (0i32..).zip(&v[..6]) {
            // Side k lies between the corners at k * 60 - 30 and k * 60 + 30 degrees.
            let colour = if side < 0.0 {
                Color::rgb(60, 60, 230)
            } else {
                counter_colour(f64::from(side) / full)
            };
            c.polygon(&[centre, corner(k - 1), corner(k), centre], colour);
        }
        if v[6] + v[7] > 0.0 {
            c.circle(
                centre,
                grid.radius * 0.3 * (f64::from(v[6] + v[7]) / (3.0 * full)).sqrt().min(1.0),
                Color::GREEN,
            );
        }
    }
    draw_plan(&mut c, plan, level);
    c.title(&format!(
        "Prior counters, level {level} (layers {}..{}): black low, yellow medium, white high",
        layers.start,
        layers.end - 1
    ));
    c.scale_bar();
    c.png()
}

/// Figure 5 for one level: the gas of the waypoint on that level's cells (and the stairs starting
/// there), log scale over three decades below the contour.
pub fn gas_png(plan: &FloorPlan, view: &WaypointView, level: i32) -> Result<Vec<u8>, PictureError> {
    let mut c = level_canvas(plan, level)?;
    let top = view.gas.iter().map(|g| g.3).fold(0.0, f64::max).max(1e-30);
    let low = view.threshold * 1e-3;
    let h = view.cell / 2.0;
    for &(p, _, _, conc) in view.gas.iter().filter(|g| g.1 == level && g.3 > low) {
        let v = (conc / low).ln() / (top / low).ln();
        c.polygon(
            &[
                [p[0] - h, p[1] - h],
                [p[0] + h, p[1] - h],
                [p[0] + h, p[1] + h],
                [p[0] - h, p[1] + h],
            ],
            colormap::jet(v),
        );
    }
    draw_plan(&mut c, plan, level);
    if view.level == level {
        c.dot(view.center, 5.0, Color::rgb(120, 0, 0));
    }
    c.title(&format!(
        "Gas from the waypoint at ({:.1}, {:.1}) on level {}, seen on level {level} (log scale)",
        view.center[0], view.center[1], view.level
    ));
    c.scale_bar();
    c.png()
}

/// Figure 6: the angular PDF as a polar curve (normalised to its peak), with the six side weights.
pub fn pdf_png(view: &WaypointView, exponent: f64) -> Result<Vec<u8>, PictureError> {
    let mut c = Canvas::new(700, 700, Bounds::new(-1.3, -1.3, 1.3, 1.3))?;
    c.fill(Color::WHITE);
    let n = view.distances.len();
    let pdf: Vec<f64> = view.distances.iter().map(|d| d.powf(exponent)).collect();
    let peak = pdf.iter().copied().fold(0.0, f64::max).max(1e-12);
    for ring in [0.25, 0.5, 0.75, 1.0] {
        let pts: Vec<Point2> = (0..=72)
            .map(|k| f64::from(k) * 5f64.to_radians())
            .map(|a| [ring * a.cos(), ring * a.sin()])
            .collect();
        c.polyline(&pts, Color::LIGHT_GREY, 1.0);
    }
    for k in 0..6 {
        let a = (60.0 * k as f64 + 30.0).to_radians();
        c.polyline(&[[0.0, 0.0], [1.1 * a.cos(), 1.1 * a.sin()]], Color::LIGHT_GREY, 1.0);
        let m = (60.0 * k as f64).to_radians();
        c.label(
            [1.15 * m.cos() - 0.1, 1.15 * m.sin()],
            &format!("{k}: {:.2}", view.sides[k]),
            Color::BLACK,
        );
    }
    let mut curve: Vec<Point2> = (0..n)
        .map(|k| {
            let a = (k as f64 + 0.5) * std::f64::consts::TAU / n as f64;
            let r = pdf[k] / peak;
            [r * a.cos(), r * a.sin()]
        })
        .collect();
    curve.push(curve[0]);
    c.polyline(&curve, Color::RED, 2.5);
    c.title(&format!(
        "Angular PDF at ({:.1}, {:.1}), level {}; side weights",
        view.center[0], view.center[1], view.level
    ));
    c.png()
}

/// A default waypoint for the pictures: the prior's floor prism nearest the middle of the lowest
/// level's prisms.
pub fn default_waypoint(plan: &FloorPlan, map: &PriorMap) -> Option<(i32, Point2)> {
    let grid = map.grid?;
    let first = plan
        .levels
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.elevation.total_cmp(&b.1.elevation))?;
    let layer = grid.layer_of(first.1.elevation);
    let floor: Vec<Point2> = map
        .counters
        .iter()
        .filter(|(id, c)| id.layer == layer && c[6] == 0.0 && c[0] >= 0.0)
        .map(|(id, _)| grid.centre_xy(*id))
        .collect();
    let b = Bounds::around(floor.iter(), 0.0);
    let mid = [(b.xmin + b.xmax) / 2.0, (b.ymin + b.ymax) / 2.0];
    let best = floor.into_iter().min_by(|a, b| {
        (a[0] - mid[0])
            .hypot(a[1] - mid[1])
            .total_cmp(&(b[0] - mid[0]).hypot(b[1] - mid[1]))
    })?;
    Some((first.1.level, best))
}
