//! Runs the matcher on the Middlebury Motorcycle pair in ../shared/data/stereo and prints its accuracy and time
//! (for trying settings: `cargo run --release -p stereo --example motorcycle -- P1 P2 GRADIENT UNIQUENESS SPECKLE LR_TENTHS`).

use std::path::Path;
use std::time::Instant;

use stereo::evaluate::accuracy;
use stereo::{Calibration, DisparityMap, Image, SgmParams, match_pair};

fn main() -> stereo::Result<()> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/stereo");
    let left = Image::read_png(&dir.join("motorcycle_left.png"))?;
    let right = Image::read_png(&dir.join("motorcycle_right.png"))?;
    let calib = Calibration::read(&dir.join("calib.txt"))?;
    let truth = DisparityMap::read_pfm(&dir.join("motorcycle_disp0.pfm"))?;
    let mut params = SgmParams::new(calib.ndisp);
    let args: Vec<u32> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    if let [p1, p2, g, u, sp, lr, ..] = args[..] {
        params.lr_tolerance = lr as f32 / 10.0;
        params.penalties.p1 = p1 as u16;
        params.penalties.p2 = p2 as u16;
        params.penalties.p2_gradient = g as u16;
        params.uniqueness = u;
        params.speckle_size = sp as usize;
    }
    let t = Instant::now();
    let map = match_pair(&left, &right, &params)?;
    let secs = t.elapsed().as_secs_f64();
    let a = accuracy(&map, &truth, 2.0);
    println!(
        "{params:?}\nunfilled: bad-2.0 {:.2} % of output, {:.2} % of known, density {:.2} %, avg {:.3} px, {:.3} s",
        100.0 * a.bad_output,
        100.0 * a.bad_all,
        100.0 * a.density,
        a.average_error,
        secs
    );
    params.fill = true;
    let filled = match_pair(&left, &right, &params)?;
    let a = accuracy(&filled, &truth, 2.0);
    println!(
        "filled: bad-2.0 {:.2} %, avg {:.3} px",
        100.0 * a.bad_output,
        a.average_error
    );
    map.write_png(Path::new("/tmp/motorcycle_disp.png"), Some((0.0, calib.ndisp as f32)))?;
    truth.write_png(Path::new("/tmp/motorcycle_truth.png"), Some((0.0, calib.ndisp as f32)))?;
    Ok(())
}
