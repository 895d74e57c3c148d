//! The figures of docs/navshoe.md, from the real recordings in ../shared/data/imu.
//!
//! `cargo run -p navshoe --release --example figures -- [OUT_DIR]` prints them and, with
//! OUT_DIR, writes the pictures there (paths and the error-over-time plot).

use navshoe::evaluate::{Alignment, horizontal_errors, horizontal_length, rms};
use navshoe::render::{error_plot_png, path_png};
use navshoe::{Config, Format, Navigation, PathPoint, navigate, read};
use std::path::{Path, PathBuf};

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/imu")
        .join(rel)
}

fn run(format: Format, rel: &str) -> (navshoe::Recording, Navigation) {
    let recording = read(format, &std::fs::read_to_string(data(rel)).unwrap()).unwrap();
    let navigation = navigate(&recording, &Config::default()).unwrap();
    for w in &navigation.warnings {
        println!("  warning ({rel}): {w}");
    }
    (recording, navigation)
}

fn xy(path: &[PathPoint]) -> Vec<[f64; 2]> {
    path.iter().map(|p| [p.position[0], p.position[1]]).collect()
}

fn footfalls(nav: &Navigation) -> Vec<[f64; 2]> {
    nav.footfalls.iter().map(|f| [f.position[0], f.position[1]]).collect()
}

fn save(dir: Option<&Path>, name: &str, png: Vec<u8>) {
    if let Some(dir) = dir {
        std::fs::write(dir.join(name), png).unwrap();
    }
}

fn main() {
    let dir = std::env::args().nth(1).map(PathBuf::from);
    let dir = dir.as_deref();

    let (_, nav) = run(Format::Xio, "xio_gait_tracking/short_walk.csv");
    let (a, b) = (nav.path[0].position, nav.path.last().unwrap().position);
    let closure = (0..3).map(|k| (b[k] - a[k]).powi(2)).sum::<f64>().sqrt();
    println!(
        "xio short_walk: closure {closure:.3} m over {:.1} m, {} footfalls",
        horizontal_length(&xy(&nav.path)),
        nav.footfalls.len()
    );
    save(
        dir,
        "navshoe-xio-path.png",
        path_png("x-io short_walk: closed loop", &nav.path, &footfalls(&nav), None).unwrap(),
    );

    let (recording, nav) = run(Format::ZuptFgo, "constrained_zupt_fgo/imuMeasLeft.csv");
    let gt = std::fs::read_to_string(data("constrained_zupt_fgo/positionGt.csv")).unwrap();
    let rows: Vec<Vec<f64>> = gt
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    let skipped = recording.samples.len() - nav.path.len();
    let est = xy(&nav.path);
    let mut series = Vec::new();
    for (name, column) in [("left foot", 1), ("right foot", 4)] {
        let truth: Vec<[f64; 2]> = rows[skipped..].iter().map(|r| [r[column], r[column + 1]]).collect();
        for mirror in [true, false] {
            let al = Alignment::start_pose(&est, &truth, 600, mirror);
            let e = horizontal_errors(&est, &truth, &al);
            println!(
                "zupt_fgo vs {name}{}: RMS {:.3} m, max {:.3} m, final {:.3} m (truth {:.1} m, estimate {:.1} m)",
                if mirror { " (mirrored frame)" } else { " (as is)" },
                rms(&e),
                e.iter().copied().fold(0.0, f64::max),
                e.last().unwrap(),
                horizontal_length(&truth),
                horizontal_length(&est)
            );
            if mirror {
                series.push((
                    name,
                    nav.path.iter().zip(&e).map(|(p, e)| [p.t, *e]).collect::<Vec<_>>(),
                ));
            }
            if mirror && column == 1 {
                let aligned: Vec<PathPoint> = nav
                    .path
                    .iter()
                    .map(|p| {
                        let q = al.apply([p.position[0], p.position[1]]);
                        PathPoint {
                            position: [q[0], q[1], p.position[2]],
                            ..*p
                        }
                    })
                    .collect();
                let title = "Constrained-ZUPT-FGO: NavShoe (blue) vs motion capture (grey)";
                save(
                    dir,
                    "navshoe-zupt-fgo-path.png",
                    path_png(title, &aligned, &[], Some(&truth)).unwrap(),
                );
            }
        }
    }
    let title = "Constrained-ZUPT-FGO imuMeasLeft: horizontal error after start alignment";
    save(
        dir,
        "navshoe-zupt-fgo-error.png",
        error_plot_png(title, &series).unwrap(),
    );

    let (_, nav) = run(Format::OpenShoe, "openshoe/OpenShoeDataSet.txt");
    let f = &nav.footfalls;
    let strides: Vec<f64> = f
        .windows(2)
        .map(|w| w[1].start - w[0].start)
        .filter(|s| *s < 1.5)
        .collect();
    let (a, b) = (nav.path[0].position, nav.path.last().unwrap().position);
    println!(
        "openshoe: {} footfalls, cadence {:.1} strides/min over {} walking strides, closure {:.2} m over {:.1} m",
        f.len(),
        60.0 * strides.len() as f64 / strides.iter().sum::<f64>(),
        strides.len(),
        ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt(),
        horizontal_length(&xy(&nav.path))
    );
    save(
        dir,
        "navshoe-openshoe-path.png",
        path_png("OpenShoe data set (820 Hz)", &nav.path, &footfalls(&nav), None).unwrap(),
    );
}
