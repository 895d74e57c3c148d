//! The Middlebury 2014 Motorcycle pair at quarter resolution (../shared/data/stereo): the matcher's accuracy on the
//! pixels with ground truth, with hole filling off, against the benchmark's bad-2.0 rate, density and average
//! error.

use std::path::{Path, PathBuf};

use stereo::evaluate::accuracy;
use stereo::{Calibration, DisparityMap, Image, SgmParams, match_pair};

fn data_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/stereo");
    if dir.join("motorcycle_left.png").exists() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: {} is missing (the Middlebury Motorcycle pair)", dir.display());
        None
    }
}

#[test]
fn motorcycle_meets_the_targets() {
    let Some(dir) = data_dir() else { return };
    let left = Image::read_png(&dir.join("motorcycle_left.png")).unwrap();
    let right = Image::read_png(&dir.join("motorcycle_right.png")).unwrap();
    let calib = Calibration::read(&dir.join("calib.txt")).unwrap();
    calib
        .check_size(&dir.join("calib.txt"), left.width, left.height)
        .unwrap();
    let truth = DisparityMap::read_pfm(&dir.join("motorcycle_disp0.pfm")).unwrap();
    assert_eq!((truth.width, truth.height), (741, 500));

    let params = SgmParams::new(calib.ndisp);
    assert!(!params.fill);
    let map = match_pair(&left, &right, &params).unwrap();
    let a = accuracy(&map, &truth, 2.0);
    eprintln!("Motorcycle, filling off: {a:?}");
    assert!(a.known > 300_000, "ground truth pixels: {}", a.known);
    assert!(
        a.bad_output <= 0.05,
        "bad-2.0 among output pixels {:.2} %",
        100.0 * a.bad_output
    );
    assert!(a.density >= 0.90, "density {:.2} %", 100.0 * a.density);
    assert!(
        a.bad_all <= 0.15,
        "bad-2.0 with unfilled pixels as errors {:.2} %",
        100.0 * a.bad_all
    );
    assert!(a.average_error <= 1.0, "average error {:.3} px", a.average_error);

    // With filling every pixel has a disparity, and most of the filled ones are near the truth.
    let filled = match_pair(&left, &right, &SgmParams { fill: true, ..params }).unwrap();
    let f = accuracy(&filled, &truth, 2.0);
    eprintln!("Motorcycle, filling on: {f:?}");
    assert_eq!(f.output, f.known);
    assert!(f.bad_output <= 0.10, "filled bad-2.0 {:.2} %", 100.0 * f.bad_output);
}

#[test]
fn mismatched_inputs_are_errors_not_panics() {
    let Some(dir) = data_dir() else { return };
    let left = Image::read_png(&dir.join("motorcycle_left.png")).unwrap();
    let calib_path = dir.join("calib.txt");
    let calib = Calibration::read(&calib_path).unwrap();
    let small = Image::from_rgb8(100, 50, vec![[9, 9, 9]; 5000]);
    let e = match_pair(&left, &small, &SgmParams::new(64)).unwrap_err().to_string();
    assert_eq!(e, "the images differ in size: left 741x500, right 100x50");
    let e = calib.check_size(&calib_path, 100, 50).unwrap_err().to_string();
    assert!(
        e.ends_with("the calibration is for 741x500 images but the images are 100x50"),
        "{e}"
    );
    let e = match_pair(&small, &small, &SgmParams::new(128))
        .unwrap_err()
        .to_string();
    assert_eq!(e, "the disparity range 128 does not fit images 100 pixels wide");
}
