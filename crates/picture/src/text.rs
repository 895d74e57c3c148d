//! Labels from the public-domain 8x8 bitmap font of the `font8x8` crate: pictures need no system
//! fonts, which a command-post laptop or a CI machine may not have.

use font8x8::UnicodeFonts;
use tiny_skia::{Pixmap, Transform};

use crate::Color;

/// Glyph advance in pixels at size 1.
pub const GLYPH_PX: i32 = 8;

/// Draws `text` with its top-left corner at pixel (x, y); each font pixel becomes a `size` x
/// `size` square. Characters outside the font are drawn as '?'.
pub fn draw(pixmap: &mut Pixmap, x: i32, y: i32, text: &str, color: Color, size: u32) {
    let size = size.max(1) as i32;
    let mut paint = tiny_skia::Paint::default();
    paint.set_color_rgba8(color.r, color.g, color.b, color.a);
    for (i, ch) in text.chars().enumerate() {
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
            .or_else(|| font8x8::BASIC_FONTS.get('?'))
            .unwrap_or([0; 8]);
        let gx = x + i as i32 * GLYPH_PX * size;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) == 0 {
                    continue;
                }
                let px = gx + col * size;
                let py = y + row as i32 * size;
                if let Some(rect) = tiny_skia::Rect::from_xywh(px as f32, py as f32, size as f32, size as f32) {
                    pixmap.fill_rect(rect, &paint, Transform::identity(), None);
                }
            }
        }
    }
}

/// Width of `text` in pixels at `size`.
pub fn width(text: &str, size: u32) -> i32 {
    text.chars().count() as i32 * GLYPH_PX * size.max(1) as i32
}
