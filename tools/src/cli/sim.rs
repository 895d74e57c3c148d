//! `lantern sim`: write the simulated building, walks, drift figures, pictures and scans to files.
//! Everything is computed by the pure `sim` crate; this file only parses arguments and writes.

use anyhow::Context;
use sim::building::office;
use sim::scan::{self, Scan, ScanConfig};
use sim::sensor::SensorModel;
use sim::walks::{TrueWalk, long_walk, short_walk};
use sim::{drift, files, render};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Write the simulated office building's floor plan (Lantern GeoJSON), or a generated one.
    Building {
        #[arg(long)]
        out: PathBuf,
        /// Generate a building from this seed instead of the office (docs/simulator.md, "Generated buildings").
        #[arg(long, value_name = "SEED")]
        generate: Option<u64>,
        /// The generator's settings family: tuning or test.
        #[arg(long, value_enum, default_value = "tuning")]
        family: Family,
        /// A fixed footprint instead of a drawn one.
        #[arg(long, value_enum)]
        shape: Option<ShapeArg>,
    },
    /// One sensor on one of the paper's walks: a walk file (NavShoe messages) and its ground truth.
    Walk {
        #[arg(long, value_enum)]
        walk: WalkName,
        #[arg(long, value_enum, default_value = "mtw")]
        sensor: Sensor,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The walk file (JSON Lines of NavShoe messages).
        #[arg(long)]
        out: PathBuf,
        /// The ground-truth file (JSON Lines of GTP visits).
        #[arg(long)]
        truth: Option<PathBuf>,
    },
    /// Drift of the sensor models on both walks: five mtw seeds and one mti600, as a Markdown table.
    Drift {
        /// mtw seeds 1..=N (the mti600 gets seed N + 1).
        #[arg(long, default_value_t = 5)]
        mtw_units: u64,
    },
    /// A synthetic indoor scan of the building: binary little-endian PLY (x y z float, red green blue uchar).
    Scan {
        #[arg(long, default_value_t = 2_000_000)]
        points: u64,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Range noise (standard deviation), metres.
        #[arg(long, default_value_t = 0.015)]
        noise: f64,
        /// Share of the open offices that are scanned.
        #[arg(long, default_value_t = 0.7)]
        coverage: f64,
    },
    /// PNG pictures: each level with both walks, and each walk's drifted paths.
    Picture {
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Family {
    Tuning,
    Test,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ShapeArg {
    Bar,
    L,
    U,
    Courtyard,
}

/// The generator settings of a family, seed and optional fixed shape.
pub fn generator_settings(family: Family, seed: u64, shape: Option<ShapeArg>) -> sim::generate::Settings {
    let mut s = match family {
        Family::Tuning => sim::generate::Settings::tuning(seed),
        Family::Test => sim::generate::Settings::test(seed),
    };
    s.shape = shape.map(|s| match s {
        ShapeArg::Bar => sim::generate::Shape::Bar,
        ShapeArg::L => sim::generate::Shape::L,
        ShapeArg::U => sim::generate::Shape::U,
        ShapeArg::Courtyard => sim::generate::Shape::Courtyard,
    });
    s
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum WalkName {
    Short,
    Long,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Sensor {
    Mtw,
    Mti600,
}

fn model(sensor: Sensor, seed: u64) -> SensorModel {
    match sensor {
        Sensor::Mtw => SensorModel::mtw(seed),
        Sensor::Mti600 => SensorModel::mti600(seed),
    }
}

fn walks() -> anyhow::Result<(floorplan::FloorPlan, TrueWalk, TrueWalk)> {
    let plan = office();
    let short = short_walk(&plan).context("routing the short walk")?;
    let long = long_walk(&plan).context("routing the long walk")?;
    Ok((plan, short, long))
}

/// Stream the scan into a PLY file: header, then one 15-byte record per point.
fn write_ply(path: &Path, scan: &Scan) -> anyhow::Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    let context = || format!("writing {}", path.display());
    w.write_all(scan::ply_header(scan.len()).as_bytes())
        .with_context(context)?;
    for p in scan.points() {
        w.write_all(&p.ply_record()).with_context(context)?;
    }
    w.flush().with_context(context)
}

fn write(path: &Path, bytes: impl AsRef<[u8]>) -> anyhow::Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

pub fn run(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Building {
            out,
            generate,
            family,
            shape,
        } => {
            let plan = match generate {
                Some(seed) => {
                    let b = sim::generate::generate(&generator_settings(family, seed, shape));
                    println!("{}", b.summary());
                    b.plan
                }
                None => office(),
            };
            write(&out, plan.to_geojson_string())?;
            println!(
                "wrote {} ({} levels, {} features)",
                out.display(),
                plan.levels.len(),
                plan.features.len()
            );
        }
        Command::Walk {
            walk,
            sensor,
            seed,
            out,
            truth,
        } => {
            let (_, short, long) = walks()?;
            let walk = match walk {
                WalkName::Short => short,
                WalkName::Long => long,
            };
            let m = model(sensor, seed);
            let messages = m.messages(&walk);
            write(&out, files::walk_to_string(&messages))?;
            if let Some(truth) = &truth {
                write(truth, files::truth_to_string(&walk.gtp_visits))?;
            }
            let d = drift::measure(&walk, &messages);
            let s = &walk.start;
            println!(
                "wrote {} ({} messages, {:.1} min, {:.0} m)",
                out.display(),
                messages.len(),
                d.minutes,
                d.distance_m
            );
            println!(
                "drift: {:.1} m at the end ({:.2} % of distance), max {:.1} m; heading {:+.1} deg ({:.2} deg/min)",
                d.final_error_m, d.final_error_pct, d.max_error_m, d.final_heading_deg, d.heading_deg_per_min
            );
            println!(
                "start: {:.3},{:.3},{:.3},{:.4} level {}",
                s.x, s.y, s.z, s.heading, s.level
            );
            println!(
                "  lantern track --walk {} --start {:.3},{:.3},{:.3},{:.4} --level {}",
                out.display(),
                s.x,
                s.y,
                s.z,
                s.heading,
                s.level
            );
        }
        Command::Drift { mtw_units } => {
            let (_, short, long) = walks()?;
            let units: Vec<SensorModel> = (1..=mtw_units)
                .map(SensorModel::mtw)
                .chain([SensorModel::mti600(mtw_units + 1)])
                .collect();
            print!("{}", drift::markdown_table(&[&short, &long], &units));
        }
        Command::Scan {
            points,
            out,
            seed,
            noise,
            coverage,
        } => {
            anyhow::ensure!((0.0..=0.1).contains(&noise), "--noise {noise}: expected 0 to 0.1 m");
            anyhow::ensure!(
                (0.0..=1.0).contains(&coverage),
                "--coverage {coverage}: expected 0 to 1"
            );
            let config = ScanConfig {
                points,
                seed,
                noise_m: noise,
                room_coverage: coverage,
                clutter: true,
            };
            let scan = Scan::new(&office(), config);
            write_ply(&out, &scan)?;
            println!(
                "wrote {} ({} points over {:.0} m2, {} rooms scanned)",
                out.display(),
                scan.len(),
                scan.area(),
                scan.scanned_rooms.len()
            );
        }
        Command::Picture { out } => {
            let (plan, short, long) = walks()?;
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            for level in plan.levels.iter().map(|l| l.level) {
                let path = out.join(format!("level_{level}.png"));
                write(&path, render::level_png(&plan, level, &[&short, &long])?)?;
                println!("wrote {}", path.display());
            }
            for walk in [&short, &long] {
                let sensors: Vec<(String, _)> = (1..=5)
                    .map(SensorModel::mtw)
                    .chain([SensorModel::mti600(6)])
                    .map(|m| (format!("{:?} seed {}", m.grade, m.seed), m.messages(walk)))
                    .collect();
                let path = out.join(format!("drift_{}.png", walk.name));
                write(&path, render::drift_png(&plan, walk, &sensors)?)?;
                println!("wrote {}", path.display());
            }
        }
    }
    Ok(())
}
