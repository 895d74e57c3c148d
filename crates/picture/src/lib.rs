//! Small PNG pictures for Lantern's reports: maps drawn in metres (walls, paths, hexagons), line
//! plots of errors over time, and labels.
//!
//! Layout:
//! - [`Canvas`]: a pixmap with a world-to-pixel transform (metres, y up, aspect kept) and the drawing
//!   primitives every report needs;
//! - [`text`]: labels from a built-in 8x8 bitmap font, so pictures need no system fonts;
//! - [`colormap`]: value-to-colour maps;
//! - [`plot`]: line plots with axes, for errors over time.
//!
//! Rasterising is tiny-skia's; this crate only adds the map transform and the report conventions.

pub mod colormap;
pub mod plot;
pub mod text;

use std::path::Path;

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

pub use plot::{LinePlot, Series};

/// Why a picture could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum PictureError {
    #[error("picture size {0}x{1} is not drawable")]
    Size(u32, u32),
    #[error("PNG encoding failed: {0}")]
    Encode(String),
    #[error("writing {path}: {source}")]
    Write { path: String, source: std::io::Error },
}

/// An RGBA colour, not premultiplied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Color {
    pub r: u8,
    pub g: u8,
    pub b: u8,
    pub a: u8,
}

impl Color {
    pub const WHITE: Color = Color::rgb(255, 255, 255);
    pub const BLACK: Color = Color::rgb(0, 0, 0);
    pub const GREY: Color = Color::rgb(150, 150, 150);
    pub const LIGHT_GREY: Color = Color::rgb(220, 220, 220);
    pub const RED: Color = Color::rgb(220, 40, 40);
    pub const GREEN: Color = Color::rgb(40, 160, 60);
    pub const BLUE: Color = Color::rgb(40, 90, 220);
    pub const ORANGE: Color = Color::rgb(240, 150, 30);
    pub const PURPLE: Color = Color::rgb(140, 60, 180);

    pub const fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color { r, g, b, a: 255 }
    }

    pub const fn rgba(r: u8, g: u8, b: u8, a: u8) -> Color {
        Color { r, g, b, a }
    }

    /// The same colour with another opacity.
    pub const fn with_alpha(self, a: u8) -> Color {
        Color { a, ..self }
    }

    fn paint(self) -> Paint<'static> {
        let mut paint = Paint::default();
        paint.set_color_rgba8(self.r, self.g, self.b, self.a);
        paint.anti_alias = true;
        paint
    }
}

/// A rectangle in world coordinates (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub xmin: f64,
    pub ymin: f64,
    pub xmax: f64,
    pub ymax: f64,
}

impl Bounds {
    pub fn new(xmin: f64, ymin: f64, xmax: f64, ymax: f64) -> Bounds {
        Bounds { xmin, ymin, xmax, ymax }
    }

    /// The smallest rectangle holding every point, grown by `margin` metres on each side; a unit
    /// square around the origin when there are no finite points.
    pub fn around<'a>(points: impl IntoIterator<Item = &'a [f64; 2]>, margin: f64) -> Bounds {
        let mut b = Bounds::new(f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in points.into_iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            b.xmin = b.xmin.min(p[0]);
            b.ymin = b.ymin.min(p[1]);
            b.xmax = b.xmax.max(p[0]);
            b.ymax = b.ymax.max(p[1]);
        }
        if !b.xmin.is_finite() {
            return Bounds::new(-1.0, -1.0, 1.0, 1.0);
        }
        Bounds::new(b.xmin - margin, b.ymin - margin, b.xmax + margin, b.ymax + margin)
    }

    pub fn width(&self) -> f64 {
        self.xmax - self.xmin
    }

    pub fn height(&self) -> f64 {
        self.ymax - self.ymin
    }
}

/// Pixels kept free around the map for the title and the scale bar.
const FRAME_PX: f64 = 24.0;

/// A picture whose drawing calls take world coordinates in metres (x right, y up).
pub struct Canvas {
    pixmap: Pixmap,
    bounds: Bounds,
    /// Pixels per metre, the same on both axes so that angles and shapes are true.
    scale: f64,
    /// Pixel position of world (bounds.xmin, bounds.ymin).
    origin_px: (f64, f64),
}

