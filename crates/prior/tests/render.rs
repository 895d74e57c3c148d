//! The pictures decode as PNGs of the right size and show what they should.

mod common;

use prior::{PriorConfig, build_from_plan, inspect, render};

/// Width, height and RGBA pixels of a PNG.
fn decode(bytes: &[u8]) -> (u32, u32, Vec<[u8; 4]>) {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba);
    (
        info.width,
        info.height,
        buf[..info.buffer_size()]
            .chunks(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect(),
    )
}

fn count(px: &[[u8; 4]], f: impl Fn([u8; 4]) -> bool) -> usize {
    px.iter().filter(|p| f(**p)).count()
}

#[test]
fn counters_gas_and_pdf_pictures() {
    let plan = common::two_levels_with_stairs();
    let cfg = PriorConfig::default();
    let map = build_from_plan(&plan, &cfg, &mut |_| {}).unwrap();
    let (w, h, px) = decode(&render::counters_png(&plan, &map, 0).unwrap());
    assert_eq!(w, 1600);
    assert!(h > 600 && h < 1100, "{h}");
    // Counters: a 12 m x 6 m level full of hexagons: dark and yellow side triangles everywhere.
    let yellowish = count(&px, |p| p[0] > 150 && p[1] > 110 && p[2] < 90);
    let dark = count(&px, |p| p[0] < 120 && p[1] < 110 && p[2] < 40);
    assert!(
        yellowish + dark > px.len() / 4,
        "yellow {yellowish} dark {dark} of {}",
        px.len()
    );
    // Stairs prisms carry a green dot.
    assert!(count(&px, |p| p == [40, 160, 60, 255]) > 200);

    let (level, at) = render::default_waypoint(&plan, &map).unwrap();
    assert_eq!(level, 0);
    let view = inspect::waypoint(&plan, &cfg, level, at).unwrap();
    let (_, _, gas) = decode(&render::gas_png(&plan, &view, 0).unwrap());
    // Jet's red end near the source, its blue end farther out.
    assert!(count(&gas, |p| p[0] > 200 && p[1] < 80 && p[2] < 80) > 50);
    assert!(count(&gas, |p| p[2] > 200 && p[0] < 80) > 50);
    let (pw, ph, pdf) = decode(&render::pdf_png(&view, cfg.pdf_exponent).unwrap());
    assert_eq!((pw, ph), (700, 700));
    assert!(count(&pdf, |p| p == [220, 40, 40, 255]) > 500, "the red PDF curve");
}
