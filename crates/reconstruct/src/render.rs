//! One picture per level: the cloud slice (cells shaded by point count, wall cells darker),
//! the walls found (red), the doors (green; operator doors blue) and the stairs found (purple
//! outline, bottom edge purple, top edge orange), with a scale bar.

use crate::plan::LevelResult;
use picture::{Bounds, Canvas, Color, PictureError};

pub fn level_png(level: &LevelResult, width_px: u32) -> Result<Vec<u8>, PictureError> {
    let g = &level.grid;
    let max = g.to_plan([g.nx as f64 * g.cell, g.ny as f64 * g.cell]);
    let bounds = Bounds::new(g.origin[0] - 0.5, g.origin[1] - 0.5, max[0] + 0.5, max[1] + 0.5);
    let height_px = ((width_px as f64) * bounds.height() / bounds.width()).clamp(200.0, 4000.0) as u32;
    let mut c = Canvas::new(width_px, height_px + 40, bounds)?;
    c.fill(Color::WHITE);
    // The cloud slice: a grey square per occupied cell, darker with more points.
    let peak = g.cells.iter().map(|c| c.m.n).fold(1.0, f64::max).ln_1p();
    for j in 0..g.ny {
        for i in 0..g.nx {
            let cell = g.at(i, j);
            if cell.m.n == 0.0 {
                continue;
            }
            let shade = if level.wall_cells[j * g.nx + i] {
                90
            } else {
                (230.0 - 100.0 * cell.m.n.ln_1p() / peak) as u8
            };
            let [x0, y0] = g.to_plan([i as f64 * g.cell, j as f64 * g.cell]);
            let ring = [
                [x0, y0],
                [x0 + g.cell, y0],
                [x0 + g.cell, y0 + g.cell],
                [x0, y0 + g.cell],
                [x0, y0],
            ];
            c.polygon(&ring, Color::rgb(shade, shade, shade));
        }
    }
    for w in &level.walls {
        c.polyline(w, Color::rgb(220, 30, 30), 3.0);
    }
    for st in &level.stairs {
        c.polyline(&st.polygon, Color::rgb(150, 60, 200), 2.0);
        c.polyline(&st.bottom_edge, Color::rgb(150, 60, 200), 5.0);
        c.polyline(&st.top_edge, Color::rgb(230, 140, 20), 5.0);
    }
    for (d, operator) in &level.doors {
        let color = if *operator {
            Color::rgb(30, 80, 230)
        } else {
            Color::rgb(20, 170, 40)
        };
        c.polyline(d, color, 5.0);
    }
    let title = format!(
        "Level {}: floor {:.2} m, ceiling {:.2} m, {} walls, {} doors, {} stairs up",
        level.level,
        level.span.floor,
        level.span.ceiling,
        level.walls.len(),
        level.doors.len(),
        level.stairs.len()
    );
    c.title(&title);
    c.scale_bar();
    c.png()
}