impl Canvas {
    /// A white canvas of `width` x `height` pixels showing `bounds`, centred, aspect kept.
    pub fn new(width: u32, height: u32, bounds: Bounds) -> Result<Canvas, PictureError> {
        let mut pixmap = Pixmap::new(width, height).ok_or(PictureError::Size(width, height))?;
        pixmap.fill(tiny_skia::Color::WHITE);
        let usable_w = (width as f64 - 2.0 * FRAME_PX).max(1.0);
        let usable_h = (height as f64 - 2.0 * FRAME_PX).max(1.0);
        let scale = (usable_w / bounds.width().max(1e-9)).min(usable_h / bounds.height().max(1e-9));
        let used_w = bounds.width() * scale;
        let used_h = bounds.height() * scale;
        let origin_px = ((width as f64 - used_w) / 2.0, (height as f64 + used_h) / 2.0);
        Ok(Canvas {
            pixmap,
            bounds,
            scale,
            origin_px,
        })
    }

    pub fn width(&self) -> u32 {
        self.pixmap.width()
    }

    pub fn height(&self) -> u32 {
        self.pixmap.height()
    }

    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// World point to pixel position.
    pub fn to_px(&self, p: [f64; 2]) -> (f32, f32) {
        let x = self.origin_px.0 + (p[0] - self.bounds.xmin) * self.scale;
        let y = self.origin_px.1 - (p[1] - self.bounds.ymin) * self.scale;
        (x as f32, y as f32)
    }

    /// The colour of one pixel (for tests of what was drawn).
    pub fn pixel(&self, x: u32, y: u32) -> Option<Color> {
        let p = self.pixmap.pixel(x, y)?.demultiply();
        Some(Color::rgba(p.red(), p.green(), p.blue(), p.alpha()))
    }

    pub fn fill(&mut self, color: Color) {
        let c = tiny_skia::Color::from_rgba8(color.r, color.g, color.b, color.a);
        self.pixmap.fill(c);
    }

    /// A line through world points, `width_px` pixels wide.
    pub fn polyline(&mut self, points: &[[f64; 2]], color: Color, width_px: f32) {
        let Some(path) = self.path(points, false) else { return };
        let stroke = Stroke {
            width: width_px,
            line_join: tiny_skia::LineJoin::Round,
            ..Stroke::default()
        };
        self.pixmap
            .stroke_path(&path, &color.paint(), &stroke, Transform::identity(), None);
    }

    /// A filled polygon (the ring need not repeat its first point).
    pub fn polygon(&mut self, ring: &[[f64; 2]], fill: Color) {
        let Some(path) = self.path(ring, true) else { return };
        self.pixmap
            .fill_path(&path, &fill.paint(), FillRule::EvenOdd, Transform::identity(), None);
    }

    /// A filled circle of `radius_m` metres.
    pub fn circle(&mut self, center: [f64; 2], radius_m: f64, fill: Color) {
        let (x, y) = self.to_px(center);
        let r = (radius_m * self.scale) as f32;
        self.circle_px(x, y, r.max(0.5), fill);
    }

    /// A filled circle of `radius_px` pixels whatever the scale (markers).
    pub fn dot(&mut self, center: [f64; 2], radius_px: f32, color: Color) {
        let (x, y) = self.to_px(center);
        self.circle_px(x, y, radius_px, color);
    }

    /// A filled pointy-top hexagon of circumradius `radius_m` (FootSLAM's grid convention).
    pub fn hexagon(&mut self, center: [f64; 2], radius_m: f64, fill: Color) {
        let ring: Vec<[f64; 2]> = (0..6)
            .map(|k| {
                let a = std::f64::consts::FRAC_PI_6 + k as f64 * std::f64::consts::FRAC_PI_3;
                [center[0] + radius_m * a.cos(), center[1] + radius_m * a.sin()]
            })
            .collect();
        self.polygon(&ring, fill);
    }

    /// Text whose lower-left corner sits at a world point.
    pub fn label(&mut self, at: [f64; 2], text: &str, color: Color) {
        let (x, y) = self.to_px(at);
        text::draw(&mut self.pixmap, x as i32 + 3, y as i32 - 10, text, color, 1);
    }

    /// Text at a pixel position (top-left corner), `size` = 1 for 8 px glyphs, 2 for 16 px.
    pub fn text_px(&mut self, x: i32, y: i32, text: &str, color: Color, size: u32) {
        text::draw(&mut self.pixmap, x, y, text, color, size);
    }

