//! The images column of `lantern eval --images`: the paper's chain from pictures to the prior on the
//! simulated office. A stereo rig carried along the walk (1.5 m above the floor, every few metres of the
//! true path, looking four ways) takes rectified pairs of the building's interior (`stereo::interior`:
//! textured walls, floors and ceilings, seeded sensor noise) with its known poses; the pairs, their
//! calib.txt and poses file go through `lantern stereo --sequence` into one fused LAZ cloud, which is read
//! back as an operator's file would be, reconstructed (`reconstruct`) into a Lantern GeoJSON plan and
//! turned into a prior (`prior::build_from_plan`). As for the scan column, nothing of the building's
//! own plan reaches the prior except the images and the number of its lowest level.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use floorplan::validate::point_in_ring;
use floorplan::{FeatureKind, FloorPlan};
use footslam::PriorMap;
use serde::Serialize;
use sim::walks::TrueWalk;
use stereo::interior::Interior;
use stereo::render::level_camera;
use stereo::{Calibration, PosesFile};

use super::cloud_prior::{self, PlanSummary};

/// The camera: a small rig (20 cm baseline, 320 x 240 pixels, 56 degrees across and 44 up), 96
/// disparities (depth from 0.63 m out).
pub fn rig() -> Calibration {
    Calibration {
        focal: 300.0,
        cx: 159.5,
        cy: 119.5,
        doffs: 0.0,
        baseline: 0.2,
        width: 320,
        height: 240,
        ndisp: 96,
    }
}

/// Where the rig takes pairs along a walk.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Capture {
    /// Metres of walked path between two stations.
    pub every_m: f64,
    /// Views per station, evenly around from the walking direction.
    pub views: usize,
    /// Standard deviation of the sensor noise, grey levels of 255.
    pub noise: f64,
    /// Seed of the surface textures and of the noise.
    pub seed: u64,
    /// At most this many stations (the walk's first ones); 0: all.
    pub max_stations: usize,
}

impl Default for Capture {
    fn default() -> Self {
        Capture {
            every_m: 2.0,
            views: 4,
            noise: 2.0,
            seed: 22,
            max_stations: 0,
        }
    }
}

/// The prior from the images and what it took (the plan it came from is `images-plan.geojson` in
/// the images folder).
pub struct ImagesPrior {
    pub map: PriorMap,
    pub report: ImagesReport,
}

/// Written as `images-prior.json` beside `eval.json`.
#[derive(Serialize)]
pub struct ImagesReport {
    pub walk: String,
    pub capture: Capture,
    pub stations: usize,
    pub pairs: usize,
    pub points: u64,
    #[serde(flatten)]
    pub plan: PlanSummary,
    pub seconds_render: f64,
    pub seconds_stereo: f64,
    pub seconds_reconstruct: f64,
    pub seconds_prior: f64,
}

/// The stations of a walk: a true pose every `every_m` metres of path, on a floor (not on stairs: the
/// interior renderer draws one level at a time) and inside the building (the walks start outdoors, where the
/// rig would film the street).
fn stations(building: &FloorPlan, walk: &TrueWalk, capture: &Capture) -> Vec<(i32, [f64; 3], f64)> {
    let inside = |level: i32, x: f64, y: f64| {
        building.features_on(level).any(|f| match &f.kind {
            FeatureKind::Outline { polygon } => point_in_ring([x, y], polygon),
            _ => false,
        })
    };
    let mut out = Vec::new();
    let mut walked = f64::INFINITY;
    let mut last: Option<[f64; 2]> = None;
    for s in &walk.samples {
        if let Some(p) = last {
            walked += (s.x - p[0]).hypot(s.y - p[1]);
        }
        last = Some([s.x, s.y]);
        let Some(elevation) = building.elevation(s.level) else {
            continue;
        };
        if walked < capture.every_m || (s.z - elevation).abs() > 0.05 || !inside(s.level, s.x, s.y) {
            continue;
        }
        walked = 0.0;
        out.push((s.level, [s.x, s.y, elevation + 1.5], s.heading));
        if capture.max_stations > 0 && out.len() >= capture.max_stations {
            break;
        }
    }
    out
}

/// Renders the pairs of `walk` into `dir` with their calib.txt and poses file; (stations, pairs).
pub fn render_walk(
    building: &FloorPlan,
    walk: &TrueWalk,
    capture: &Capture,
    dir: &Path,
) -> anyhow::Result<(usize, usize)> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let calib = rig();
    std::fs::write(dir.join("calib.txt"), calib.to_text()).context("writing calib.txt")?;
    let stations = stations(building, walk, capture);
    let mut interiors: HashMap<i32, Interior> = HashMap::new();
    let mut poses = String::from(
        "# LEFT RIGHT r11 r12 r13 r21 r22 r23 r31 r32 r33 TX TY TZ: the left camera in the building frame\n",
    );
    let mut pairs = 0;
    for (station, &(level, position, heading)) in stations.iter().enumerate() {
        let interior = match interiors.entry(level) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => {
                let interior = Interior::new(building, level, capture.seed)
                    .with_context(|| format!("level {level} of the walk is not in the plan"))?;
                e.insert(interior)
            }
        };
        for k in 0..capture.views {
            let yaw = heading + k as f64 * std::f64::consts::TAU / capture.views as f64;
            // Tilted 20 degrees down and up in turn (and the other way at the next station), so that the
            // floor and the ceiling near the rig are seen, as the walls are.
            let pitch = if (k + station) % 2 == 0 { 0.35 } else { -0.35 };
            let pose = level_camera(position, yaw, pitch);
            let (left, right) = interior.render_pair(&calib, &pose, capture.noise, capture.seed ^ pairs as u64);
            let (l, r) = (format!("l{pairs:05}.png"), format!("r{pairs:05}.png"));
            left.write_png(&dir.join(&l))?;
            right.write_png(&dir.join(&r))?;
            write!(poses, "{l} {r}").expect("writing to a string");
            for v in pose.rotation.iter().flatten().chain(&pose.translation) {
                write!(poses, " {v:.6}").expect("writing to a string");
            }
            poses.push('\n');
            pairs += 1;
        }
    }
    std::fs::write(dir.join("poses.txt"), poses).context("writing poses.txt")?;
    Ok((stations.len(), pairs))
}

