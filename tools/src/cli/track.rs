//! `lantern track`: FootSLAM over a recorded walk file.
//!
//! Reads a walk file (JSON Lines of NavShoe messages, docs/formats.md "Walk file"), fuses every
//! message, writes one `estimate` line per fused message and then the non-real-time path as
//! `path` lines (docs/formats.md "Track output"), and prints a summary on stderr.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, bail};
use footslam::{FilterConfig, FilterFile, FootSlam, InputError, NavShoeMessage, StartPose};
use indicatif::{ProgressBar, ProgressStyle};
use sim::evaluate::{Fix, errors_at_gtps};

use super::recording::{self, RecordingArgs};

#[derive(clap::Args)]
pub struct Args {
    /// Walk file: JSON Lines of {seq, t, x, y, z, heading, stairs}.
    #[arg(long)]
    walk: PathBuf,
    /// Known start pose in the building frame: x,y,z,heading (metres, radians).
    #[arg(long, value_parser = parse_start, allow_hyphen_values = true)]
    start: [f64; 4],
    /// Level of the start pose.
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    level: i32,
    /// Start uncertainty: XY,HEADING (metres on each horizontal axis, radians; one sigma). Without
    /// it, the configuration's `start_sigma_xy` and `start_sigma_heading` (config/filter.toml: 0.5 m
    /// and 15 degrees, a unit aligned by hand at a door); `--start-sigma 0,0` for an exactly known
    /// start.
    #[arg(long, value_name = "XY,HEADING", value_parser = parse_start_sigma, allow_hyphen_values = true)]
    start_sigma: Option<[f64; 2]>,
    /// Prior map file (from `lantern prior build`).
    #[arg(long)]
    prior: Option<PathBuf>,
    /// Prior kind for the profile when --prior is given: plan, scan or learned.
    #[arg(long, default_value = "plan")]
    prior_kind: String,
    #[command(flatten)]
    particles: ParticleArgs,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sensor grade: mtw or mti600 (selects sigma_heading, sigma_scale, PMWF).
    #[arg(long, default_value = "mtw")]
    grade: String,
    /// Filter configuration file replacing the built-in config/filter.toml.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Skip lines that do not parse (reported with their line number) instead of failing.
    #[arg(long)]
    skip_bad_lines: bool,
    /// Output: JSON Lines of estimates, then the path.
    #[arg(long)]
    out: PathBuf,
    /// Also write a Rerun recording of the run (a build with `--features rerun`; docs/formats.md "Rerun").
    #[arg(long, value_name = "OUT.rrd")]
    rerun: Option<PathBuf>,
    #[command(flatten)]
    recording: RecordingArgs,
    /// Floor plan (Lantern GeoJSON) drawn in the Rerun recording: walls, doors, stairs, GTPs.
    #[arg(long, value_name = "PLAN.geojson", requires = "rerun")]
    rerun_plan: Option<PathBuf>,
    /// Ground-truth file (GTP visits, from `lantern sim walk --truth`): the GTPs and the real-time
    /// error at each visit in the Rerun recording.
    #[arg(long, value_name = "TRUTH.jsonl", requires = "rerun")]
    rerun_truth: Option<PathBuf>,
}

/// How many particles: a fixed count, or the bounds of the adaptive one (KLD-sampling).
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct ParticleArgs {
    /// A fixed number of particles. Without it (and without `particles` in the configuration) the
    /// count follows the cloud between --particles-min and --particles-max.
    #[arg(long, value_parser = parse_count)]
    pub particles: Option<usize>,
    /// Floor of the adaptive count (configuration `particles_min`: 1,000).
    #[arg(long, conflicts_with = "particles", value_parser = parse_count)]
    pub particles_min: Option<usize>,
    /// Ceiling of the adaptive count (configuration `particles_max`: 50,000).
    #[arg(long, conflicts_with = "particles", value_parser = parse_count)]
    pub particles_max: Option<usize>,
}

