//! A PNG of what a recording holds, for one level, seen from above: the plan's walls, doors and
//! stairs, the true path, the NavShoe input, the non-real-time path, the learned hexagons and the
//! particle cloud and estimate at one message. It is drawn from the recording as read back (not
//! from the filter), so it shows exactly what a Rerun viewer would be given.

use ::picture::{Bounds, Canvas, Color};

use super::read::{EntitySummary, Recording, Row};
use super::{palette, paths};

/// The entities the picture reads values of (pass to [`Recording::read_with`]).
pub fn wanted(entity: &str) -> bool {
    entity.starts_with("plan/")
        || entity.starts_with("filter/learned/")
        || [
            paths::TRUE_PATH,
            paths::PARTICLES,
            paths::ESTIMATE,
            paths::DISC95,
            paths::PATH,
            paths::NAVSHOE_PATH,
        ]
        .contains(&entity)
        || (entity.starts_with("responders/") && (entity.ends_with("/track") || entity.ends_with("/navshoe_path")))
}

/// What to draw: a level, the heights that belong to it, and the message to show (None: the
/// last recorded particle cloud).
pub struct View {
    pub level: i32,
    pub z_range: (f32, f32),
    pub seq: Option<i64>,
    pub title: String,
}

/// A recorded colour (chosen for the viewer's dark background) on the picture's white one.
fn colour(c: [u8; 4]) -> Color {
    match c {
        palette::WALL => Color::rgb(70, 70, 70),
        palette::ESTIMATE | palette::DISC => Color::BLACK,
        [r, g, b, a] => Color::rgba(r, g, b, a),
    }
}

/// The latest row of `e` at or before `seq` (None: the latest row).
fn row_at(e: &EntitySummary, seq: Option<i64>) -> Option<&Row> {
    e.sorted_rows()
        .into_iter()
        .rev()
        .find(|r| seq.is_none_or(|s| r.seq.is_none_or(|t| t <= s)))
}

pub fn render(rec: &Recording, view: &View) -> anyhow::Result<Canvas> {
    let on_level = |p: &[f32; 3]| p[2] >= view.z_range.0 && p[2] < view.z_range.1;
    let xy = |p: &[f32; 3]| [p[0] as f64, p[1] as f64];
    let plan_prefix = format!("plan/level_{}/", view.level);
    // Bounds: everything on this level that is drawn.
    let mut extent: Vec<[f64; 2]> = Vec::new();
    for (name, e) in &rec.entities {
        for r in &e.rows {
            let level_entity = name.starts_with(&plan_prefix);
            extent.extend(
                r.strips
                    .iter()
                    .flatten()
                    .filter(|p| level_entity || on_level(p))
                    .map(xy),
            );
            if name == paths::TRUE_PATH || level_entity {
                extent.extend(r.positions.iter().filter(|p| on_level(p)).map(xy));
            }
        }
    }
    anyhow::ensure!(!extent.is_empty(), "the recording has nothing on level {}", view.level);
    let bounds = Bounds::around(&extent, 3.0);
    let width = 1400u32;
    let height = ((width as f64 * bounds.height() / bounds.width()).round() as u32).clamp(200, 1400);
    let mut canvas = Canvas::new(width, height, bounds)?;
    canvas.fill(Color::WHITE);

    let strips = |canvas: &mut Canvas, e: &EntitySummary, default: Color, width: f32, all: bool| {
        if let Some(r) = row_at(e, view.seq) {
            for (i, s) in r.strips.iter().enumerate() {
                // Split a strip where it leaves the level, so stairs do not draw across floors.
                let c = r.colours.get(i).copied().map_or(default, colour);
                for part in s.split(|p| !(all || on_level(p))) {
                    let pts: Vec<[f64; 2]> = part.iter().map(xy).collect();
                    if pts.len() > 1 {
                        canvas.polyline(&pts, c, width);
                    }
                }
            }
        }
    };
    for (name, e) in rec.entities.iter().filter(|(n, _)| n.starts_with(&plan_prefix)) {
        if !name.ends_with("/gtps") {
            strips(&mut canvas, e, Color::LIGHT_GREY, 2.0, true);
        }
    }
    if let Ok(e) = rec.entity(&paths::learned(view.level))
        && let Some(r) = row_at(e, view.seq)
    {
        for (i, p) in r.positions.iter().enumerate() {
            let c = r.colours.get(i).copied().map_or(Color::GREY, colour);
            canvas.dot(xy(p), 2.5, c.with_alpha(150));
        }
    }
    for (name, c) in [
        (paths::TRUE_PATH, Color::rgb(90, 220, 90)),
        (paths::NAVSHOE_PATH, Color::rgb(250, 140, 30)),
        (paths::PATH, Color::rgb(60, 200, 255)),
    ] {
        if let Ok(e) = rec.entity(name) {
            strips(&mut canvas, e, c, 2.0, false);
        }
    }
    for (name, e) in rec.entities.iter().filter(|(n, _)| n.starts_with("responders/")) {
        let c = if name.ends_with("/track") {
            Color::rgb(60, 200, 255)
        } else {
            Color::rgb(250, 140, 30)
        };
        strips(&mut canvas, e, c, 2.0, false);
    }
    if let Ok(e) = rec.entity(paths::PARTICLES)
        && let Some(r) = row_at(e, view.seq)
    {
        for (i, p) in r.positions.iter().enumerate().filter(|(_, p)| on_level(p)) {
            let c = r.colours.get(i).copied().map_or(Color::BLUE, colour);
            canvas.dot(xy(p), 1.5, c);
        }
    }
    if let Ok(e) = rec.entity(paths::DISC95) {
        strips(&mut canvas, e, Color::BLACK, 2.0, false);
    }
    if let Ok(e) = rec.entity(paths::ESTIMATE)
        && let Some(r) = row_at(e, view.seq)
    {
        for p in r.positions.iter().filter(|p| on_level(p)) {
            canvas.dot(xy(p), 5.0, Color::BLACK);
        }
    }
    if let Ok(e) = rec.entity(&format!("{plan_prefix}gtps"))
        && let Some(r) = row_at(e, None)
    {
        for p in &r.positions {
            canvas.dot(xy(p), 4.0, Color::rgb(255, 80, 80));
        }
    }
    canvas.title(&view.title);
    canvas.scale_bar();
    Ok(canvas)
}
