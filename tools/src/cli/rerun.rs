//! `lantern rerun`: reads Rerun recordings back (with rerun's own decoder), without a viewer.
//! `summary` lists the entities with their row and instance counts; `picture` draws one level.

use std::path::PathBuf;

use anyhow::Context;
use lantern_server::rerun::{Recording, picture};

#[derive(clap::Subcommand)]
pub enum Command {
    /// Entities, their rows (static / on the timelines) and instances per component.
    Summary {
        /// The recording (.rrd).
        file: PathBuf,
    },
    /// A PNG of one level of a recording: plan, paths, learned hexagons, particles and estimate.
    Picture {
        /// The recording (.rrd).
        file: PathBuf,
        #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
        level: i32,
        /// Floor-to-floor height: the level's heights are [level, level + 1) floors, from half a
        /// metre below its floor.
        #[arg(long, default_value_t = 3.0)]
        floor_height: f32,
        /// Show the particle cloud and estimate at this `seq` (default: the last recorded cloud).
        #[arg(long)]
        seq: Option<i64>,
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Summary { file } => {
            let rec = Recording::read(&file)?;
            println!(
                "{}: application {}, timelines {}",
                file.display(),
                rec.application.as_deref().unwrap_or("?"),
                rec.timelines.iter().cloned().collect::<Vec<_>>().join(", ")
            );
            for (name, e) in &rec.entities {
                let instances: Vec<String> = e
                    .instances
                    .iter()
                    .map(|(c, rows)| format!("{c} {}", rows.iter().sum::<usize>()))
                    .collect();
                println!(
                    "{name}: {} static + {} timed rows; {}",
                    e.static_rows,
                    e.temporal_rows,
                    instances.join(", ")
                );
            }
            Ok(())
        }
        Command::Picture {
            file,
            level,
            floor_height,
            seq,
            out,
        } => {
            let rec = Recording::read_with(&file, picture::wanted)?;
            let low = level as f32 * floor_height - 0.5;
            let view = picture::View {
                level,
                z_range: (low, low + floor_height),
                seq,
                title: format!(
                    "{} - level {level}",
                    file.file_name().unwrap_or_default().to_string_lossy()
                ),
            };
            let canvas = picture::render(&rec, &view)?;
            canvas
                .save(&out)
                .with_context(|| format!("writing {}", out.display()))?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
    }
}
