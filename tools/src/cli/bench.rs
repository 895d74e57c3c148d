//! `lantern bench load`: the server under N field units, measured from the outside.
//!
//! Each run starts the real server (`lantern serve`, a child process, on a fresh database in a
//! temporary folder, loopback only), uploads the simulated office (its prior built by the job),
//! creates one incident with N responders, opens one websocket as a commander, and lets N
//! simulated field units post their NavShoe messages over HTTP, each once per `1/speed` seconds
//! at its own random phase (seeded). Every message's latency is the time from the start of the
//! POST that carried it to the websocket update that names its responder and seq. After the
//! warm-up, for `--seconds`, the run counts posts, frames and misses, then reads the server's
//! resident memory and CPU time from `/proc` and its tracker timings from `/metrics`.
//!
//! `--preload-minutes M` first posts each responder's first M minutes as catch-up batches and
//! waits until they are fused, so that the measured updates are those of filters carrying the
//! map of an incident under way (an update costs more as the map grows).
//!
//! Each run is made with the adaptive particle count (KLD-sampling between `--particles-min` and
//! `--particles-max`) and with a fixed count (`--particles`), in turn (`--count` picks one); the
//! run prints the particles per responder over time beside the latency, from the server's
//! `lantern_filter_particles` gauge read every `--sample-seconds`.
//!
//! `--sweep 25,50,100` runs each N in turn (a fresh server each), for each count, and names for
//! each the largest N whose p99 met `--target-ms`; a count stops at its first N that misses. `--sim-minutes 60` instead posts
//! 60 simulated minutes per responder (the walk, then standing at its end) as fast as `--speed`
//! allows, waits until all are fused and reports the memory (bounded by `--seconds` and
//! `--drain-seconds`).

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, Command as Process, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::Context;
use futures_util::StreamExt;
use rand::{RngExt, SeedableRng};
use serde_json::{Value, json};
use tokio::time::Instant;
use tokio_tungstenite::tungstenite::Message;

use super::demo::{Client, token, upload_office};

#[derive(clap::Subcommand)]
pub enum Command {
    /// N simulated field units at 1 Hz against the real server: POST -> websocket latency,
    /// messages per second, server memory (`docs/benchmarks.md`, "Server load").
    Load(LoadArgs),
    /// FeetSLAM map sharing on and off: the errors at the ground-truth points of responders who
    /// enter after others (`docs/benchmarks.md`, "Map sharing").
    Sharing(super::sharing::Args),
    /// 100 field units for 30 simulated minutes with injected faults and one kill -9 of the
    /// server: acknowledged messages lost, trackers stalled, p99 latency, RSS over time
    /// (`docs/benchmarks.md`, "Soak").
    Soak(super::soak::SoakArgs),
}

#[derive(clap::Args, Clone)]
pub struct LoadArgs {
    /// Simulated responders (one run); see --sweep for several.
    #[arg(long, default_value_t = 10)]
    responders: usize,
    /// Responder counts to run in turn, e.g. `25,50,100`: reports the largest whose p99 met --target-ms.
    #[arg(long, value_delimiter = ',')]
    sweep: Vec<usize>,
    /// Particles per responder filter in the fixed-count runs.
    #[arg(long, default_value_t = 10_000)]
    particles: usize,
    /// Floor of the adaptive count in the adaptive runs.
    #[arg(long, default_value_t = 1_000)]
    particles_min: usize,
    /// Ceiling of the adaptive count in the adaptive runs.
    #[arg(long, default_value_t = 50_000)]
    particles_max: usize,
    /// Which particle counts to run: adaptive, fixed, or both (in that order).
    #[arg(long, value_delimiter = ',', default_value = "adaptive,fixed")]
    count: Vec<CountArg>,
    /// Seconds between two readings of the particle counts during a run.
    #[arg(long, default_value_t = 10.0)]
    sample_seconds: f64,
    /// Measured seconds per run, after the warm-up (with --sim-minutes: the most the posting may take).
    #[arg(long, default_value_t = 60.0)]
    seconds: f64,
    /// Seconds of posting before the measurement starts.
    #[arg(long, default_value_t = 20.0)]
    warmup: f64,
    /// Messages per second per responder (1 = real time).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Post this many simulated minutes per responder and report the memory after all are fused.
    #[arg(long)]
    sim_minutes: Option<f64>,
    /// Before the measurement, each responder's first minutes of walk are posted as catch-up
    /// batches and fused, so that the filters carry the map of an incident under way.
    #[arg(long, default_value_t = 0.0)]
    preload_minutes: f64,
    /// Seconds to wait, after the last post, for the frames still to come.
    #[arg(long, default_value_t = 30.0)]
    drain_seconds: f64,
    /// The p99 POST -> frame target, milliseconds.
    #[arg(long, default_value_t = 250.0)]
    target_ms: f64,
    /// `trackers.workers` of the server (filter updates at a time; 0 = one per core).
    #[arg(long, default_value_t = 0)]
    workers: usize,
    /// Folder for the servers' databases (default: the system's temporary folder).
    #[arg(long)]
    data_dir: Option<PathBuf>,
    /// The `lantern` binary to run as the server (default: this one).
    #[arg(long)]
    server: Option<PathBuf>,
    /// Append each run's figures as one JSON line to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Seed of the field units' phases and sensor errors.
    #[arg(long, default_value_t = 7)]
    seed: u64,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum CountArg {
    Adaptive,
    Fixed,
}

impl CountArg {
    /// The `[filter]` lines of the server's configuration, and the label of the report.
    fn filter_table(self, args: &LoadArgs) -> (String, String) {
        match self {
            CountArg::Adaptive => (
                format!(
                    "particles_min = {}\nparticles_max = {}",
                    args.particles_min, args.particles_max
                ),
                format!("{}-{}", args.particles_min, args.particles_max),
            ),
            CountArg::Fixed => (format!("particles = {}", args.particles), args.particles.to_string()),
        }
    }
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Load(args) => load(args),
        Command::Sharing(args) => super::sharing::run(args),
        Command::Soak(args) => super::soak::run(args),
    }
}