    /// A title across the top.
    pub fn title(&mut self, title: &str) {
        text::draw(&mut self.pixmap, 6, 6, title, Color::BLACK, 1);
    }

    /// A scale bar of a round number of metres in the lower-left corner.
    pub fn scale_bar(&mut self) {
        let target_px = self.width() as f64 / 6.0;
        let metres = round_down_to_1_2_5(target_px / self.scale);
        let length_px = (metres * self.scale) as f32;
        let (x0, y0) = (10.0_f32, self.height() as f32 - 10.0);
        if let Some(rect) = tiny_skia::Rect::from_xywh(x0, y0 - 3.0, length_px.max(1.0), 3.0) {
            self.pixmap
                .fill_rect(rect, &Color::BLACK.paint(), Transform::identity(), None);
        }
        let text = format!("{metres} m");
        text::draw(&mut self.pixmap, x0 as i32, y0 as i32 - 14, &text, Color::BLACK, 1);
    }

    /// The picture as PNG bytes.
    pub fn png(&self) -> Result<Vec<u8>, PictureError> {
        self.pixmap
            .encode_png()
            .map_err(|e| PictureError::Encode(e.to_string()))
    }

    /// Writes the picture as a PNG file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), PictureError> {
        let path = path.as_ref();
        let bytes = self.png()?;
        std::fs::write(path, bytes).map_err(|source| PictureError::Write {
            path: path.display().to_string(),
            source,
        })
    }

    fn circle_px(&mut self, x: f32, y: f32, r: f32, color: Color) {
        if let Some(path) = PathBuilder::from_circle(x, y, r) {
            self.pixmap
                .fill_path(&path, &color.paint(), FillRule::Winding, Transform::identity(), None);
        }
    }

    fn path(&self, points: &[[f64; 2]], close: bool) -> Option<tiny_skia::Path> {
        let mut pb = PathBuilder::new();
        let mut started = false;
        for p in points.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            let (x, y) = self.to_px(*p);
            if started {
                pb.line_to(x, y);
            } else {
                pb.move_to(x, y);
                started = true;
            }
        }
        if close {
            pb.close();
        }
        pb.finish()
    }
}

/// The largest of 1, 2, 5 times a power of ten not above `x` (for scale bars and axis ticks).
pub fn round_down_to_1_2_5(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let step = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    step * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_points_land_on_the_expected_pixels() {
        let c = Canvas::new(248, 148, Bounds::new(0.0, 0.0, 20.0, 10.0)).unwrap();
        // 200 x 100 usable pixels for 20 x 10 m: 10 px per metre, y flipped.
        assert!((c.scale() - 10.0).abs() < 1e-9);
        let (x, y) = c.to_px([0.0, 0.0]);
        assert_eq!((x, y), (24.0, 124.0));
        let (x, y) = c.to_px([20.0, 10.0]);
        assert_eq!((x, y), (224.0, 24.0));
    }

    #[test]
    fn a_filled_polygon_colours_its_inside_only() {
        let mut c = Canvas::new(248, 148, Bounds::new(0.0, 0.0, 20.0, 10.0)).unwrap();
        c.polygon(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]], Color::RED);
        assert_eq!(c.pixel(74, 74), Some(Color::RED));
        assert_eq!(c.pixel(174, 74), Some(Color::WHITE));
    }

    #[test]
    fn png_bytes_start_with_the_png_signature() {
        let c = Canvas::new(64, 64, Bounds::new(0.0, 0.0, 1.0, 1.0)).unwrap();
        let bytes = c.png().unwrap();
        assert_eq!(&bytes[..8], &[0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A]);
    }

    #[test]
    fn scale_steps_are_one_two_five() {
        assert_eq!(round_down_to_1_2_5(7.3), 5.0);
        assert_eq!(round_down_to_1_2_5(0.031), 0.02);
        assert_eq!(round_down_to_1_2_5(100.0), 100.0);
    }

    #[test]
    fn zero_size_is_an_error_not_a_panic() {
        assert!(matches!(
            Canvas::new(0, 10, Bounds::new(0.0, 0.0, 1.0, 1.0)),
            Err(PictureError::Size(0, 10))
        ));
    }
}
