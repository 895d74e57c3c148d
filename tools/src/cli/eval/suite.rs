//! `lantern eval --suite N`: FootSLAM on N generated buildings (`sim::generate`) x the six
//! sensors (five `mtw`, one `mti600`, all with height errors) x filter seeds, with the known plan
//! prior (built as `lantern prior build` does) and without a prior. Every run starts (at the
//! entrance door, or outdoors with `--suite-start outdoor`) with a heading that is wrong by a
//! drawn error of up to 20 degrees and the configuration's start sigma,
//! and the filter knows the building's levels in both conditions (operators know floor heights
//! even without a walkable-area prior). One table per condition; `suite.json` holds the tables
//! and every run; PNGs show sensor 1's paths on each building's levels.
//!
//! Buildings are made first (their priors use all cores), then the runs go on two threads; each
//! run is single-threaded and deterministic, and results are kept in job order.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{Context, bail};
use footslam::{FilterFile, FootSlam, Levels, NavShoeMessage, PathPoint, PriorMap, StartPose};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use sim::evaluate::{Fix, accuracy, errors_at_gtps, fused_png};
use sim::generate::walk::{Start, walk};
use sim::suite::{Run, SuiteSet, SuiteTable, right_floor, start_heading_error};
use sim::walks::TrueWalk;

use super::Args;
use crate::cli::track::{filter_config, load_filter_file};

/// One generated building with its walk, sensors and prior.
struct Case {
    seed: u64,
    summary: String,
    plan: floorplan::FloorPlan,
    walk: TrueWalk,
    levels: Levels,
    prior: Option<Arc<PriorMap>>,
    sensors: Vec<(String, &'static str, Vec<NavShoeMessage>)>,
}

struct Job {
    case: usize,
    sensor: usize,
    seed: u64,
    condition: &'static str,
}

struct Outcome {
    run: Run,
    /// Without a prior: the same run measured in the start's frame (below).
    in_start_frame: Option<Run>,
    path: Vec<PathPoint>,
    /// With `--suite-trace`: the run's traced fixes.
    trace: Vec<super::suite_trace::Row>,
}

#[derive(Serialize)]
struct BuildingReport {
    seed: u64,
    summary: String,
    minutes: f64,
    distance_m: f64,
    gtp_visits: usize,
}

#[derive(Serialize)]
struct Report<'a> {
    set: SuiteSet,
    buildings: Vec<BuildingReport>,
    tables: &'a [SuiteTable],
    runs: Vec<&'a Run>,
}

/// The name of a condition in tables.
fn condition_name(condition: &str) -> &'static str {
    if condition == "plan" { "known plan" } else { "no prior" }
}

/// Without a prior nothing ties the walk to the building's axes: a start heading error (and the
/// start's heading spread, which the map learned on the walk cannot narrow) turns the whole walk
/// about its start. This condition measures the same runs after the one rotation about the start
/// that best fits each path to the truth (least squares over its fixes), the absolute trajectory
/// error of SLAM benchmarks with the start position held: what the shape of the walk is worth.
const IN_START_FRAME: &str = "no prior, in the start's frame";

/// `fixes` turned about `start` by the angle that best fits them to the truth at the same times.
fn turned_to_fit(fixes: &[Fix], walk: &TrueWalk, (x0, y0): (f64, f64)) -> Vec<Fix> {
    let (mut dot, mut cross) = (0.0, 0.0);
    for f in fixes {
        let Some(s) = walk.sample_at(f.t) else { continue };
        let (ax, ay) = (f.x - x0, f.y - y0);
        let (bx, by) = (s.x - x0, s.y - y0);
        dot += ax * bx + ay * by;
        cross += ax * by - ay * bx;
    }
    let (sin, cos) = cross.atan2(dot).sin_cos();
    fixes
        .iter()
        .map(|f| {
            let (dx, dy) = (f.x - x0, f.y - y0);
            Fix {
                x: x0 + cos * dx - sin * dy,
                y: y0 + sin * dx + cos * dy,
                ..*f
            }
        })
        .collect()
}