fn load(args: LoadArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.speed > 0.0 && args.speed.is_finite(),
        "--speed must be a positive number"
    );
    anyhow::ensure!(
        args.seconds > 0.0 && args.warmup >= 0.0,
        "--seconds must be > 0 and --warmup >= 0"
    );
    anyhow::ensure!(args.particles > 0, "--particles must be > 0");
    anyhow::ensure!(
        args.particles_min > 0 && args.particles_min <= args.particles_max,
        "--particles-min must be > 0 and at most --particles-max"
    );
    anyhow::ensure!(
        args.sample_seconds > 0.0 && args.sample_seconds.is_finite(),
        "--sample-seconds must be a positive number"
    );
    anyhow::ensure!(!args.count.is_empty(), "--count: adaptive, fixed or both");
    if let Some(m) = args.sim_minutes {
        anyhow::ensure!(m > 0.0 && m.is_finite(), "--sim-minutes must be a positive number");
    }
    let counts = if args.sweep.is_empty() {
        vec![args.responders]
    } else {
        args.sweep.clone()
    };
    anyhow::ensure!(counts.iter().all(|&n| n > 0), "responder counts must be > 0");
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    let mut held = Vec::new();
    for &count in &args.count {
        println!("{}", Report::header());
        let mut best = None;
        for &n in &counts {
            let report = runtime.block_on(one_run(&args, n, count))?;
            println!("{}", report.line());
            println!("      particles per responder over time: {}", report.particles_line());
            println!("      {}", report.stages.0);
            if let Some(path) = &args.json {
                let mut file = std::fs::OpenOptions::new().create(true).append(true).open(path)?;
                writeln!(file, "{}", report.json())?;
            }
            if report.met(args.target_ms) {
                best = Some(n);
            } else if counts.len() > 1 {
                println!("N = {n} missed the target: sweep stopped");
                break;
            }
        }
        held.push((count.filter_table(&args).1, best));
    }
    if counts.len() > 1 {
        for (label, best) in &held {
            match best {
                Some(n) => println!(
                    "largest N with p99 <= {} ms and every frame delivered, {label} particles: {n}",
                    args.target_ms
                ),
                None => println!("{label} particles: no N met p99 <= {} ms", args.target_ms),
            }
        }
    }
    Ok(())
}

/// What one run measured.
#[derive(Default)]
struct Report {
    responders: usize,
    /// A fixed count, or the adaptive count's floor and ceiling.
    particles: String,
    /// Seconds into the measurement, and the mean particles per responder then.
    particles_over_time: Vec<(f64, f64)>,
    speed: f64,
    seconds: f64,
    posts: usize,
    post_errors: usize,
    messages: usize,
    frames: usize,
    missing: usize,
    resnapshots: usize,
    latency_ms: Vec<f64>,
    rtt_ms: Vec<f64>,
    rss_mb: f64,
    peak_rss_mb: f64,
    /// The sum of the filters' own `memory_bytes()`, MB (`lantern_filter_bytes`).
    filter_mb: Option<f64>,
    server_cpu_s: f64,
    update_ms: Option<f64>,
    wait_ms: Option<f64>,
    /// The server's stages ([`server_stages`]).
    stages: (String, Value),
    load_before: String,
    load_after: String,
}