impl ParticleArgs {
    /// The flags over the configuration: --particles fixes the count; either bound makes it
    /// adaptive even where the configuration fixes it.
    pub fn apply(&self, config: &mut FilterConfig) {
        if let Some(n) = self.particles {
            config.particles = n;
        }
        if self.particles_min.is_some() || self.particles_max.is_some() {
            config.particles = 0;
        }
        if let Some(n) = self.particles_min {
            config.particles_min = n;
        }
        if let Some(n) = self.particles_max {
            config.particles_max = n;
        }
    }
}

fn parse_count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("`{s}` is not a number of particles: {e}")),
    }
}

fn parse_start(s: &str) -> Result<[f64; 4], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 4 {
        return Err(format!("expected x,y,z,heading (4 numbers), got {} parts", parts.len()));
    }
    let mut out = [0.0f64; 4];
    for (i, (p, name)) in parts.iter().zip(["x", "y", "z", "heading"]).enumerate() {
        out[i] = p.trim().parse().map_err(|e| format!("start {name} `{p}`: {e}"))?;
        if !out[i].is_finite() {
            return Err(format!("start {name} is not finite"));
        }
    }
    Ok(out)
}

fn parse_start_sigma(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 2 {
        return Err(format!(
            "expected XY,HEADING (2 numbers: metres, radians), got {} parts",
            parts.len()
        ));
    }
    let mut out = [0.0f64; 2];
    for (i, (p, name)) in parts.iter().zip(["XY", "HEADING"]).enumerate() {
        out[i] = p
            .trim()
            .parse()
            .map_err(|e| format!("start sigma {name} `{}`: {e}", p.trim()))?;
        if !(out[i].is_finite() && out[i] >= 0.0) {
            return Err(format!(
                "start sigma {name} = {} must be a finite number of at least 0",
                p.trim()
            ));
        }
    }
    Ok(out)
}

/// The filter file: `path` if given, else the built-in one.
pub fn load_filter_file(path: Option<&Path>) -> anyhow::Result<FilterFile> {
    let Some(p) = path else {
        return lantern_server::config::builtin_filter_file();
    };
    let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
    toml::from_str(&text).with_context(|| format!("parsing {}", p.display()))
}

/// The configuration for a grade and prior kind, with optional overrides, checked.
pub fn filter_config(
    file: &FilterFile,
    grade: &str,
    prior: &str,
    particles: ParticleArgs,
    seed: u64,
) -> anyhow::Result<FilterConfig> {
    let mut config = file.config_for(grade, prior).map_err(anyhow::Error::msg)?;
    particles.apply(&mut config);
    config.seed = seed;
    let problems = config.problems();
    if !problems.is_empty() {
        bail!("filter configuration: {}", problems.join("; "));
    }
    Ok(config)
}

