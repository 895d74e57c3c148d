//! Pictures of a run: the path seen from above, and an error-over-time plot.

use crate::navigator::PathPoint;
use picture::{Bounds, Canvas, Color, LinePlot, PictureError, Series};

/// The horizontal path (blue, red dots at footfalls) with an optional reference path (grey).
pub fn path_png(
    title: &str,
    path: &[PathPoint],
    footfalls: &[[f64; 2]],
    reference: Option<&[[f64; 2]]>,
) -> Result<Vec<u8>, PictureError> {
    let xy: Vec<[f64; 2]> = path.iter().map(|p| [p.position[0], p.position[1]]).collect();
    let all = xy.iter().chain(reference.unwrap_or(&[]));
    let mut canvas = Canvas::new(900, 700, Bounds::around(all, 0.5))?;
    canvas.fill(Color::WHITE);
    if let Some(reference) = reference {
        canvas.polyline(reference, Color::GREY, 2.0);
    }
    canvas.polyline(&xy, Color::BLUE, 1.5);
    for f in footfalls {
        canvas.dot(*f, 2.5, Color::RED);
    }
    if let Some(start) = xy.first() {
        canvas.dot(*start, 5.0, Color::GREEN);
    }
    canvas.title(title);
    canvas.scale_bar();
    canvas.png()
}

/// Horizontal error (m) against time (s), one series per entry.
pub fn error_plot_png(title: &str, series: &[(&str, Vec<[f64; 2]>)]) -> Result<Vec<u8>, PictureError> {
    let colors = [Color::BLUE, Color::RED, Color::GREEN, Color::ORANGE];
    let plot = LinePlot {
        title: title.to_string(),
        x_label: "time [s]".into(),
        y_label: "horizontal error [m]".into(),
        series: series
            .iter()
            .zip(colors.iter().cycle())
            .map(|((name, points), color)| Series {
                name: name.to_string(),
                points: points.clone(),
                color: *color,
            })
            .collect(),
    };
    plot.render(900, 450)?.png()
}