/// The nearest-rank percentile of sorted values.
pub(super) fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

impl Report {
    fn header() -> &'static str {
        "    N particles   msg/s  p50 ms  p90 ms  p99 ms  max ms  post p50/p99 ms  update/wait ms  missing  filter MB  RSS MB (peak)  CPU %  load"
    }

    fn p(&self, p: f64) -> f64 {
        percentile(&self.latency_ms, p)
    }

    fn met(&self, target_ms: f64) -> bool {
        self.missing == 0 && self.post_errors == 0 && !self.latency_ms.is_empty() && self.p(99.0) <= target_ms
    }

    fn line(&self) -> String {
        let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
        format!(
            "{:5} {:9} {:7.1} {:7.1} {:7.1} {:7.1} {:7.1} {:>16} {:>15} {:8} {:>9} {:7.0} ({:.0})  {:5.0}  {} -> {}",
            self.responders,
            self.particles,
            self.messages as f64 / self.seconds,
            self.p(50.0),
            self.p(90.0),
            self.p(99.0),
            self.p(100.0),
            format!(
                "{:.1}/{:.1}",
                percentile(&self.rtt_ms, 50.0),
                percentile(&self.rtt_ms, 99.0)
            ),
            format!("{}/{}", ms(self.update_ms), ms(self.wait_ms)),
            self.missing,
            self.filter_mb.map_or("-".to_string(), |v| format!("{v:.0}")),
            self.rss_mb,
            self.peak_rss_mb,
            100.0 * self.server_cpu_s / self.seconds,
            self.load_before,
            self.load_after,
        )
    }

    /// The particle counts over time: seconds into the measurement and mean per responder.
    fn particles_line(&self) -> String {
        let readings: Vec<String> = self
            .particles_over_time
            .iter()
            .map(|(t, n)| format!("{t:.0} s: {n:.0}"))
            .collect();
        if readings.is_empty() {
            "-".into()
        } else {
            readings.join(", ")
        }
    }

    fn json(&self) -> Value {
        json!({"responders": self.responders, "particles": self.particles,
            "particles_over_time": self.particles_over_time.iter().map(|(t, n)| json!({"s": t, "mean": n})).collect::<Vec<_>>(),
            "speed": self.speed,
            "seconds": self.seconds, "posts": self.posts, "post_errors": self.post_errors,
            "messages": self.messages, "frames": self.frames, "missing": self.missing,
            "resnapshots": self.resnapshots, "messages_per_s": self.messages as f64 / self.seconds,
            "p50_ms": self.p(50.0), "p90_ms": self.p(90.0), "p99_ms": self.p(99.0), "max_ms": self.p(100.0),
            "post_p50_ms": percentile(&self.rtt_ms, 50.0), "post_p99_ms": percentile(&self.rtt_ms, 99.0),
            "update_mean_ms": self.update_ms, "wait_mean_ms": self.wait_ms,
            "filter_mb": self.filter_mb, "rss_mb": self.rss_mb, "peak_rss_mb": self.peak_rss_mb, "server_cpu_s": self.server_cpu_s,
            "stages": self.stages.1,
            "load_before": self.load_before, "load_after": self.load_after})
    }
}

/// A `lantern serve` child process on its own folder; stopped (SIGTERM, then SIGKILL) on drop.
pub(super) struct ServerProcess {
    child: Child,
    dir: PathBuf,
    binary: PathBuf,
    config: PathBuf,
    pub base: String,
}

/// Where and how a benchmark's server runs.
pub(super) struct ServerSettings<'a> {
    /// The `lantern` binary (default: this one).
    pub binary: Option<&'a std::path::Path>,
    /// Parent of the server's fresh folder (default: the system's temporary folder).
    pub data_dir: Option<&'a std::path::Path>,
    /// TOML tables appended to the config (`[filter]`, `[trackers]`).
    pub tables: String,
}