pub fn run(args: &Args, n: usize, set: SuiteSet) -> anyhow::Result<()> {
    if n == 0 || n > 1000 {
        bail!("--suite {n}: expected 1 to 1000 buildings");
    }
    if !(args.suite_minutes.is_finite() && (1.0..=120.0).contains(&args.suite_minutes)) {
        bail!("--suite-minutes {}: expected 1 to 120 minutes", args.suite_minutes);
    }
    if args.suite_seeds == 0 || args.suite_seeds > 100 {
        bail!("--suite-seeds {}: expected 1 to 100 filter seeds", args.suite_seeds);
    }
    let file = load_filter_file(args.config.as_deref())?;
    let start = match args.suite_start {
        super::SuiteStartArg::Door => Start::Door,
        super::SuiteStartArg::Outdoor => Start::Outdoor,
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let conditions: Vec<&'static str> = match args.suite_condition {
        _ if args.no_prior => vec!["none"],
        super::SuiteConditionArg::None => vec!["none"],
        super::SuiteConditionArg::Plan => vec!["plan"],
        super::SuiteConditionArg::Both => vec!["plan", "none"],
    };

    let bar = ProgressBar::new(n as u64);
    bar.set_style(
        ProgressStyle::with_template("buildings and priors {bar:30} {pos}/{len} {msg}").expect("static template"),
    );
    let mut cases = Vec::with_capacity(n);
    for i in 0..n {
        let (settings, mut walk_settings) = set.building(i, args.suite_minutes);
        walk_settings.start = start;
        let building = sim::generate::generate(&settings);
        bar.set_message(building.summary());
        let walk = walk(&building, &walk_settings);
        let levels =
            prior::plan_levels(&building.plan).with_context(|| format!("the levels of building {}", settings.seed))?;
        let prior = if conditions.contains(&"plan") {
            let map = prior::build_from_plan(&building.plan, &prior::PriorConfig::default(), &mut |_| {})
                .with_context(|| format!("building the prior of generated building {}", settings.seed))?;
            Some(Arc::new(map))
        } else {
            None
        };
        let sensors = set
            .sensors(i)
            .into_iter()
            .map(|(name, model)| {
                let grade = match model.grade {
                    sim::sensor::Grade::Mtw => "mtw",
                    sim::sensor::Grade::Mti600 => "mti600",
                };
                let messages = model.messages(&walk);
                (name, grade, messages)
            })
            .collect();
        cases.push(Case {
            seed: settings.seed,
            summary: building.summary(),
            plan: building.plan,
            walk,
            levels,
            prior,
            sensors,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();

    let mut jobs = Vec::new();
    for (case, c) in cases.iter().enumerate() {
        for sensor in 0..c.sensors.len() {
            for seed in args.table_seed..args.table_seed + args.suite_seeds {
                for &condition in &conditions {
                    jobs.push(Job {
                        case,
                        sensor,
                        seed,
                        condition,
                    });
                }
            }
        }
    }
    let bar = ProgressBar::new(jobs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("suite runs {bar:40} {pos}/{len} {elapsed} (eta {eta})").expect("static template"),
    );
    let outcomes = run_all(&jobs, |job| run_one(args, &file, &cases[job.case], job), &bar)?;
    bar.finish_and_clear();

    let particles = filter_config(&file, "mtw", "none", args.particles, 1)?.particles;
    let runs: Vec<Run> = outcomes
        .iter()
        .flat_map(|o| std::iter::once(o.run.clone()).chain(o.in_start_frame.clone()))
        .collect();
    let tables: Vec<SuiteTable> = conditions
        .iter()
        .map(|c| condition_name(c))
        .chain(conditions.contains(&"none").then_some(IN_START_FRAME))
        .map(|c| SuiteTable::new(c, set, n, particles, args.suite_minutes, &runs).started(start))
        .collect();
    for t in &tables {
        println!("{}", t.to_markdown());
    }

    // Pictures: sensor 1 at the first seed, each condition, every level of every building.
    for (k, job) in jobs.iter().enumerate() {
        if job.sensor != 0 || job.seed != args.table_seed {
            continue;
        }
        let c = &cases[job.case];
        let fused: Vec<(f64, f64, i32)> = outcomes[k].path.iter().map(|p| (p.x, p.y, p.level)).collect();
        for l in &c.plan.levels {
            let title = format!(
                "building {} ({}), sensor {}, {}, non-real-time",
                c.seed,
                c.summary,
                c.sensors[0].0,
                condition_name(job.condition)
            );
            let png = fused_png(&c.plan, &c.walk, l.level, &c.sensors[0].2, &fused, &title)?;
            let path = args
                .out
                .join(format!("suite_{}_{}_level{}.png", c.seed, job.condition, l.level));
            std::fs::write(&path, png).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    let report = Report {
        set,
        buildings: cases
            .iter()
            .map(|c| BuildingReport {
                seed: c.seed,
                summary: c.summary.clone(),
                minutes: c.walk.duration() / 60.0,
                distance_m: c.walk.distance(),
                gtp_visits: c.walk.gtp_visits.len(),
            })
            .collect(),
        tables: &tables,
        runs: runs.iter().collect(),
    };
    if let Some(file) = &args.suite_trace {
        let mut out = std::io::BufWriter::new(
            std::fs::File::create(file).with_context(|| format!("creating {}", file.display()))?,
        );
        for (k, o) in outcomes.iter().enumerate() {
            super::suite_trace::write(&mut out, k == 0, (&o.run, &o.trace))
                .with_context(|| format!("writing {}", file.display()))?;
        }
    }
    let json = args.out.join("suite.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", json.display()))?;
    eprintln!("wrote {} and the pictures in {}", json.display(), args.out.display());
    Ok(())
}

/// Runs the jobs on two threads; outcomes in job order.
fn run_all(
    jobs: &[Job],
    one: impl Fn(&Job) -> anyhow::Result<Outcome> + Sync,
    bar: &ProgressBar,
) -> anyhow::Result<Vec<Outcome>> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<anyhow::Result<Outcome>>>> = Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { break };
                    let outcome = one(job);
                    results.lock().expect("no worker panics holding the lock")[i] = Some(outcome);
                    bar.inc(1);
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

fn run_one(args: &Args, file: &FilterFile, case: &Case, job: &Job) -> anyhow::Result<Outcome> {
    let (name, grade, messages) = &case.sensors[job.sensor];
    let config = filter_config(file, grade, job.condition, args.particles, job.seed)?;
    let error = start_heading_error(case.seed, job.sensor, job.seed);
    let s = &case.walk.start;
    let start = StartPose {
        x: s.x,
        y: s.y,
        z: s.z,
        heading: s.heading + error,
        level: s.level,
        sigma_xy: config.start_sigma_xy,
        sigma_heading: config.start_sigma_heading,
    };
    let prior = if job.condition == "plan" {
        case.prior.clone()
    } else {
        None
    };
    let mut slam = FootSlam::new(config, start, prior).with_levels(case.levels.clone());
    let mut realtime = Vec::with_capacity(messages.len());
    let mut reported = Vec::with_capacity(messages.len());
    let mut tracer = args
        .suite_trace
        .is_some()
        .then(|| super::suite_trace::Tracer::new(&case.plan, &case.walk));
    let dt = match messages.as_slice() {
        [a, b, ..] => b.t - a.t,
        _ => 1.0,
    };
    for m in messages {
        if let Ok(e) = slam.update(m) {
            if let Some(tracer) = tracer.as_mut() {
                tracer.fix(&slam, &e, dt);
            }
            realtime.push(Fix {
                t: e.t,
                x: e.x,
                y: e.y,
                z: e.z,
            });
            reported.push((e.t, e.level));
        }
    }
    let path = slam.path();
    if let Some(tracer) = tracer.as_mut() {
        tracer.finish(&path);
    }
    let smoothed: Vec<Fix> = path
        .iter()
        .map(|p| Fix {
            t: p.t,
            x: p.x,
            y: p.y,
            z: p.z,
        })
        .collect();
    let (right, fixes) = right_floor(&case.walk, &case.levels, &reported);
    let run = Run {
        building: case.seed,
        sensor: name.clone(),
        filter_seed: job.seed,
        condition: condition_name(job.condition).into(),
        start_error_deg: error.to_degrees(),
        realtime: accuracy(&errors_at_gtps(&case.walk.gtp_visits, &realtime)),
        non_realtime: accuracy(&errors_at_gtps(&case.walk.gtp_visits, &smoothed)),
        right_floor: right,
        fixes,
    };
    let in_start_frame = (job.condition == "none").then(|| {
        let turn = |fixes: &[Fix]| turned_to_fit(fixes, &case.walk, (s.x, s.y));
        Run {
            condition: IN_START_FRAME.into(),
            realtime: accuracy(&errors_at_gtps(&case.walk.gtp_visits, &turn(&realtime))),
            non_realtime: accuracy(&errors_at_gtps(&case.walk.gtp_visits, &turn(&smoothed))),
            ..run.clone()
        }
    });
    Ok(Outcome {
        run,
        in_start_frame,
        path,
        trace: tracer.map(|t| t.rows).unwrap_or_default(),
    })
}
