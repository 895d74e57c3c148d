//! `lantern reconstruct`: a point cloud (and the operator's doors and stairs) to a Lantern
//! GeoJSON floor plan, a PNG per level beside it, and with `--reference` the quality report.

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use pointcloud::{PointSource, ReadOptions, UpAxis};
use reconstruct::{Config, OperatorInput, quality};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The point cloud: .las, .laz, .ply (ascii or binary), .e57, .xyz/.pts/.txt.
    #[arg(long)]
    cloud: PathBuf,
    /// Doors (points) and stairs (polygons) given by the operator, JSON (docs/formats.md).
    #[arg(long)]
    doors: Option<PathBuf>,
    /// A reference plan to measure the reconstruction against.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// The floor plan to write (Lantern GeoJSON); the PNGs go beside it as PLAN-level-N.png.
    #[arg(long)]
    out: PathBuf,
    /// Units of the cloud: m, cm, mm, ft or in.
    #[arg(long, default_value = "m")]
    units: String,
    /// The cloud's up axis: x, y, z, -x, -y or -z (write `--up=-z`).
    #[arg(long, default_value = "z", allow_hyphen_values = true)]
    up: UpAxis,
    /// Plan grid cell, metres.
    #[arg(long, default_value_t = 0.1)]
    cell: f64,
    /// Number of the lowest level found (-1 when the scan starts in a basement).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    first_level: i32,
    /// Write the quality report as JSON here (with --reference).
    #[arg(long)]
    quality_out: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scale = ReadOptions::scale_of_unit(&args.units).map_err(anyhow::Error::msg)?;
    let options = ReadOptions {
        scale,
        up: args.up,
        ..ReadOptions::default()
    };
    let mut cloud = pointcloud::open(&args.cloud, &options)?;
    let operator = match &args.doors {
        Some(p) => OperatorInput::read(p).map_err(anyhow::Error::msg)?,
        None => OperatorInput::default(),
    };
    let cfg = Config {
        cell: args.cell,
        first_level: args.first_level,
        ..Config::default()
    };
    let total = cloud.header().point_count.unwrap_or(0);
    let bar = progress_bar(total);
    let rec = reconstruct::reconstruct(&mut cloud, &cfg, &operator, &mut |stage, n| {
        bar.set_message(format!("{stage:?}"));
        bar.set_position(n);
    })?;
    bar.finish_and_clear();
    for w in &rec.warnings {
        eprintln!("warning: {w}");
    }
    std::fs::write(&args.out, rec.plan.to_geojson_string())
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "{} points -> {} levels, written to {}",
        rec.points,
        rec.levels.len(),
        args.out.display()
    );
    for level in &rec.levels {
        let png = args.out.with_extension(format!("level-{}.png", level.level));
        std::fs::write(&png, reconstruct::render::level_png(level, 1200)?)
            .with_context(|| format!("writing {}", png.display()))?;
        println!(
            "level {}: floor {:.2} m, ceiling {:.2} m, {} walls, {} doors, {} stairs up -> {}",
            level.level,
            level.span.floor,
            level.span.ceiling,
            level.walls.len(),
            level.doors.len(),
            level.stairs.len(),
            png.display()
        );
        for w in &level.walls {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let angle = dy.atan2(dx).to_degrees().rem_euclid(180.0);
            println!(
                "  wall ({:7.2}, {:7.2}) -> ({:7.2}, {:7.2})  length {:5.2} m  angle {:6.1} deg",
                w[0][0],
                w[0][1],
                w[1][0],
                w[1][1],
                dx.hypot(dy),
                angle
            );
        }
    }
    if let Some(reference) = &args.reference {
        let text = std::fs::read_to_string(reference).with_context(|| format!("reading {}", reference.display()))?;
        let reference_plan = floorplan::FloorPlan::from_geojson_str(&text)
            .with_context(|| format!("reading {}", reference.display()))?;
        let q = quality::evaluate(&rec.plan, &reference_plan);
        print_quality(&q);
        if let Some(path) = &args.quality_out {
            std::fs::write(path, serde_json::to_string_pretty(&q)?)
                .with_context(|| format!("writing {}", path.display()))?;
        }
    }
    Ok(())
}

fn progress_bar(total: u64) -> ProgressBar {
    let bar = ProgressBar::new(total.max(1));
    let style = ProgressStyle::with_template("{msg:>7} [{bar:40}] {pos}/{len} points").map(|s| s.progress_chars("=> "));
    if let Ok(style) = style {
        bar.set_style(style);
    }
    bar
}

fn print_quality(q: &quality::Quality) {
    println!(
        "quality (10 cm buffer): level  completeness  (no glass)  correctness  accuracy  corners A B C D  doors found/missed/false"
    );
    let rows = q
        .levels
        .iter()
        .map(|l| (l.reference_level.to_string(), l))
        .collect::<Vec<_>>();
    let s = q.summary();
    for (name, l) in rows
        .iter()
        .map(|(n, l)| (n.clone(), *l))
        .chain([("all".to_string(), &s)])
    {
        println!(
            "  {:>5}  {:6.1} %  {:6.1} %  {:6.1} %  {:5.3} m  {:.2} {:.2} {:.2} {:.2} m  {}/{}/{} of {}",
            name,
            100.0 * l.completeness,
            100.0 * l.completeness_without_glass,
            100.0 * l.correctness,
            l.accuracy_median,
            l.corners[0],
            l.corners[1],
            l.corners[2],
            l.corners[3],
            l.doors_found,
            l.doors_missed,
            l.doors_false,
            l.doors_reference
        );
    }
}