impl ServerProcess {
    /// `tokens`: (name, secret, responder); a token with a responder is a field token bound to
    /// it, the others have the role of their name.
    pub fn start(
        settings: &ServerSettings,
        tokens: &[(String, String, Option<String>)],
    ) -> anyhow::Result<ServerProcess> {
        let root = settings
            .data_dir
            .map_or_else(std::env::temp_dir, std::path::Path::to_path_buf);
        let dir = root.join(format!(
            "lantern-bench-{}-{}",
            std::process::id(),
            lantern_server::store::now_ms()
        ));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut config = format!(
            "listen = \"127.0.0.1:0\"\ndatabase = {:?}\ndata_dir = {:?}\nweb_dir = {:?}\n\n\
             [limits]\nrequests_per_second = 100000\nburst = 100000\n\
             address_requests_per_second = 100000\naddress_burst = 100000\n\n{}\n\n",
            dir.join("lantern.db"),
            dir.join("assets"),
            dir.join("web"),
            settings.tables,
        );
        for (name, secret, responder) in tokens {
            let role = if responder.is_some() { "field" } else { name.as_str() };
            config.push_str(&format!(
                "[[tokens]]\nname = {name:?}\nrole = {role:?}\ntoken = {secret:?}\n"
            ));
            if let Some(r) = responder {
                config.push_str(&format!("responder = {r:?}\n"));
            }
        }
        let config_path = dir.join("server.toml");
        std::fs::write(&config_path, config)?;
        let binary = match settings.binary {
            Some(b) => b.to_path_buf(),
            None => std::env::current_exe()?,
        };
        let (child, base, line) = spawn(&binary, &config_path, &dir)?;
        let server = ServerProcess {
            child,
            dir,
            binary,
            config: config_path,
            base: base.clone().unwrap_or_default(),
        };
        match base {
            Some(_) => Ok(server),
            None => {
                let log = std::fs::read_to_string(server.dir.join("server.log")).unwrap_or_default();
                anyhow::bail!("the server did not start: {line}{log}")
            }
        }
    }

    /// SIGKILL (no drain, no flush), then a new server on the same folder, database and
    /// configuration; it listens on a new port (`base`).
    pub fn kill9_and_restart(&mut self) -> anyhow::Result<()> {
        self.child.kill()?;
        self.child.wait()?;
        let (child, base, line) = spawn(&self.binary, &self.config, &self.dir)?;
        self.child = child;
        self.base = base.with_context(|| format!("the restarted server did not start: {line}"))?;
        Ok(())
    }

    /// The server's folder (its database is `lantern.db` in it).
    pub fn dir(&self) -> &std::path::Path {
        &self.dir
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Resident and peak resident memory, MB.
    pub fn memory_mb(&self) -> (f64, f64) {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.pid())).unwrap_or_default();
        let kb = |key: &str| {
            status
                .lines()
                .find_map(|l| l.strip_prefix(key))
                .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        (kb("VmRSS:") / 1024.0, kb("VmHWM:") / 1024.0)
    }

    /// User plus system CPU seconds so far (clock ticks of 1/100 s, Linux's USER_HZ).
    pub fn cpu_seconds(&self) -> f64 {
        let stat = std::fs::read_to_string(format!("/proc/{}/stat", self.pid())).unwrap_or_default();
        // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
        let after = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
        let fields: Vec<&str> = after.split_whitespace().collect();
        let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
        (ticks(11) + ticks(12)) / 100.0
    }
}

/// `binary serve --config config`, its log appended to `dir/server.log`; the child, the address
/// from its first line (`None` if it did not print one) and that line.
fn spawn(
    binary: &std::path::Path,
    config: &std::path::Path,
    dir: &std::path::Path,
) -> anyhow::Result<(Child, Option<String>, String)> {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join("server.log"))?;
    let mut child = Process::new(binary)
        .args(["serve", "--config"])
        .arg(config)
        .env(
            "RUST_LOG",
            "warn,lantern_server::live=info,lantern_server::observe=info",
        )
        .stdout(Stdio::piped())
        .stderr(log)
        .spawn()
        .with_context(|| format!("starting {}", binary.display()))?;
    let stdout = child.stdout.take().context("server stdout")?;
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line)?;
    let base = line.trim().strip_prefix("lantern listening on ").map(str::to_string);
    Ok((child, base, line))
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        // SIGTERM lets it drain; after 30 s it is killed.
        let _ = Process::new("kill").args(["-TERM", &self.pid().to_string()]).status();
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        while std::time::Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

pub(super) fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

/// A field unit's messages: its walk (short and long alternate), then standing at its end,
/// `count` messages in all.
pub(super) fn unit_messages(
    walks: &[sim::walks::TrueWalk; 2],
    i: usize,
    seed: u64,
    count: usize,
) -> Vec<footslam::NavShoeMessage> {
    let model = sim::sensor::SensorModel::of_grade(sim::sensor::Grade::Mtw, seed.wrapping_mul(1000) + i as u64);
    sim::sensor::standing_until(model.messages(&walks[i % 2]), count)
}

