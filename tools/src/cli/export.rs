//! `lantern export`: a stored incident's fused tracks from the server's database (its SQLite file,
//! or its PostgreSQL URL), offline, as the same bytes the server's export endpoints give.

use std::path::PathBuf;

use lantern_server::store::{Location, Store};

#[derive(Clone, Copy, clap::ValueEnum)]
enum Format {
    Geojson,
    Csv,
    Cot,
}

#[derive(clap::Args)]
pub struct Args {
    /// The server's database: its SQLite file, or a `postgres://` URL.
    #[arg(long, default_value = "data/lantern.db")]
    db: PathBuf,
    #[arg(long)]
    incident: i64,
    #[arg(long, value_enum, default_value = "geojson")]
    format: Format,
    /// Output file; default standard output.
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Write the whole incident as a Rerun recording instead: every responder's fused track, raw
    /// inputs and events (a build with `--features rerun`; docs/formats.md "Rerun").
    #[arg(long, value_name = "OUT.rrd", conflicts_with_all = ["format", "out"])]
    rerun: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Location::Sqlite(file) = Location::of(&args.db) {
        anyhow::ensure!(file.exists(), "database {} does not exist", file.display());
    }
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    if let Some(path) = &args.rerun {
        return rerun(&runtime, &args, path);
    }
    let bytes = runtime.block_on(async {
        let store = open_with_incident(&args).await?;
        let bytes = match args.format {
            Format::Geojson => {
                let points = store.tracks(args.incident, None, None).await?;
                let georef = store.georef(args.incident).await?;
                lantern_server::reads::geojson(args.incident, points, georef.as_ref())
                    .to_string()
                    .into_bytes()
            }
            Format::Csv => lantern_server::reads::csv(&store.tracks(args.incident, None, None).await?)?,
            Format::Cot => lantern_server::reads::cot_events(&store, args.incident, 30.0)
                .await?
                .into_bytes(),
        };
        store.close().await;
        Ok::<_, anyhow::Error>(bytes)
    })?;
    match args.out {
        Some(path) => std::fs::write(&path, bytes).map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display())),
        None => {
            use std::io::Write;
            std::io::stdout().write_all(&bytes)?;
            Ok(())
        }
    }
}

/// The database, once it is known to hold the incident.
async fn open_with_incident(args: &Args) -> anyhow::Result<Store> {
    let store = Store::open(&args.db).await?;
    anyhow::ensure!(
        store.incident_exists(args.incident).await?,
        "incident {} is not in {}",
        args.incident,
        args.db.display()
    );
    Ok(store)
}

/// `--rerun OUT.rrd`: the incident as a Rerun recording.
#[cfg(feature = "rerun")]
fn rerun(runtime: &tokio::runtime::Runtime, args: &Args, path: &std::path::Path) -> anyhow::Result<()> {
    let counts = runtime.block_on(async {
        let store = open_with_incident(args).await?;
        let rec = lantern_server::rerun::save(path, &format!("lantern incident {}", args.incident))?;
        let counts = lantern_server::rerun::incident::export(&store, args.incident, &rec).await;
        store.close().await;
        counts
    })?;
    eprintln!(
        "wrote {}: {} responders, {} messages, {} estimates, {} events, plan on {} levels",
        path.display(),
        counts.responders,
        counts.messages,
        counts.estimates,
        counts.events,
        counts.plan_levels
    );
    Ok(())
}

#[cfg(not(feature = "rerun"))]
fn rerun(_: &tokio::runtime::Runtime, _: &Args, _: &std::path::Path) -> anyhow::Result<()> {
    anyhow::bail!(
        "--rerun needs a lantern built with the `rerun` feature (cargo build --release -p lantern --features rerun)"
    )
}