pub fn build(building: &FloorPlan, walk: &TrueWalk, capture: &Capture, out: &Path) -> anyhow::Result<ImagesPrior> {
    let dir = out.join(format!("images-{}", walk.name));
    let started = Instant::now();
    let (stations, pairs) = render_walk(building, walk, capture, &dir)?;
    let seconds_render = started.elapsed().as_secs_f64();
    anyhow::ensure!(pairs > 0, "the {} walk gave no station on a floor", walk.name);

    // The sequence through the command an operator runs on a rig's pairs.
    let started = Instant::now();
    let cloud = dir.join("cloud.laz");
    let poses = dir.join("poses.txt");
    let calib = dir.join("calib.txt");
    let args = ["lantern", "stereo", "--sequence"];
    let command = args
        .iter()
        .map(|s| s.to_string())
        .chain([poses.display().to_string()])
        .chain([
            "--calib".into(),
            calib.display().to_string(),
            "--out".into(),
            cloud.display().to_string(),
        ])
        // Beyond 6 m a disparity step is more than 20 cm of depth.
        .chain(["--max-depth".into(), "6".into()])
        // 5 cm voxels: a reconstruction cell is 5 cm, and a voxel then gathers enough views to be kept.
        .chain(["--voxel".into(), "0.05".into()]);
    <super::super::Cli as clap::Parser>::try_parse_from(command)?.run()?;
    PosesFile::read(&poses)?;
    let seconds_stereo = started.elapsed().as_secs_f64();

    let mut source = pointcloud::open(&cloud, &pointcloud::ReadOptions::default())
        .with_context(|| format!("reading {}", cloud.display()))?;
    // The lowest floor the rig was carried on: what the operator who carried it tells the reconstruction.
    let first_level = self::stations(building, walk, capture)
        .iter()
        .map(|s| s.0)
        .min()
        .unwrap_or(0);
    let cfg = reconstruct::Config {
        first_level,
        ..reconstruct::Config::default()
    };
    let built = cloud_prior::build(&mut source, &cfg, building, &dir, "images")?;
    let report = ImagesReport {
        walk: walk.name.clone(),
        capture: *capture,
        stations,
        pairs,
        points: built.points,
        plan: built.summary,
        seconds_render,
        seconds_stereo,
        seconds_reconstruct: built.seconds_reconstruct,
        seconds_prior: built.seconds_prior,
    };
    let json = dir.join("images-prior.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(ImagesPrior { map: built.map, report })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chain on the short walk's first 12 stations inside the building (the ground floor's entrance
    /// corridor): the fused cloud lies on the plan's surfaces and the reconstruction finds the ground floor's
    /// height. The prior of one corridor is not graded here; the whole walk's is (`lantern eval --images`).
    #[test]
    fn a_few_stations_give_a_cloud_on_the_surfaces_and_the_floor() {
        let building = sim::building::office();
        let walk = sim::walks::short_walk(&building).unwrap();
        let out = tempfile::tempdir().unwrap();
        let capture = Capture {
            max_stations: 12,
            ..Capture::default()
        };
        let _prior_of_a_strip = build(&building, &walk, &capture, out.path());
        let dir = out.path().join("images-short");
        let interior = Interior::new(&building, 0, 0).unwrap();
        let mut cloud = pointcloud::open(dir.join("cloud.laz"), &pointcloud::ReadOptions::default()).unwrap();
        let mut errors = Vec::new();
        let mut chunk = Vec::new();
        while pointcloud::PointSource::next_chunk(&mut cloud, &mut chunk).unwrap() {
            errors.extend(chunk.iter().map(|p| interior.distance_to_surface([p.x, p.y, p.z])));
        }
        errors.sort_by(f64::total_cmp);
        let pct = |q: f64| errors[((errors.len() - 1) as f64 * q) as usize];
        assert!(errors.len() > 100_000, "{} fused points", errors.len());
        assert!(pct(0.5) < 0.02, "median {} m", pct(0.5));
        // The tail is depth error, not misplacement: with a 20 cm baseline and a 300 px focal length a
        // quarter-pixel disparity error is z^2 / 240 m, 7 cm at 4 m, and stations inside the corridor see
        // surfaces that far.
        assert!(pct(0.9) < 0.08, "90th percentile {} m", pct(0.9));
        let text = std::fs::read_to_string(dir.join("images-plan.geojson")).unwrap();
        let plan = FloorPlan::from_geojson_str(&text).unwrap();
        let ground = plan.level(0).expect("the ground floor");
        assert!(ground.elevation.abs() < 0.1, "ground floor at {} m", ground.elevation);
        // Floor to ceiling, the one storey seen: 3 m floor to floor less the slab.
        assert!(
            (ground.height - (3.0 - stereo::interior::SLAB)).abs() < 0.1,
            "ground floor {} m high",
            ground.height
        );
    }
}