/// Send times of the messages in flight, by (responder index, seq).
type InFlight = Arc<Mutex<HashMap<(usize, u64), Instant>>>;

/// One row of the server's token table: name, token, the responder it may post for.
pub(super) type TokenRow = (String, String, Option<String>);

/// Fresh tokens for a benchmark's server: admin, commander and one field unit per responder
/// (`r0`, `r1`, ...), with the token table the server is started with.
pub(super) fn bench_tokens(n: usize) -> (String, String, Vec<String>, Vec<TokenRow>) {
    let (admin, commander) = (token(), token());
    let mut tokens = vec![
        ("admin".to_string(), admin.clone(), None),
        ("commander".to_string(), commander.clone(), None),
    ];
    let field: Vec<String> = (0..n).map(|_| token()).collect();
    for (i, t) in field.iter().enumerate() {
        tokens.push((format!("field-r{i}"), t.clone(), Some(format!("r{i}"))));
    }
    (admin, commander, field, tokens)
}

async fn one_run(args: &LoadArgs, n: usize, count: CountArg) -> anyhow::Result<Report> {
    let (filter_table, particles) = count.filter_table(args);
    let (admin, commander, field, tokens) = bench_tokens(n);
    let settings = ServerSettings {
        binary: args.server.as_deref(),
        data_dir: args.data_dir.as_deref(),
        tables: format!("[filter]\n{filter_table}\n\n[trackers]\nworkers = {}", args.workers),
    };
    let server = ServerProcess::start(&settings, &tokens)?;
    let http = reqwest::Client::new();
    let client = Client {
        http: http.clone(),
        base: server.base.clone(),
        token: admin,
    };
    upload_office(&client).await?;

    // One incident, N responders at the start of their walks.
    let plan = sim::building::office();
    let walks = [
        sim::walks::short_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?,
        sim::walks::long_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?,
    ];
    let body = json!({"name": format!("load {n}"), "building": "office"});
    let incident = client.create_incident(body, &walks[0].start).await?;
    for i in 0..n {
        let body = json!({"id": format!("r{i}"), "callsign": format!("Unit {i}")});
        client.create_responder(incident, body, &walks[i % 2].start).await?;
    }

    // The units' messages, made before the clock starts (a second of CPU for a hundred walks).
    let period = Duration::from_secs_f64(1.0 / args.speed);
    let count = match args.sim_minutes {
        Some(m) => (m * 60.0).ceil() as usize,
        None => ((args.warmup + args.seconds) * args.speed).ceil() as usize + 1,
    };
    let preload = (args.preload_minutes * 60.0).round() as usize;
    let mut messages: Vec<Vec<footslam::NavShoeMessage>> = (0..n)
        .map(|i| unit_messages(&walks, i, args.seed, preload + count))
        .collect();

    // The commander's websocket, open through the preload (its catch-up bursts are what a
    // commander sees after a radio gap): the snapshot first.
    let url = format!(
        "{}/api/v1/incidents/{incident}/live?token={commander}",
        server.base.replace("http://", "ws://")
    );
    let (mut ws, _) = tokio_tungstenite::connect_async(url).await.context("websocket")?;
    let first = tokio::time::timeout(Duration::from_secs(10), ws.next()).await;
    anyhow::ensure!(
        matches!(first, Ok(Some(Ok(Message::Text(_))))),
        "no snapshot on the websocket"
    );

    // Set once the preload is fused: the frames before it are counted, not timed.
    let measured_from: Arc<std::sync::OnceLock<Instant>> = Arc::default();
    let in_flight: InFlight = Arc::default();
    let latencies = Arc::new(Mutex::new(Vec::new()));
    let counters = Arc::new(Mutex::new((0usize, 0usize))); // frames, resnapshots
    let closed: Arc<Mutex<Option<String>>> = Arc::default();

    let reader = {
        let (in_flight, latencies, counters) = (in_flight.clone(), latencies.clone(), counters.clone());
        let (closed, measured_from) = (closed.clone(), measured_from.clone());
        tokio::spawn(async move {
            loop {
                let frame = match ws.next().await {
                    Some(Ok(frame)) => frame,
                    end => {
                        *closed.lock().expect("closed") = Some(format!("{end:?}"));
                        break;
                    }
                };
                let Message::Text(text) = frame else { continue };
                let arrived = Instant::now();
                let Ok(v) = serde_json::from_str::<Value>(&text) else {
                    continue;
                };
                if v["type"] == "snapshot" {
                    counters.lock().expect("counters").1 += 1;
                    continue;
                }
                let r = &v["responder"];
                let (Some(id), Some(seq)) = (r["id"].as_str(), r["seq"].as_u64()) else {
                    continue;
                };
                let Some(i) = id.strip_prefix('r').and_then(|i| i.parse::<usize>().ok()) else {
                    continue;
                };
                counters.lock().expect("counters").0 += 1;
                if let Some(sent) = in_flight.lock().expect("in flight").remove(&(i, seq))
                    && measured_from.get().is_some_and(|&from| sent >= from)
                {
                    latencies
                        .lock()
                        .expect("latencies")
                        .push((arrived - sent).as_secs_f64() * 1e3);
                }
            }
        })
    };

    if preload > 0 {
        preload_walks(&http, &server.base, incident, &field, &commander, &messages, preload).await?;
        for m in &mut messages {
            m.drain(..preload);
        }
        if let Some(end) = closed.lock().expect("closed").as_ref() {
            eprintln!("the websocket closed during the preload: {end}");
        }
    }
    let start = Instant::now() + Duration::from_millis(500);
    let measure_from = start + Duration::from_secs_f64(args.warmup);
    let post_until = measure_from + Duration::from_secs_f64(args.seconds);
    let _ = measured_from.set(measure_from);

    // The field units, each at its own phase within the first period.
    let mut rng = rand::rngs::StdRng::seed_from_u64(args.seed ^ n as u64);
    let cpu_before = server.cpu_seconds();
    let load_before = load_average();
    let mut units = Vec::new();
    for ((i, secret), messages) in field.iter().enumerate().zip(messages) {
        let phase = period.mul_f64(rng.random::<f64>());
        let unit = Unit {
            http: http.clone(),
            url: format!("{}/api/v1/incidents/{incident}/responders/r{i}/messages", server.base),
            token: secret.clone(),
            index: i,
            messages,
            in_flight: in_flight.clone(),
        };
        let until = if args.sim_minutes.is_some() {
            None
        } else {
            Some(post_until)
        };
        units.push(tokio::spawn(unit.post(start + phase, period, measure_from, until)));
    }
    let mut report = Report {
        responders: n,
        particles,
        speed: args.speed,
        load_before,
        ..Report::default()
    };
    // The particle counts, read from the server every --sample-seconds from the start of the
    // measurement (seconds into it, mean per responder).
    let readings: Arc<Mutex<Vec<(f64, f64)>>> = Arc::default();
    let sampler = {
        let (http, base, readings) = (http.clone(), server.base.clone(), readings.clone());
        let every = Duration::from_secs_f64(args.sample_seconds);
        tokio::spawn(async move {
            let mut at = measure_from;
            loop {
                tokio::time::sleep_until(at).await;
                if let Some(total) = server_particles(&http, &base).await {
                    let t = (Instant::now() - measure_from).as_secs_f64();
                    readings.lock().expect("readings").push((t, total / n as f64));
                }
                at += every;
            }
        })
    };
    let bound = tokio::time::sleep_until(post_until + Duration::from_secs_f64(args.drain_seconds));
    tokio::pin!(bound);
    for unit in units {
        let outcome = tokio::select! {
            outcome = unit => outcome?,
            _ = &mut bound => anyhow::bail!("the field units did not finish within --seconds plus --drain-seconds"),
        };
        report.posts += outcome.posts;
        report.post_errors += outcome.errors;
        report.messages += outcome.messages;
        report.rtt_ms.extend(outcome.rtt_ms);
    }
    let posted = Instant::now();
    report.seconds = if args.sim_minutes.is_some() {
        (posted - measure_from).as_secs_f64().max(1e-3)
    } else {
        args.seconds
    };
    // The frames still to come.
    let drain_until = posted + Duration::from_secs_f64(args.drain_seconds);
    while Instant::now() < drain_until && !in_flight.lock().expect("in flight").is_empty() {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    report.server_cpu_s = server.cpu_seconds() - cpu_before;
    (report.rss_mb, report.peak_rss_mb) = server.memory_mb();
    report.load_after = load_average();
    report.missing = in_flight
        .lock()
        .expect("in flight")
        .values()
        .filter(|&&sent| sent >= measure_from)
        .count();
    (report.update_ms, report.wait_ms, report.filter_mb) = server_metrics(&http, &server.base).await;
    report.stages = server_stages(&http, &server.base).await;
    sampler.abort();
    report.particles_over_time = std::mem::take(&mut *readings.lock().expect("readings"));
    reader.abort();
    (report.frames, report.resnapshots) = *counters.lock().expect("counters");
    match closed.lock().expect("closed").take() {
        Some(end) => eprintln!("the websocket closed during the run: {end}"),
        None => eprintln!(
            "the websocket stayed open: {} updates, {} snapshots",
            report.frames, report.resnapshots
        ),
    }
    if report.missing > 0 {
        let log = std::fs::read_to_string(server.dir.join("server.log")).unwrap_or_default();
        let tail: Vec<&str> = log.lines().rev().take(20).collect();
        eprintln!("{} frames missing; the server's log ends:", report.missing);
        for line in tail.iter().rev() {
            eprintln!("  {line}");
        }
    }
    report.latency_ms = std::mem::take(&mut *latencies.lock().expect("latencies"));
    report.latency_ms.sort_by(f64::total_cmp);
    report.rtt_ms.sort_by(f64::total_cmp);
    drop(server);
    Ok(report)
}

/// Posts the first `preload` messages of every unit as catch-up batches (all units at once) and
/// waits, up to an hour, until every responder has fused them.
async fn preload_walks(
    http: &reqwest::Client,
    base: &str,
    incident: i64,
    field: &[String],
    commander: &str,
    messages: &[Vec<footslam::NavShoeMessage>],
    preload: usize,
) -> anyhow::Result<()> {
    let mut posts = Vec::new();
    for (i, (secret, m)) in field.iter().zip(messages).enumerate() {
        let (http, url, secret) = (
            http.clone(),
            format!("{base}/api/v1/incidents/{incident}/responders/r{i}/messages"),
            secret.clone(),
        );
        let batches: Vec<String> = m[..preload]
            .chunks(600)
            .map(|c| serde_json::to_string(c).unwrap_or_default())
            .collect();
        posts.push(tokio::spawn(async move {
            for body in batches {
                let r = http
                    .post(&url)
                    .bearer_auth(&secret)
                    .header("content-type", "application/json")
                    .body(body)
                    .send()
                    .await?;
                anyhow::ensure!(r.status().is_success(), "preloading {url}: {}", r.status());
            }
            Ok(())
        }));
    }
    for p in posts {
        p.await??;
    }
    let last = preload as u64 - 1;
    let deadline = Instant::now() + Duration::from_secs(3600);
    loop {
        let states: Value = http
            .get(format!("{base}/api/v1/incidents/{incident}/positions"))
            .bearer_auth(commander)
            .send()
            .await?
            .json()
            .await?;
        let behind = states.as_array().map_or(usize::MAX, |a| {
            a.iter().filter(|s| s["seq"].as_u64() != Some(last)).count()
        });
        if behind == 0 {
            return Ok(());
        }
        anyhow::ensure!(Instant::now() < deadline, "the preload was not fused within an hour");
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

/// Mean filter update and gate wait, ms, from the server's Prometheus summaries, and the sum of
/// the filters' own memory, MB.
pub(super) async fn server_metrics(http: &reqwest::Client, base: &str) -> (Option<f64>, Option<f64>, Option<f64>) {
    let Ok(response) = http.get(format!("{base}/metrics")).send().await else {
        return (None, None, None);
    };
    let text = response.text().await.unwrap_or_default();
    let value = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name)?.trim().parse::<f64>().ok())
    };
    let mean = |metric: &str| {
        let sum = value(&format!("{metric}_sum"))?;
        let count = value(&format!("{metric}_count"))?;
        (count > 0.0).then(|| 1e3 * sum / count)
    };
    (
        mean("lantern_tracker_update_seconds"),
        mean("lantern_tracker_wait_seconds"),
        value("lantern_filter_bytes").map(|b| b / 1048576.0),
    )
}