/// Parses a walk file; bad lines fail the read or, with `skip`, are reported and skipped.
pub fn read_walk(path: &Path, skip: bool) -> anyhow::Result<Vec<NavShoeMessage>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading walk file {}", path.display()))?;
    let mut messages = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<NavShoeMessage>(line) {
            Ok(m) => messages.push(m),
            Err(e) if skip => eprintln!("{}:{}: skipped: {e}", path.display(), i + 1),
            Err(e) => bail!(
                "{}:{}: {e} (use --skip-bad-lines to skip such lines)",
                path.display(),
                i + 1
            ),
        }
    }
    Ok(messages)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let file = load_filter_file(args.config.as_deref())?;
    let prior_kind = if args.prior.is_some() {
        args.prior_kind.as_str()
    } else {
        "none"
    };
    let config = filter_config(&file, &args.grade, prior_kind, args.particles, args.seed)?;
    // The building's levels come with its prior; without one, from the configuration.
    let (prior, levels) = match &args.prior {
        Some(p) => {
            let bytes = std::fs::read(p).with_context(|| format!("reading prior {}", p.display()))?;
            let file = prior::read_prior(&bytes).with_context(|| format!("prior {}", p.display()))?;
            let levels = if file.levels.is_empty() {
                None
            } else {
                Some(prior::levels_of(&file).with_context(|| format!("the levels of prior {}", p.display()))?)
            };
            (Some(Arc::new(file.map)), levels)
        }
        None => (None, None),
    };
    let messages = read_walk(&args.walk, args.skip_bad_lines)?;
    let [x, y, z, heading] = args.start;
    let [sigma_xy, sigma_heading] = args
        .start_sigma
        .unwrap_or([config.start_sigma_xy, config.start_sigma_heading]);
    let start = StartPose {
        x,
        y,
        z,
        heading,
        level: args.level,
        sigma_xy,
        sigma_heading,
    };
    let problems = start.problems();
    if !problems.is_empty() {
        bail!("start pose: {}", problems.join("; "));
    }
    let config_used = config.clone();
    let mut slam = FootSlam::new(config, start.clone(), prior.clone());
    if let Some(levels) = levels {
        slam = slam.with_levels(levels);
    }
    let plan = match &args.rerun_plan {
        Some(p) => Some(recording::read_plan(p)?),
        None => None,
    };
    let visits = match &args.rerun_truth {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            sim::files::truth_from_str(&text).with_context(|| format!("ground-truth file {}", p.display()))?
        }
        None => Vec::new(),
    };
    let known = recording::Static {
        plan: plan.as_ref(),
        prior: prior.as_deref(),
        walk: None,
        visits: &visits,
    };
    let name = format!("lantern track {}", args.walk.display());
    let mut recorder = recording::open(
        args.rerun.as_deref(),
        &args.recording,
        &name,
        &slam,
        &start,
        &config_used,
        known,
    )?;
    let mut fixes = Vec::new();

    let bar = ProgressBar::new(messages.len() as u64);
    bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} messages {eta}").expect("static template"));
    let mut out = String::new();
    let mut last = None;
    for m in &messages {
        bar.inc(1);
        let result = slam.update(m);
        if let Some(r) = &mut recorder {
            r.message(&slam, m, &result)?;
        }
        match result {
            Ok(e) => {
                out += &estimate_line(&e)?;
                if recorder.is_some() {
                    fixes.push(Fix {
                        t: e.t,
                        x: e.x,
                        y: e.y,
                        z: e.z,
                    });
                }
                last = Some(e);
            }
            Err(InputError::Duplicate { .. }) => {}
            Err(e) => bar.println(format!("seq {}: rejected: {e}", m.seq)),
        }
    }
    bar.finish_and_clear();
    for p in slam.path() {
        let mut v = serde_json::to_value(&p)?;
        v.as_object_mut()
            .expect("a struct")
            .insert("type".into(), "path".into());
        out += &(serde_json::to_string(&v)? + "\n");
    }
    std::fs::write(&args.out, out).with_context(|| format!("writing {}", args.out.display()))?;
    if let Some(r) = recorder {
        let stamps: Vec<(u64, f64)> = slam.path().iter().map(|p| (p.seq, p.t)).collect();
        r.finish(&slam, &errors_at_gtps(&visits, &fixes), &stamps)?;
        eprintln!(
            "wrote the Rerun recording {}",
            args.rerun.as_deref().unwrap_or(Path::new("")).display()
        );
    }
    let s = slam.stats();
    eprintln!(
        "{} messages: {} fused, {} duplicates ignored, {} rejected, {} gaps; {} resamplings; particles {} ({}: {}-{}, {} at the end); filter memory {:.1} MB",
        messages.len(),
        s.fused,
        s.duplicates,
        s.rejected,
        s.gaps,
        s.resamplings,
        slam.config().particle_count(),
        if slam.config().particles == 0 {
            "the cloud had"
        } else {
            "fixed"
        },
        s.particles_least,
        s.particles_most,
        slam.particle_count(),
        slam.memory_bytes() as f64 / 1e6
    );
    eprintln!("filter memory by part: {}", slam.memory());
    if let Some(e) = last {
        eprintln!(
            "last estimate: x {:.2} y {:.2} z {:.2} level {} (95 % radius {:.2} m, {}converged); wrote {}",
            e.x,
            e.y,
            e.z,
            e.level,
            e.radius95,
            if e.converged { "" } else { "not " },
            args.out.display()
        );
    }
    Ok(())
}

