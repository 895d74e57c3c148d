//! `lantern prior build` and `lantern prior render`: floor plan -> prior file, prior -> PNGs.

use std::path::{Path, PathBuf};

use anyhow::Context;
use floorplan::FloorPlan;
use prior::{PriorConfig, PriorFile};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Build a prior from a floor plan (Lantern GeoJSON, or an IMDF folder or .zip), optionally
    /// adding maps learned on earlier walks.
    Build(BuildArgs),
    /// Write PNGs of a prior: counters per level, and one waypoint's gas and angular PDF.
    Render(RenderArgs),
}

#[derive(clap::Args)]
pub struct BuildArgs {
    /// The floor plan: a Lantern GeoJSON file, or an IMDF venue folder or .zip.
    #[arg(long)]
    plan: PathBuf,
    /// Learned maps (prior files) to add to the plan's prior; repeat for several.
    #[arg(long)]
    learned: Vec<PathBuf>,
    /// Weight of each learned map's counts against the plan prior (whose prisms sum to 100).
    #[arg(long, default_value_t = 10.0)]
    learned_weight: f64,
    /// Metres between IMDF ordinals (IMDF has no elevations).
    #[arg(long, default_value_t = 3.0)]
    floor_height: f64,
    /// Where to write the prior file.
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// The prior file.
    #[arg(long)]
    prior: PathBuf,
    /// The floor plan it was built from.
    #[arg(long)]
    plan: PathBuf,
    /// Output folder for the PNGs.
    #[arg(long)]
    out: PathBuf,
    /// The waypoint of the gas and PDF pictures, as LEVEL,X,Y (default: mid lowest level).
    #[arg(long, value_parser = parse_waypoint)]
    waypoint: Option<(i32, [f64; 2])>,
    /// Metres between IMDF ordinals.
    #[arg(long, default_value_t = 3.0)]
    floor_height: f64,
}

pub fn run(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Build(args) => build(args),
        Command::Render(args) => render(args),
    }
}

/// Read a plan: a folder or .zip is IMDF, anything else Lantern GeoJSON.
fn read_plan(path: &Path, floor_height: f64) -> anyhow::Result<FloorPlan> {
    let imdf = path.is_dir() || path.extension().is_some_and(|e| e.eq_ignore_ascii_case("zip"));
    if imdf {
        return floorplan::imdf::read_path(path, floor_height)
            .with_context(|| format!("reading IMDF {}", path.display()));
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    FloorPlan::from_geojson_str(&text).with_context(|| format!("reading floor plan {}", path.display()))
}

fn read_prior_file(path: &Path) -> anyhow::Result<PriorFile> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    prior::read_prior(&bytes).with_context(|| format!("reading prior {}", path.display()))
}

fn build(args: BuildArgs) -> anyhow::Result<()> {
    let plan = read_plan(&args.plan, args.floor_height)?;
    for warning in floorplan::validate::validate(&plan)
        .iter()
        .filter(|i| i.severity == floorplan::validate::Severity::Warning)
    {
        eprintln!("{}: {warning}", args.plan.display());
    }
    let learned = args
        .learned
        .iter()
        .map(|p| read_prior_file(p))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent}% {elapsed}")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_message("diffusing");
    let start = std::time::Instant::now();
    let map = prior::build_from_plan(&plan, &PriorConfig::default(), &mut |f| {
        bar.set_position((f * 1000.0) as u64)
    })
    .with_context(|| format!("building the prior of {}", args.plan.display()))?;
    bar.finish_and_clear();
    let built = map.counters.len();
    let mut parts = vec![(&map, 1.0)];
    parts.extend(learned.iter().map(|l| (&l.map, args.learned_weight)));
    let combined = prior::combine(&parts);
    let file = PriorFile::for_plan(&plan, combined);
    // The filter takes the building's levels from the prior file: they must make a building.
    let levels = prior::levels_of(&file).with_context(|| format!("the levels of {}", args.plan.display()))?;
    let bytes = prior::write_prior(&file);
    std::fs::write(&args.out, &bytes).with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "prior of {:?}: {built} prisms from the plan, {} learned map(s), {:.1} s, {} bytes -> {}",
        plan.name,
        learned.len(),
        start.elapsed().as_secs_f64(),
        bytes.len(),
        args.out.display()
    );
    let listed: Vec<String> = levels
        .as_slice()
        .iter()
        .map(|l| format!("{} at {:.2} m ({:.2} m high)", l.level, l.elevation, l.height))
        .collect();
    eprintln!("levels: {}", listed.join(", "));
    Ok(())
}

fn render(args: RenderArgs) -> anyhow::Result<()> {
    let plan = read_plan(&args.plan, args.floor_height)?;
    let file = read_prior_file(&args.prior)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let write = |name: String, png: Vec<u8>| {
        let path = args.out.join(name);
        std::fs::write(&path, png).with_context(|| format!("writing {}", path.display()))?;
        println!("{}", path.display());
        anyhow::Ok(())
    };
    for (i, level) in plan.levels.iter().enumerate() {
        write(
            format!("counters_level{}.png", level.level),
            prior::render::counters_png(&plan, &file.map, i)?,
        )?;
    }
    let Some((level, at)) = args
        .waypoint
        .or_else(|| prior::render::default_waypoint(&plan, &file.map))
    else {
        anyhow::bail!("the prior has no floor prism to take a waypoint from; give --waypoint LEVEL,X,Y");
    };
    let cfg = PriorConfig::default();
    let view = prior::inspect::waypoint(&plan, &cfg, level, at)?;
    let reached: std::collections::BTreeSet<i32> = view.gas.iter().map(|g| g.1).collect();
    for l in reached {
        write(format!("gas_level{l}.png"), prior::render::gas_png(&plan, &view, l)?)?;
    }
    write(
        "angular_pdf.png".into(),
        prior::render::pdf_png(&view, cfg.pdf_exponent)?,
    )?;
    Ok(())
}

fn parse_waypoint(s: &str) -> Result<(i32, [f64; 2]), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = || format!("expected LEVEL,X,Y (e.g. 0,12.5,8), got {s:?}");
    let [l, x, y] = parts.as_slice() else { return Err(bad()) };
    Ok((
        l.parse().map_err(|_| bad())?,
        [x.parse().map_err(|_| bad())?, y.parse().map_err(|_| bad())?],
    ))
}
