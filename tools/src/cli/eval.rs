//! `lantern eval`: the paper's accuracy tables (Tables 2 and 3) on the simulated office, or with
//! `--suite N` the evaluation suite on generated buildings ([`suite`]).
//!
//! For each walk: six sensors (five `mtw` units, seeds 1-5, and one `mti600`, seed 6, as in the
//! paper) run through FootSLAM with each prior kind; the error at every GTP visit gives each cell's
//! mean and max. Columns: no prior in real time and non-real time, the known floor plan (real
//! time), the scan prior (real time: the building's synthetic scan reconstructed into a plan,
//! [`scan_prior`]) and a map learned from the `mti600` sensor's no-prior run (real time).
//! Convergence: the first and the last sensor over `--seeds` filter seeds, with no prior, the
//! known plan and the scan prior (the first seed is the table's own run: seed 1, or
//! `--table-seed`). Independent runs go on two threads; each run is single-threaded and
//! deterministic.

mod cloud_prior;
mod images_prior;
mod scan_prior;
mod suite;
mod suite_trace;

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{Context, bail};
use footslam::{FilterFile, FootSlam, NavShoeMessage, PathPoint, PriorMap, StartPose};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use sim::evaluate::{Accuracy, Convergence, Fix, Row, Table, accuracy, errors_at_gtps, fused_png};
use sim::sensor::SensorModel;
use sim::walks::TrueWalk;

use super::track::{filter_config, load_filter_file};

