//! `lantern export`: a stored incident's fused tracks from the server's SQLite database, offline,
//! as the same bytes the server's export endpoints give.

use std::path::PathBuf;

#[derive(Clone, Copy, clap::ValueEnum)]
enum Format {
    Geojson,
    Csv,
    Cot,
}

#[derive(clap::Args)]
pub struct Args {
    /// The server's database file.
    #[arg(long, default_value = "data/lantern.db")]
    db: PathBuf,
    #[arg(long)]
    incident: i64,
    #[arg(long, value_enum, default_value = "geojson")]
    format: Format,
    /// Output file; default standard output.
    #[arg(long, short)]
    out: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.db.exists(), "database {} does not exist", args.db.display());
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    let bytes = runtime.block_on(async {
        let pool = lantern::db::open(&args.db).await?;
        let exists: Option<i64> = sqlx::query_scalar("SELECT id FROM incidents WHERE id = ?")
            .bind(args.incident)
            .fetch_optional(&pool)
            .await?;
        anyhow::ensure!(
            exists.is_some(),
            "incident {} is not in {}",
            args.incident,
            args.db.display()
        );
        let bytes = match args.format {
            Format::Geojson => {
                let points = lantern::reads::tracks(&pool, args.incident, None, None).await?;
                let georef = lantern::reads::georef(&pool, args.incident).await?;
                lantern::reads::geojson(args.incident, points, georef.as_ref())
                    .to_string()
                    .into_bytes()
            }
            Format::Csv => lantern::reads::csv(&lantern::reads::tracks(&pool, args.incident, None, None).await?)?,
            Format::Cot => lantern::reads::cot_events(&pool, args.incident, 30.0)
                .await?
                .into_bytes(),
        };
        pool.close().await;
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
