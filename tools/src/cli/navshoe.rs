//! `lantern navshoe`: raw IMU samples -> NavShoe messages, to a walk file or to the server.
//!
//! The recording is read and navigated by `navshoe` (pure); the messages then go either to a
//! walk file (JSON Lines) or, as a field unit would send them, to the server through
//! `fieldunit`'s store-and-forward uploader. `--png` draws the path seen from above.

use anyhow::{Context, bail};
use fieldunit::{Backoff, Endpoint, Uploader};
use navshoe::{Config, Format, Navigation, Threshold, navigate, read};
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct Args {
    /// The IMU recording (CSV or text).
    #[arg(long)]
    imu: PathBuf,
    /// Its layout: xio, zupt_fgo, openshoe or generic (docs/formats.md, "Raw IMU CSV").
    #[arg(long)]
    format: Format,
    /// Write the messages to this walk file (JSON Lines).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Post the messages to this server (`http://host:port`, or `https://` with `--ca`) as a field unit.
    #[arg(long, requires_all = ["token", "incident", "responder"])]
    url: Option<String>,
    /// PEM certificates to trust for an `https://` URL (the server's CA, or its certificate);
    /// default: the web's public roots.
    #[arg(long, requires = "url")]
    ca: Option<PathBuf>,
    /// Bearer token with the `field` role.
    #[arg(long)]
    token: Option<String>,
    /// Incident id on the server.
    #[arg(long)]
    incident: Option<String>,
    /// Responder id within the incident.
    #[arg(long)]
    responder: Option<String>,
    /// Send each message at its own time (one per second), as a boot-mounted unit would.
    #[arg(long)]
    realtime: bool,
    /// Seconds to keep retrying the backlog after the last message.
    #[arg(long, default_value_t = 120.0)]
    drain_timeout: f64,
    /// Draw the horizontal path to this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Stance threshold gamma of the SHOE detector (default 3e4).
    #[arg(long)]
    threshold: Option<f64>,
    /// Adapt gamma to the sensor: this factor times the statistic's median at the first rest.
    #[arg(long, conflicts_with = "threshold")]
    adaptive: Option<f64>,
    /// SHOE window in seconds (default 0.02; at least 3 samples).
    #[arg(long)]
    window: Option<f64>,
    /// Disable height updates on level floors.
    #[arg(long)]
    no_hupt: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.out.is_none() && args.url.is_none() && args.png.is_none() {
        bail!("nothing to do: give --out FILE, --url URL (with --token, --incident, --responder) or --png FILE");
    }
    let text = std::fs::read_to_string(&args.imu).with_context(|| format!("reading {}", args.imu.display()))?;
    let recording =
        read(args.format, &text).with_context(|| format!("{} (format {})", args.imu.display(), args.format))?;
    let navigation =
        navigate(&recording, &config(&args)).with_context(|| format!("navigating {}", args.imu.display()))?;
    for warning in &navigation.warnings {
        eprintln!("warning: {}: {warning}", args.imu.display());
    }
    eprintln!(
        "{} samples over {:.1} s: {} footfalls, {} messages",
        recording.samples.len(),
        recording.duration(),
        navigation.footfalls.len(),
        navigation.messages.len()
    );
    if let Some(out) = &args.out {
        write_walk(out, &navigation)?;
    }
    if let Some(png) = &args.png {
        draw(png, &args, &navigation)?;
    }
    if let Some(url) = &args.url {
        upload(url, &args, &navigation)?;
    }
    Ok(())
}

fn config(args: &Args) -> Config {
    let mut config = Config::default();
    if let Some(gamma) = args.threshold {
        config.detector.threshold = Threshold::Fixed(gamma);
    }
    if let Some(factor) = args.adaptive {
        config.detector.threshold = Threshold::Adaptive { factor };
    }
    if let Some(window) = args.window {
        config.detector.window_s = window;
    }
    config.hupt = !args.no_hupt;
    config
}

fn write_walk(path: &PathBuf, navigation: &Navigation) -> anyhow::Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    for message in &navigation.messages {
        serde_json::to_writer(&mut out, message)?;
        out.write_all(b"\n")?;
    }
    out.flush().with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {} messages to {}", navigation.messages.len(), path.display());
    Ok(())
}

fn draw(path: &PathBuf, args: &Args, navigation: &Navigation) -> anyhow::Result<()> {
    let footfalls: Vec<[f64; 2]> = navigation
        .footfalls
        .iter()
        .map(|f| [f.position[0], f.position[1]])
        .collect();
    let title = format!("{} ({})", args.imu.display(), args.format);
    let png = navshoe::render::path_png(&title, &navigation.path, &footfalls, None)?;
    std::fs::write(path, png).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("drew the path to {}", path.display());
    Ok(())
}

/// Sends the messages through the store-and-forward uploader, then drains its backlog.
fn upload(url: &str, args: &Args, navigation: &Navigation) -> anyhow::Result<()> {
    let endpoint = Endpoint {
        base_url: url.to_string(),
        incident: args.incident.clone().unwrap_or_default(),
        responder: args.responder.clone().unwrap_or_default(),
        token: args.token.clone().unwrap_or_default(),
        ca: args.ca.clone(),
    };
    let backoff = Backoff::new(Duration::from_secs(1), Duration::from_secs(30));
    let mut uploader = Uploader::new(&endpoint, Duration::from_secs(10), backoff)?;
    let start = Instant::now();
    let t0 = navigation.messages.first().map_or(0.0, |m| m.t);
    for message in &navigation.messages {
        if args.realtime {
            // Wait for the message's own time, retrying the backlog meanwhile.
            let due = start + Duration::from_secs_f64(message.t - t0);
            while Instant::now() < due {
                uploader.try_send(Instant::now())?;
                std::thread::sleep(
                    due.saturating_duration_since(Instant::now())
                        .min(Duration::from_millis(200)),
                );
            }
        }
        uploader.offer(message.clone(), Instant::now())?;
    }
    uploader.drain(Instant::now() + Duration::from_secs_f64(args.drain_timeout))?;
    let stats = uploader.stats();
    eprintln!(
        "posted {} messages to {} in {} requests ({} failed and retried, largest batch {}, {} duplicates, \
         {} merged into catch-up steps, {} rejected)",
        stats.delivered,
        endpoint.messages_url(),
        stats.posts,
        stats.failures,
        stats.largest_batch,
        stats.duplicates,
        stats.merged,
        stats.rejected_total
    );
    for r in &stats.rejected {
        eprintln!("  rejected seq {} ({}): {}", r.seq, r.reason, r.message);
    }
    if stats.rejected_total > stats.rejected.len() as u64 {
        eprintln!("  ... and {} more", stats.rejected_total - stats.rejected.len() as u64);
    }
    Ok(())
}
