//! `lantern stereo`: dense stereo from rectified image pairs to point clouds. One pair (`--left --right`) gives a
//! cloud in the left camera's frame, with the disparity map as PFM and false-colour PNG if asked; a posed
//! sequence (`--sequence poses.txt`) gives one fused cloud in the building frame.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use stereo::{
    Calibration, FuseParams, Image, PosesFile, SgmParams, fuse_sequence, match_pair, points_from_disparity, write_cloud,
};

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["left", "sequence"])))]
pub struct Args {
    /// The left image of a rectified pair (8- or 16-bit PNG).
    #[arg(long, requires = "right", conflicts_with = "sequence")]
    left: Option<PathBuf>,
    /// The right image of the pair.
    #[arg(long, requires = "left")]
    right: Option<PathBuf>,
    /// A poses file: one rectified pair per line with the left camera's pose (docs/formats.md).
    #[arg(long)]
    sequence: Option<PathBuf>,
    /// Middlebury calib.txt of the pair(s): focal length, principal point, doffs, baseline (mm), size, ndisp.
    #[arg(long)]
    calib: PathBuf,
    /// The point cloud to write: .ply, .las or .laz.
    #[arg(long)]
    out: PathBuf,
    /// Write the left disparity map here (PFM), one pair only.
    #[arg(long, conflicts_with = "sequence")]
    disparity: Option<PathBuf>,
    /// Write the disparity map as a false-colour PNG here, one pair only.
    #[arg(long, conflicts_with = "sequence")]
    png: Option<PathBuf>,
    /// Disparities searched, 0..NDISP pixels (default: the calibration's ndisp).
    #[arg(long)]
    ndisp: Option<usize>,
    /// Penalty of a one-pixel disparity change.
    #[arg(long)]
    p1: Option<u16>,
    /// Penalty of a larger disparity jump (lowered at grey-level edges).
    #[arg(long)]
    p2: Option<u16>,
    /// Fill the pixels the left-right check and the speckle filter leave empty.
    #[arg(long)]
    fill: bool,
    /// Leave out points farther than this from the camera, metres.
    #[arg(long, default_value_t = 30.0)]
    max_depth: f64,
    /// Voxel edge of the fused cloud, metres (sequence).
    #[arg(long, default_value_t = FuseParams::default().voxel)]
    voxel: f64,
    /// Points a voxel needs to be kept (sequence).
    #[arg(long, default_value_t = FuseParams::default().min_points)]
    min_points: u32,
    /// Occupied neighbours (of 26) a voxel needs to be kept (sequence).
    #[arg(long, default_value_t = FuseParams::default().min_neighbours)]
    min_neighbours: u32,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let calib = Calibration::read(&args.calib)?;
    let mut params = SgmParams::new(args.ndisp.unwrap_or(calib.ndisp));
    if let Some(p1) = args.p1 {
        params.penalties.p1 = p1;
    }
    if let Some(p2) = args.p2 {
        params.penalties.p2 = p2;
    }
    params.fill = args.fill;
    if args.max_depth.is_nan() || args.max_depth <= 0.0 {
        bail!("--max-depth must be positive, got {}", args.max_depth);
    }
    match (&args.left, &args.right, &args.sequence) {
        (Some(left), Some(right), None) => pair(&args, left, right, &calib, &params),
        (None, None, Some(poses)) => sequence(&args, poses, &calib, &params),
        _ => bail!("give either --left and --right, or --sequence"),
    }
}

fn pair(args: &Args, left: &Path, right: &Path, calib: &Calibration, params: &SgmParams) -> anyhow::Result<()> {
    let bar = bar(4, "{msg:>12} [{bar:40}] {pos}/{len}");
    bar.set_message("reading");
    let left_image = Image::read_png(left)?;
    let right_image = Image::read_png(right)?;
    calib.check_size(&args.calib, left_image.width, left_image.height)?;
    bar.inc(1);
    bar.set_message("matching");
    let map = match_pair(&left_image, &right_image, params)?;
    bar.inc(1);
    bar.set_message("points");
    let points = points_from_disparity(&map, calib, &left_image, args.max_depth);
    bar.inc(1);
    bar.set_message("writing");
    write_cloud(&args.out, &points)?;
    if let Some(path) = &args.disparity {
        map.write_pfm(path)?;
    }
    if let Some(path) = &args.png {
        map.write_png(path, Some((0.0, params.ndisp as f32)))?;
    }
    bar.inc(1);
    bar.finish_and_clear();
    println!(
        "{}x{} pair, {} disparities: {:.1} % of pixels matched, {} points written to {}",
        map.width,
        map.height,
        params.ndisp,
        100.0 * map.density(),
        points.len(),
        args.out.display()
    );
    Ok(())
}

fn sequence(args: &Args, poses_path: &Path, calib: &Calibration, params: &SgmParams) -> anyhow::Result<()> {
    if !args.voxel.is_finite() || args.voxel <= 0.0 {
        bail!("--voxel must be a positive number of metres, got {}", args.voxel);
    }
    let poses = PosesFile::read(poses_path)?;
    let fuse = FuseParams {
        voxel: args.voxel,
        min_points: args.min_points,
        min_neighbours: args.min_neighbours,
    };
    let bar = bar(poses.pairs.len() as u64, "matching [{bar:40}] {pos}/{len} pairs {eta}");
    let (cloud, stats) = fuse_sequence(&poses, &args.calib, calib, params, fuse, args.max_depth, |_| bar.inc(1))?;
    bar.finish_and_clear();
    write_cloud(&args.out, &cloud).with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "{} pairs: {} points fused into {} ({} cm voxels), written to {}",
        stats.pairs,
        stats.points_in,
        stats.points_out,
        100.0 * args.voxel,
        args.out.display()
    );
    Ok(())
}

