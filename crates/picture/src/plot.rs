//! Line plots with axes and ticks: errors over time, drift over distance.

use crate::{Bounds, Canvas, Color, PictureError, round_down_to_1_2_5, text};

/// One named line of a plot.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<[f64; 2]>,
    pub color: Color,
}

/// A plot of one or more series against shared axes.
#[derive(Clone, Debug, Default)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

/// Pixels left of and below the plot area, for tick labels.
const AXIS_PX: f64 = 56.0;

impl LinePlot {
    /// Draws the plot. The y axis starts at 0 when every value is positive (errors, distances).
    pub fn render(&self, width: u32, height: u32) -> Result<Canvas, PictureError> {
        let all: Vec<[f64; 2]> = self.series.iter().flat_map(|s| s.points.iter().copied()).collect();
        let mut data = Bounds::around(all.iter(), 0.0);
        if data.ymin > 0.0 {
            data.ymin = 0.0;
        }
        if data.width() <= 0.0 {
            data.xmax = data.xmin + 1.0;
        }
        if data.height() <= 0.0 {
            data.ymax = data.ymin + 1.0;
        }
        data.ymax += 0.05 * data.height();
        // The canvas keeps aspect, so plot in a unit square stretched by hand instead.
        let (w, h) = (width as f64, height as f64);
        let area = Bounds::new(0.0, 0.0, w, h);
        let mut canvas = Canvas::new(width, height, area)?;
        let (left, right, top, bottom) = (AXIS_PX, w - 16.0, 30.0, h - AXIS_PX + 12.0);
        let map = |p: [f64; 2]| -> [f64; 2] {
            let fx = (p[0] - data.xmin) / data.width();
            let fy = (p[1] - data.ymin) / data.height();
            // Canvas y is up, so the pixel row `bottom` is world y = h - bottom.
            [left + fx * (right - left), (h - bottom) + fy * (bottom - top)]
        };
        self.draw_axes(&mut canvas, data, &map, (left, right, top, bottom));
        for s in &self.series {
            let pts: Vec<[f64; 2]> = s.points.iter().map(|p| map(*p)).collect();
            canvas.polyline(&pts, s.color, 1.5);
        }
        self.draw_legend(&mut canvas, right);
        canvas.text_px(6, 6, &self.title, Color::BLACK, 1);
        Ok(canvas)
    }

    fn draw_axes(
        &self,
        canvas: &mut Canvas,
        data: Bounds,
        map: &dyn Fn([f64; 2]) -> [f64; 2],
        frame: (f64, f64, f64, f64),
    ) {
        let (left, right, top, bottom) = frame;
        let h = canvas.height() as f64;
        let x_axis = [[left, h - bottom], [right, h - bottom]];
        let y_axis = [[left, h - bottom], [left, h - top]];
        canvas.polyline(&x_axis, Color::BLACK, 1.0);
        canvas.polyline(&y_axis, Color::BLACK, 1.0);
        for (value, at) in ticks(data.xmin, data.xmax) {
            let p = map([at, data.ymin]);
            canvas.polyline(&[p, [p[0], p[1] - 4.0]], Color::BLACK, 1.0);
            let (px, py) = canvas.to_px(p);
            canvas.text_px(
                px as i32 - text::width(&value, 1) / 2,
                py as i32 + 6,
                &value,
                Color::BLACK,
                1,
            );
        }
        for (value, at) in ticks(data.ymin, data.ymax) {
            let p = map([data.xmin, at]);
            canvas.polyline(&[[left, p[1]], [right, p[1]]], Color::LIGHT_GREY, 1.0);
            let (px, py) = canvas.to_px(p);
            canvas.text_px(
                px as i32 - text::width(&value, 1) - 6,
                py as i32 - 4,
                &value,
                Color::BLACK,
                1,
            );
        }
        let (w, hh) = (canvas.width() as i32, canvas.height() as i32);
        canvas.text_px(
            w / 2 - text::width(&self.x_label, 1) / 2,
            hh - 14,
            &self.x_label,
            Color::BLACK,
            1,
        );
        canvas.text_px(6, 18, &self.y_label, Color::BLACK, 1);
    }

    fn draw_legend(&self, canvas: &mut Canvas, right: f64) {
        for (i, s) in self.series.iter().enumerate() {
            let x = right as i32 - text::width(&s.name, 1) - 24;
            let y = 34 + i as i32 * 12;
            canvas.text_px(x + 16, y, &s.name, Color::BLACK, 1);
            let h = canvas.height() as f64;
            let yy = h - (y as f64 + 4.0);
            canvas.polyline(&[[x as f64, yy], [x as f64 + 12.0, yy]], s.color, 2.0);
        }
    }
}

/// Tick values (label, position) at a 1-2-5 step, about five per axis.
fn ticks(min: f64, max: f64) -> Vec<(String, f64)> {
    let step = round_down_to_1_2_5((max - min) / 5.0);
    let first = (min / step).ceil() * step;
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    (0..)
        .map(|k| first + k as f64 * step)
        .take_while(|v| *v <= max + 1e-9 * step)
        .take(20)
        .map(|v| (format!("{v:.decimals$}"), v))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_fall_on_round_values_inside_the_range() {
        let t = ticks(0.0, 10.0);
        let values: Vec<f64> = t.iter().map(|(_, v)| *v).collect();
        assert_eq!(values, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(t[1].0, "2");
        assert_eq!(ticks(0.0, 0.5)[1].0, "0.1");
    }

    #[test]
    fn a_plot_draws_its_series_colour() {
        let plot = LinePlot {
            title: "error".into(),
            x_label: "t (s)".into(),
            y_label: "m".into(),
            series: vec![Series {
                name: "a".into(),
                points: vec![[0.0, 0.0], [10.0, 10.0]],
                color: Color::RED,
            }],
        };
        let c = plot.render(400, 300).unwrap();
        let red = (0..400)
            .flat_map(|x| (0..300).map(move |y| (x, y)))
            .filter(|&(x, y)| c.pixel(x, y) == Some(Color::RED))
            .count();
        assert!(red > 100, "only {red} red pixels");
    }
}