#[derive(clap::Args)]
pub struct Args {
    /// Which walk: short, long or all.
    #[arg(long, default_value = "all")]
    walk: String,
    #[command(flatten)]
    particles: super::track::ParticleArgs,
    /// Filter seeds for the convergence test (0 skips it).
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Filter seed of the table's runs; the convergence test takes the next `--seeds` - 1 after it.
    #[arg(long, default_value_t = 1)]
    table_seed: u64,
    /// Skip the known-plan, scan-prior and learned-map columns.
    #[arg(long)]
    no_prior: bool,
    /// Add the images column: stereo pairs rendered along the long walk -> `lantern stereo --sequence` ->
    /// reconstruction -> prior ([`images_prior`]).
    #[arg(long, conflicts_with = "no_prior")]
    images: bool,
    /// Metres of walked path between two stations of the stereo rig (`--images`).
    #[arg(long, default_value_t = images_prior::Capture::default().every_m)]
    images_every: f64,
    /// At most this many stations, the walk's first ones (`--images`; 0: all).
    #[arg(long, default_value_t = 0)]
    images_stations: usize,
    /// Filter configuration file replacing the built-in config/filter.toml.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output folder for eval.json and the pictures.
    #[arg(long, default_value = "eval-out")]
    out: PathBuf,
    /// Also write a Rerun recording of each table run (at the table seed) into this folder (docs/formats.md "Rerun").
    #[arg(long, value_name = "DIR")]
    rerun: Option<PathBuf>,
    #[command(flatten)]
    recording: super::recording::RecordingArgs,
    /// Run the evaluation suite on N generated buildings instead of the paper's tables
    /// (docs/footslam.md, "Evaluation suite").
    #[arg(long, value_name = "N")]
    suite: Option<usize>,
    /// The suite's buildings: `test` (the reported set) or `tuning` (the set to tune on).
    #[arg(long, value_enum, default_value = "test")]
    suite_set: SuiteSetArg,
    /// Filter seeds per building and sensor in the suite, from `--table-seed`.
    #[arg(long, default_value_t = 1)]
    suite_seeds: u64,
    /// Planned length of each suite walk, minutes.
    #[arg(long, default_value_t = 10.0)]
    suite_minutes: f64,
    /// Where the suite's walks begin: `door` (the unit started at the entrance door, where a
    /// responder without GNSS can be placed on the plan) or `outdoor` (8-16 m before it, the
    /// paper's GNSS start).
    #[arg(long, value_enum, default_value = "door")]
    suite_start: SuiteStartArg,
    /// The suite's conditions: `both`, `plan` (the known plan only) or `none` (no prior only, as
    /// `--no-prior`).
    #[arg(long, value_enum, default_value = "both")]
    suite_condition: SuiteConditionArg,
    /// Write where the suite's error comes from into this CSV (docs/formats.md "suite trace").
    #[arg(long, value_name = "FILE")]
    suite_trace: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SuiteConditionArg {
    Both,
    Plan,
    None,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SuiteSetArg {
    Tuning,
    Test,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SuiteStartArg {
    Door,
    Outdoor,
}

/// A run converged when its non-real-time path is within these at the GTPs (docs/footslam.md).
const CONVERGED_MEAN: f64 = 2.0;
const CONVERGED_MAX: f64 = 5.0;

struct Sensor {
    name: String,
    grade: &'static str,
    messages: Vec<NavShoeMessage>,
}

/// What one filter run leaves behind.
struct Outcome {
    realtime: Vec<Fix>,
    path: Vec<PathPoint>,
    learned: Option<PriorMap>,
}

/// The priors of the table's columns (None: column skipped).
struct Priors<'a> {
    plan: Option<Arc<PriorMap>>,
    scan: Option<Arc<PriorMap>>,
    /// The reconstructed plan the scan prior came from, for its pictures.
    scan_plan: Option<&'a floorplan::FloorPlan>,
    images: Option<Arc<PriorMap>>,
}

impl Priors<'_> {
    fn for_kind(&self, prior: &str) -> Option<Arc<PriorMap>> {
        match prior {
            "plan" => self.plan.clone(),
            "scan" => self.scan.clone(),
            "images" => self.images.clone(),
            _ => None,
        }
    }
}

/// One filter run to do.
struct Job {
    sensor: usize,
    prior: &'static str,
    seed: u64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(n) = args.suite {
        let set = match args.suite_set {
            SuiteSetArg::Tuning => sim::suite::SuiteSet::Tuning,
            SuiteSetArg::Test => sim::suite::SuiteSet::Test,
        };
        return suite::run(&args, n, set);
    }
    let walks: &[&str] = match args.walk.as_str() {
        "short" => &["short"],
        "long" => &["long"],
        "all" => &["short", "long"],
        other => bail!("--walk must be short, long or all, not `{other}`"),
    };
    let file = load_filter_file(args.config.as_deref())?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    if let Some(dir) = &args.rerun {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let plan = sim::building::office();
    let plan_prior = if args.no_prior {
        None
    } else {
        eprintln!("building the known-plan prior ...");
        let map = prior::build_from_plan(&plan, &prior::PriorConfig::default(), &mut |_| {})?;
        Some(Arc::new(map))
    };
    let scan = if args.no_prior {
        None
    } else {
        eprintln!("scanning the simulated building, reconstructing its plan and building the scan prior ...");
        let scan = scan_prior::build(&plan, &args.out)?;
        let (r, p) = (&scan.report, &scan.report.plan);
        eprintln!(
            "scan prior: {} points -> {} levels, {} walls, {} doors, {} stairs ({:.1} s); prior {:.1} s",
            r.points, p.levels, p.walls, p.doors, p.stairs, r.seconds_scan_and_reconstruct, r.seconds_prior
        );
        Some(scan)
    };
    let images = if args.images {
        eprintln!(
            "rendering stereo pairs along the long walk, matching, reconstructing and building the images prior ..."
        );
        let capture = images_prior::Capture {
            every_m: args.images_every,
            max_stations: args.images_stations,
            ..images_prior::Capture::default()
        };
        let built = images_prior::build(&plan, &sim::walks::long_walk(&plan)?, &capture, &args.out)?;
        let r = &built.report;
        eprintln!(
            "images prior: {} pairs at {} stations -> {} points -> {} levels, {} walls, {} doors ({:.0} s render, {:.0} s stereo, {:.0} s reconstruction); prior {:.1} s",
            r.pairs,
            r.stations,
            r.points,
            r.plan.levels,
            r.plan.walls,
            r.plan.doors,
            r.seconds_render,
            r.seconds_stereo,
            r.seconds_reconstruct,
            r.seconds_prior
        );
        Some(Arc::new(built.map))
    } else {
        None
    };
    let priors = Priors {
        plan: plan_prior,
        scan: scan.as_ref().map(|s| Arc::new(s.map.clone())),
        scan_plan: scan.as_ref().map(|s| &s.plan),
        images,
    };
    let mut tables = Vec::new();
    for name in walks {
        let walk = if *name == "short" {
            sim::walks::short_walk(&plan)?
        } else {
            sim::walks::long_walk(&plan)?
        };
        let table = evaluate_walk(&args, &file, &plan, &walk, &priors)?;
        println!("{}", table.to_markdown());
        tables.push(table);
    }
    let json = args.out.join("eval.json");
    std::fs::write(&json, serde_json::to_string_pretty(&tables)?)
        .with_context(|| format!("writing {}", json.display()))?;
    eprintln!("wrote {} and the pictures in {}", json.display(), args.out.display());
    Ok(())
}

fn evaluate_walk(
    args: &Args,
    file: &FilterFile,
    plan: &floorplan::FloorPlan,
    walk: &TrueWalk,
    priors: &Priors,
) -> anyhow::Result<Table> {
    let mut sensors: Vec<Sensor> = (1..=5)
        .map(|seed| Sensor {
            name: format!("{seed} (mtw)"),
            grade: "mtw",
            messages: SensorModel::mtw(seed).messages(walk),
        })
        .collect();
    sensors.push(Sensor {
        name: "6 (mti600)".into(),
        grade: "mti600",
        messages: SensorModel::mti600(6).messages(walk),
    });
    let start = walk.start.exact();
    let bars = MultiProgress::new();
    let runner = Runner {
        args,
        file,
        sensors: &sensors,
        start: &start,
        walk,
        bars: &bars,
    };

    // Stage 1: no prior, the known plan and the scan prior, every sensor, the table's seed.
    let table_seed = args.table_seed;
    let kinds: Vec<&'static str> = ["none", "plan", "scan", "images"]
        .into_iter()
        .filter(|k| *k == "none" || priors.for_kind(k).is_some())
        .collect();
    let jobs: Vec<Job> = kinds
        .iter()
        .flat_map(|&prior| {
            (0..sensors.len()).map(move |sensor| Job {
                sensor,
                prior,
                seed: table_seed,
            })
        })
        .collect();
    let outcomes = runner.run_all(&jobs, |job| priors.for_kind(job.prior))?;
    let stage1 = |prior: &str, sensor: usize| {
        let k = kinds.iter().position(|k| *k == prior).expect("a stage-1 kind");
        &outcomes[k * sensors.len() + sensor]
    };
    // Stage 2: the map learned by the mti600 without prior, as a prior for every sensor.
    let mti600 = sensors.len() - 1;
    let learned = stage1("none", mti600).learned.clone().map(Arc::new);
    let learned_jobs: Vec<Job> = match (&priors.plan, &learned) {
        (Some(_), Some(_)) => (0..sensors.len())
            .map(|sensor| Job {
                sensor,
                prior: "learned",
                seed: table_seed,
            })
            .collect(),
        _ => Vec::new(),
    };
    let learned_outcomes = runner.run_all(&learned_jobs, |_| learned.clone())?;

    let cell = |o: &Outcome, realtime: bool| {
        let fixes = if realtime {
            o.realtime.clone()
        } else {
            path_fixes(&o.path)
        };
        accuracy(&errors_at_gtps(&walk.gtp_visits, &fixes))
    };
    let mut columns = vec!["no prior RT".to_string(), "no prior non-RT".to_string()];
    if priors.plan.is_some() {
        columns.push("known plan RT".into());
    }
    if priors.scan.is_some() {
        columns.push("scan prior RT".into());
    }
    if priors.images.is_some() {
        columns.push("images prior RT".into());
    }
    if !learned_jobs.is_empty() {
        columns.push("learned (mti600) RT".into());
    }
    let rows: Vec<Row> = (0..sensors.len())
        .map(|i| {
            let mut cells: Vec<Option<Accuracy>> = vec![cell(stage1("none", i), true), cell(stage1("none", i), false)];
            for kind in kinds.iter().filter(|k| **k != "none") {
                cells.push(cell(stage1(kind, i), true));
            }
            if !learned_jobs.is_empty() {
                cells.push(cell(&learned_outcomes[i], true));
            }
            Row {
                sensor: sensors[i].name.clone(),
                cells,
            }
        })
        .collect();
    let particles = filter_config(file, "mtw", "none", args.particles, 1)?.particles;
    let mut table = Table::new(walk, particles, columns, rows);
    table.table_seed = table_seed;

    // Convergence: the first and the last sensor, K seeds, each stage-1 kind; the first seed is
    // the table's own run (the same configuration and seed give the same run).
    if args.seeds > 0 {
        let cases: Vec<(&'static str, usize)> = kinds.iter().flat_map(|&prior| [(prior, 0), (prior, mti600)]).collect();
        let seed_jobs: Vec<Job> = cases
            .iter()
            .flat_map(|&(prior, sensor)| {
                (table_seed + 1..table_seed + args.seeds).map(move |seed| Job { sensor, prior, seed })
            })
            .collect();
        let seed_outcomes = runner.run_all(&seed_jobs, |job| priors.for_kind(job.prior))?;
        let per_case = args.seeds as usize - 1;
        for (k, &(prior, sensor)) in cases.iter().enumerate() {
            let chunk = &seed_outcomes[k * per_case..(k + 1) * per_case];
            let results: Vec<Accuracy> = std::iter::once(stage1(prior, sensor))
                .chain(chunk)
                .filter_map(|o| cell(o, false))
                .collect();
            let column = match prior {
                "none" => "no prior",
                "plan" => "known plan",
                _ => "scan prior",
            };
            table.convergence.push(Convergence {
                sensor: sensors[sensor].name.clone(),
                column: column.into(),
                seeds: args.seeds as usize,
                converged: results
                    .iter()
                    .filter(|a| a.mean <= CONVERGED_MEAN && a.max <= CONVERGED_MAX)
                    .count(),
                mean_errors: results.iter().map(|a| a.mean).collect(),
            });
        }
    }

    // Pictures: sensor 1 without prior, non-real-time path, per level.
    let fused: Vec<(f64, f64, i32)> = stage1("none", 0).path.iter().map(|p| (p.x, p.y, p.level)).collect();
    let levels: std::collections::BTreeSet<i32> = walk.samples.iter().map(|s| s.level).collect();
    for level in levels {
        let title = format!(
            "{} walk, sensor {}, no prior, non-real-time",
            walk.name, sensors[0].name
        );
        let png = fused_png(plan, walk, level, &sensors[0].messages, &fused, &title)?;
        let path = args.out.join(format!("{}_level{level}.png", walk.name));
        std::fs::write(&path, png).with_context(|| format!("writing {}", path.display()))?;
        // The scan prior's run of the same sensor, over the reconstructed plan it came from.
        if let Some(scan_plan) = priors.scan_plan {
            let fused: Vec<(f64, f64, i32)> = stage1("scan", 0).path.iter().map(|p| (p.x, p.y, p.level)).collect();
            let title = format!(
                "{} walk, sensor {}, scan prior, non-real-time, reconstructed plan",
                walk.name, sensors[0].name
            );
            let png = fused_png(scan_plan, walk, level, &sensors[0].messages, &fused, &title)?;
            let path = args.out.join(format!("{}_scan_level{level}.png", walk.name));
            std::fs::write(&path, png).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    Ok(table)
}

fn path_fixes(path: &[PathPoint]) -> Vec<Fix> {
    path.iter()
        .map(|p| Fix {
            t: p.t,
            x: p.x,
            y: p.y,
            z: p.z,
        })
        .collect()
}

struct Runner<'a> {
    args: &'a Args,
    file: &'a FilterFile,
    sensors: &'a [Sensor],
    start: &'a StartPose,
    walk: &'a TrueWalk,
    bars: &'a MultiProgress,
}

impl Runner<'_> {
    /// Runs the jobs on two threads; outcomes in job order.
    fn run_all(
        &self,
        jobs: &[Job],
        prior_for: impl Fn(&Job) -> Option<Arc<PriorMap>> + Sync,
    ) -> anyhow::Result<Vec<Outcome>> {
        let next = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<anyhow::Result<Outcome>>>> = Mutex::new((0..jobs.len()).map(|_| None).collect());
        std::thread::scope(|scope| {
            for _ in 0..2 {
                scope.spawn(|| {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(job) = jobs.get(i) else { break };
                        let outcome = self.run_one(job, prior_for(job));
                        results.lock().expect("no worker panics holding the lock")[i] = Some(outcome);
                    }
                });
            }
        });
        results
            .into_inner()
            .expect("workers finished")
            .into_iter()
            .map(|r| r.expect("every job ran"))
            .collect()
    }

    fn run_one(&self, job: &Job, prior: Option<Arc<PriorMap>>) -> anyhow::Result<Outcome> {
        let sensor = &self.sensors[job.sensor];
        // A plan reconstructed from images is a reconstructed plan: the scan profile.
        let profile = if job.prior == "images" { "scan" } else { job.prior };
        let config = filter_config(self.file, sensor.grade, profile, self.args.particles, job.seed)?;
        let bar = self.bars.add(ProgressBar::new(sensor.messages.len() as u64));
        bar.set_style(ProgressStyle::with_template("{prefix:40} {bar:30} {pos}/{len}").expect("static template"));
        bar.set_prefix(format!(
            "{} sensor {} {} seed {}",
            self.walk.name, sensor.name, job.prior, job.seed
        ));
        let recorded_prior = prior.clone();
        let mut slam = FootSlam::new(config, self.start.clone(), prior);
        let run = super::recording::EvalRun {
            walk: self.walk,
            sensor: &sensor.name,
            prior: job.prior,
            seed: job.seed,
        };
        let mut recorder = run.open(
            self.args.rerun.as_deref(),
            &self.args.recording,
            &slam,
            self.start,
            recorded_prior,
        )?;
        let mut realtime = Vec::with_capacity(sensor.messages.len());
        for (i, m) in sensor.messages.iter().enumerate() {
            let result = slam.update(m);
            if let Some(r) = &mut recorder {
                r.message(&slam, m, &result)?;
            }
            if let Ok(e) = result {
                realtime.push(Fix {
                    t: e.t,
                    x: e.x,
                    y: e.y,
                    z: e.z,
                });
            }
            if i % 50 == 0 {
                bar.set_position(i as u64);
            }
        }
        bar.finish_and_clear();
        if let Some(r) = recorder {
            let stamps: Vec<(u64, f64)> = slam.path().iter().map(|p| (p.seq, p.t)).collect();
            r.finish(&slam, &errors_at_gtps(&self.walk.gtp_visits, &realtime), &stamps)?;
        }
        let learned = (job.prior == "none").then(|| slam.learned_map());
        Ok(Outcome {
            realtime,
            path: slam.path(),
            learned,
        })
    }
}