fn bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

#[cfg(test)]
mod tests {
    use super::super::Cli;
    use clap::Parser;
    use pointcloud::{PointSource, ReadOptions};
    use std::fmt::Write as _;
    use stereo::render::{BoxRoom, level_camera};

    fn run(args: &[&str]) -> anyhow::Result<()> {
        let mut all = vec!["lantern", "stereo"];
        all.extend_from_slice(args);
        Cli::try_parse_from(all)?.run()
    }

    /// Two rendered pairs of a box room, their calib.txt and poses file in `dir`.
    fn write_sequence(dir: &std::path::Path, poses_tail: &str) {
        let calib = stereo::Calibration {
            focal: 400.0,
            cx: 99.5,
            cy: 74.5,
            doffs: 0.0,
            baseline: 0.3,
            width: 200,
            height: 150,
            ndisp: 64,
        };
        std::fs::write(dir.join("calib.txt"), calib.to_text()).unwrap();
        let room = BoxRoom {
            size: [5.0, 4.0, 2.6],
            seed: 11,
        };
        let mut poses = String::new();
        for (i, (x, yaw)) in [(2.0, 0.0), (3.0, std::f64::consts::PI)].into_iter().enumerate() {
            let pose = level_camera([x, 2.0, 1.3], yaw, 0.1);
            let (l, r) = room.render_pair(&calib, &pose, 1.0, i as u64);
            l.write_png(&dir.join(format!("l{i}.png"))).unwrap();
            r.write_png(&dir.join(format!("r{i}.png"))).unwrap();
            write!(poses, "l{i}.png r{i}.png").unwrap();
            for v in pose.rotation.iter().flatten().chain(&pose.translation) {
                write!(poses, " {v}").unwrap();
            }
            poses.push('\n');
        }
        poses.push_str(poses_tail);
        std::fs::write(dir.join("poses.txt"), poses).unwrap();
    }

    #[test]
    fn sequence_to_laz_reads_back_in_the_building_frame() {
        let dir = tempfile::tempdir().unwrap();
        write_sequence(dir.path(), "");
        let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
        run(&[
            "--sequence",
            &p("poses.txt"),
            "--calib",
            &p("calib.txt"),
            "--out",
            &p("room.laz"),
            // 5 cm voxels: at 3 m a pixel of this small camera covers 7.5 mm.
            "--voxel",
            "0.05",
        ])
        .unwrap();
        let mut cloud = pointcloud::open(p("room.laz"), &ReadOptions::default()).unwrap();
        let mut chunk = Vec::new();
        let (mut n, mut near_wall) = (0, 0);
        while cloud.next_chunk(&mut chunk).unwrap() {
            for q in &chunk {
                n += 1;
                // the two cameras face the walls x = 5 and x = 0
                if q.x.min(5.0 - q.x).min(q.y).min(4.0 - q.y).min(q.z).min(2.6 - q.z) < 0.05 {
                    near_wall += 1;
                }
            }
        }
        assert!(n > 1_500, "{n} points");
        assert!(
            near_wall as f64 >= 0.95 * n as f64,
            "{near_wall} of {n} points within 5 cm of a surface"
        );
    }

    #[test]
    fn one_pair_writes_cloud_disparity_and_picture() {
        let dir = tempfile::tempdir().unwrap();
        write_sequence(dir.path(), "");
        let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
        let args = [
            "--left",
            &p("l0.png"),
            "--right",
            &p("r0.png"),
            "--calib",
            &p("calib.txt"),
            "--out",
            &p("c.ply"),
        ];
        let mut all = args.to_vec();
        let (pfm, png) = (p("d.pfm"), p("d.png"));
        all.extend_from_slice(&["--disparity", &pfm, "--png", &png]);
        run(&all).unwrap();
        let map = stereo::DisparityMap::read_pfm(&dir.path().join("d.pfm")).unwrap();
        assert_eq!((map.width, map.height), (200, 150));
        assert!(map.density() > 0.8, "density {}", map.density());
        let cloud = pointcloud::open(p("c.ply"), &ReadOptions::default()).unwrap();
        assert!(cloud.header().point_count.unwrap() > 20_000);
        assert!(dir.path().join("d.png").exists());
    }

    #[test]
    fn bad_inputs_name_file_line_and_field() {
        let dir = tempfile::tempdir().unwrap();
        write_sequence(dir.path(), "l0.png r0.png 1 0 0 0 1 0 0 0 2 0 0 0\n");
        let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
        let e = run(&[
            "--sequence",
            &p("poses.txt"),
            "--calib",
            &p("calib.txt"),
            "--out",
            &p("x.laz"),
        ])
        .unwrap_err();
        let e = e.to_string();
        assert!(e.ends_with("poses.txt:3: field `rotation`: not a rotation matrix (R^T R departs from I by 3.000, determinant 2.000)"), "{e}");
        let e = run(&[
            "--left",
            &p("l0.png"),
            "--right",
            &p("r0.png"),
            "--calib",
            &p("calib.txt"),
            "--out",
            &p("x.ply"),
            "--ndisp",
            "500",
        ])
        .unwrap_err()
        .to_string();
        assert_eq!(e, "the disparity range 500 does not fit images 200 pixels wide");
        let e = run(&[
            "--left",
            &p("l0.png"),
            "--right",
            &p("r0.png"),
            "--calib",
            &p("poses.txt"),
            "--out",
            &p("x.ply"),
        ])
        .unwrap_err()
        .to_string();
        assert!(e.contains("poses.txt:1: field `name=value`: `l0.png r0.png"), "{e}");
        assert!(
            run(&["--calib", &p("calib.txt"), "--out", &p("x.ply")]).is_err(),
            "no input"
        );
    }
}
