//! Value-to-colour maps for hexagon counters, gas fields and particle weights.

use crate::Color;

/// The classic "jet" map (blue -> cyan -> yellow -> red) used by the paper's figures; `v` in
/// [0, 1], clamped; NaN maps to grey.
pub fn jet(v: f64) -> Color {
    if v.is_nan() {
        return Color::GREY;
    }
    let v = v.clamp(0.0, 1.0);
    let channel = |offset: f64| ((1.5 - (4.0 * v - offset).abs()).clamp(0.0, 1.0) * 255.0).round() as u8;
    Color::rgb(channel(3.0), channel(2.0), channel(1.0))
}

/// White to `to`, for densities on a white background.
pub fn ramp(v: f64, to: Color) -> Color {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    let mix = |a: u8| (255.0 + (a as f64 - 255.0) * v).round() as u8;
    Color::rgb(mix(to.r), mix(to.g), mix(to.b))
}

/// A distinct colour per index (responders, sensors, series).
pub fn categorical(i: usize) -> Color {
    const PALETTE: [Color; 8] = [
        Color::rgb(31, 119, 180),
        Color::rgb(255, 127, 14),
        Color::rgb(44, 160, 44),
        Color::rgb(214, 39, 40),
        Color::rgb(148, 103, 189),
        Color::rgb(140, 86, 75),
        Color::rgb(227, 119, 194),
        Color::rgb(23, 190, 207),
    ];
    PALETTE[i % PALETTE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jet_runs_from_blue_to_red() {
        assert_eq!(jet(0.0), Color::rgb(0, 0, 128));
        assert_eq!(jet(1.0), Color::rgb(128, 0, 0));
        assert_eq!(jet(0.5), Color::rgb(128, 255, 128));
        assert_eq!(jet(f64::NAN), Color::GREY);
    }

    #[test]
    fn ramp_ends_are_white_and_the_target() {
        assert_eq!(ramp(0.0, Color::BLUE), Color::WHITE);
        assert_eq!(ramp(1.0, Color::BLUE), Color::BLUE);
    }
}