fn estimate_line(e: &footslam::Estimate) -> anyhow::Result<String> {
    let mut v = serde_json::to_value(e)?;
    v.as_object_mut()
        .expect("a struct")
        .insert("type".into(), "estimate".into());
    Ok(serde_json::to_string(&v)? + "\n")
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use crate::cli::Cli;

    fn track(extra: &[&str]) -> Result<Cli, clap::Error> {
        let mut argv = vec![
            "lantern",
            "track",
            "--walk",
            "w.jsonl",
            "--start",
            "1,2,0,0.5",
            "--out",
            "o.jsonl",
        ];
        argv.extend_from_slice(extra);
        Cli::try_parse_from(argv)
    }

    #[test]
    fn a_start_sigma_that_is_negative_or_not_finite_is_a_clear_error() {
        assert!(track(&[]).is_ok(), "the flag is optional");
        assert!(track(&["--start-sigma", "0,0"]).is_ok());
        assert!(track(&["--start-sigma", "0.5,0.26"]).is_ok());
        for (value, says) in [
            (
                "-0.5,0.26",
                "start sigma XY = -0.5 must be a finite number of at least 0",
            ),
            (
                "0.5,-1",
                "start sigma HEADING = -1 must be a finite number of at least 0",
            ),
            ("NaN,0.2", "start sigma XY = NaN must be a finite number of at least 0"),
            (
                "0.5,inf",
                "start sigma HEADING = inf must be a finite number of at least 0",
            ),
            ("0.5", "expected XY,HEADING (2 numbers: metres, radians), got 1 parts"),
            ("0.5,x", "start sigma HEADING `x`"),
        ] {
            let e = track(&["--start-sigma", value]).err().expect(value).to_string();
            assert!(e.contains(says), "{value}: {e}");
        }
    }

    #[test]
    fn a_walk_is_tracked_with_the_configured_start_sigma_or_the_flag_s() {
        let dir = tempfile::tempdir().unwrap();
        let walk = dir.path().join("walk.jsonl");
        let lines: Vec<String> = (0..30)
            .map(|i| {
                format!(
                    r#"{{"seq":{i},"t":{i},"x":{},"y":0,"z":0,"heading":0}}"#,
                    1.2 * i as f64
                )
            })
            .collect();
        std::fs::write(&walk, lines.join("\n")).unwrap();
        let radius = |sigma: &[&str]| {
            let out = dir.path().join("out.jsonl");
            let mut argv = vec![
                "lantern".to_string(),
                "track".into(),
                "--walk".into(),
                walk.display().to_string(),
                "--start".into(),
                "0,0,0,0".into(),
                "--particles".into(),
                "500".into(),
                "--out".into(),
                out.display().to_string(),
            ];
            argv.extend(sigma.iter().map(|s| s.to_string()));
            Cli::try_parse_from(argv).unwrap().run().unwrap();
            let text = std::fs::read_to_string(&out).unwrap();
            let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
            first["radius95"].as_f64().unwrap()
        };
        // The first estimate is the start cloud: 95 % of a 2-D normal lies within 2.45 sigma.
        assert_eq!(radius(&["--start-sigma", "0,0"]), 0.0);
        let default = radius(&[]);
        assert!((default - 2.45 * 0.5).abs() < 0.15, "{default}");
        let wide = radius(&["--start-sigma", "2,0.1"]);
        assert!((wide - 2.45 * 2.0).abs() < 0.5, "{wide}");
    }
}