/// Where a message's time goes inside the server, stage by stage, from its `/metrics`
/// histograms: (stage, mean ms, the upper bound of the bucket holding the p99, ms).
pub(super) const STAGES: [(&str, &str); 9] = [
    ("lane wait", "lantern_ingest_lane_wait_seconds"),
    ("commit (asked -> done)", "lantern_commit_wait_seconds"),
    ("one group's transaction", "lantern_commit_seconds"),
    ("tracker queue", "lantern_tracker_queue_seconds"),
    ("gate wait", "lantern_tracker_wait_seconds"),
    ("filter update", "lantern_tracker_update_seconds"),
    ("hub publish", "lantern_hub_publish_seconds"),
    ("received -> published", "lantern_received_to_published_seconds"),
    ("published -> written to a client", "lantern_live_send_seconds"),
];

/// The server's stages ([`STAGES`]) as one line, and as JSON.
pub(super) async fn server_stages(http: &reqwest::Client, base: &str) -> (String, Value) {
    let text = match http.get(format!("{base}/metrics")).send().await {
        Ok(r) => r.text().await.unwrap_or_default(),
        Err(_) => String::new(),
    };
    let mut parts = Vec::new();
    let mut json = serde_json::Map::new();
    for (label, metric) in STAGES {
        let value = |suffix: &str| {
            text.lines().find_map(|l| {
                l.strip_prefix(&format!("{metric}{suffix} "))?
                    .trim()
                    .parse::<f64>()
                    .ok()
            })
        };
        let (Some(sum), Some(count)) = (value("_sum"), value("_count")) else {
            continue;
        };
        if count == 0.0 {
            continue;
        }
        // Cumulative buckets: the first whose count reaches 99 % of all.
        let p99 = text
            .lines()
            .filter_map(|l| {
                let rest = l.strip_prefix(&format!("{metric}_bucket{{le=\""))?;
                let (le, n) = rest.split_once("\"} ")?;
                Some((
                    le.parse::<f64>().unwrap_or(f64::INFINITY),
                    n.trim().parse::<f64>().ok()?,
                ))
            })
            .find(|&(_, n)| n >= 0.99 * count)
            .map_or(f64::NAN, |(le, _)| le * 1e3);
        let mean = 1e3 * sum / count;
        parts.push(format!("{label} {mean:.1} (p99 <= {p99:.0})"));
        json.insert(
            metric.to_string(),
            json!({"mean_ms": mean, "p99_le_ms": p99, "count": count}),
        );
    }
    (
        format!("server stages, mean ms (p99 bucket): {}", parts.join("; ")),
        Value::Object(json),
    )
}

/// The particles of every running filter together (`lantern_filter_particles`).
async fn server_particles(http: &reqwest::Client, base: &str) -> Option<f64> {
    let text = http
        .get(format!("{base}/metrics"))
        .send()
        .await
        .ok()?
        .text()
        .await
        .ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("lantern_filter_particles ")?.trim().parse::<f64>().ok())
}

/// One simulated field unit.
struct Unit {
    http: reqwest::Client,
    url: String,
    token: String,
    index: usize,
    messages: Vec<footslam::NavShoeMessage>,
    in_flight: InFlight,
}

#[derive(Default)]
struct Outcome {
    posts: usize,
    errors: usize,
    /// Messages acknowledged in the measured window.
    messages: usize,
    rtt_ms: Vec<f64>,
}

impl Unit {
    /// Posts what is due once per period from `first` (a batch if a post fell behind, as a
    /// store-and-forward unit does) until the messages run out or `until`.
    async fn post(self, first: Instant, period: Duration, measure_from: Instant, until: Option<Instant>) -> Outcome {
        let mut outcome = Outcome::default();
        let mut sent = 0;
        let mut next = first;
        while sent < self.messages.len() {
            tokio::time::sleep_until(next).await;
            let now = Instant::now();
            if until.is_some_and(|u| now >= u) {
                break;
            }
            let due = ((now - first).as_secs_f64() / period.as_secs_f64()).floor() as usize + 1;
            let batch = &self.messages[sent..due.min(self.messages.len())];
            next += period;
            if batch.is_empty() {
                continue;
            }
            {
                let mut in_flight = self.in_flight.lock().expect("in flight");
                for m in batch {
                    in_flight.insert((self.index, m.seq), now);
                }
            }
            let body = if batch.len() == 1 {
                serde_json::to_string(&batch[0])
            } else {
                serde_json::to_string(batch)
            };
            let response = self
                .http
                .post(&self.url)
                .bearer_auth(&self.token)
                .header("content-type", "application/json")
                .body(body.unwrap_or_default())
                .send()
                .await;
            let ok = matches!(&response, Ok(r) if r.status().is_success());
            if now >= measure_from {
                outcome.posts += 1;
                outcome.rtt_ms.push(now.elapsed().as_secs_f64() * 1e3);
            }
            if ok {
                if now >= measure_from {
                    outcome.messages += batch.len();
                }
                sent += batch.len();
            } else {
                // Kept for the next post; their frames are not waited for.
                outcome.errors += 1;
                let mut in_flight = self.in_flight.lock().expect("in flight");
                for m in batch {
                    in_flight.remove(&(self.index, m.seq));
                }
            }
        }
        outcome
    }
}

#[cfg(test)]
mod tests {
    use super::percentile;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), 50.0);
        assert_eq!(percentile(&v, 99.0), 99.0);
        assert_eq!(percentile(&v, 100.0), 100.0);
        assert_eq!(percentile(&[3.0], 99.0), 3.0);
        assert!(percentile(&[], 50.0).is_nan());
    }
}
