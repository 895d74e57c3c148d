//! `lantern bench soak`: the real release server under N field units for M simulated minutes
//! with the faults of a real incident injected, and one `kill -9` of the server halfway
//! (restarted on the same folder and database), measured from the outside.
//!
//! A field unit here is a store-and-forward unit: it keeps every message until a 2xx reply
//! acknowledges it and posts what it holds once per simulated second. The faults, drawn from
//! the seed:
//! - **radio gaps**: a unit's link drops for 10-90 s; what it held goes as one catch-up batch;
//! - **duplicate bursts**: a post sent again 2-4 times (the acknowledgements were lost);
//! - **unit resets**: a unit's counter restarts at 0; the server rejects the reused seqs, the
//!   unit reads `last_seq` from the reply and continues after it (docs/api.md, "seq jumps");
//! - **slow websocket readers**: commanders who read a frame every 2 s (the server must drop
//!   or re-snapshot them, never slow the others);
//! - **one kill -9** of the server; the units post to the restarted one (503 until replayed).
//!
//! It reports messages acknowledged and then missing from the database (must be 0), trackers
//! stalled at the end (must be 0), the POST -> websocket latency (p99 over all and outside the
//! restart), and the server's resident memory over time and its peak. The simulated clock can
//! run faster than real time (`--speed`): the server fuses by the messages' own `t` and checks
//! no message time against its wall clock, so a faster run only makes the load heavier.

use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, RwLock};
use std::time::Duration;

use anyhow::Context;
use futures_util::StreamExt;
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, RngExt, SeedableRng};
use serde_json::{Value, json};
use tokio::time::Instant;
use tokio_tungstenite::tungstenite::Message;

use super::bench::{
    ServerProcess, ServerSettings, bench_tokens, load_average, percentile, server_metrics, server_stages, unit_messages,
};
use super::demo::{Client, upload_office};

#[derive(clap::Args, Clone)]
pub struct SoakArgs {
    /// Simulated field units (responders of one incident).
    #[arg(long, default_value_t = 100)]
    units: usize,
    /// Simulated minutes per unit.
    #[arg(long, default_value_t = 30.0)]
    minutes: f64,
    /// Simulated seconds per real second (1 = real time).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// When the server is killed (-9) and restarted, as a fraction of the run (none if >= 1).
    #[arg(long, default_value_t = 0.5)]
    kill_at: f64,
    /// Radio gaps per unit per simulated hour.
    #[arg(long, default_value_t = 4.0)]
    gaps_per_hour: f64,
    /// Duplicate bursts per unit per simulated hour.
    #[arg(long, default_value_t = 6.0)]
    duplicates_per_hour: f64,
    /// Units whose counter resets once during the run.
    #[arg(long, default_value_t = 5)]
    resets: usize,
    /// Websocket readers that read one frame every 2 s.
    #[arg(long, default_value_t = 3)]
    slow_readers: usize,
    /// Real seconds between two readings of the server's memory.
    #[arg(long, default_value_t = 30.0)]
    sample_seconds: f64,
    /// Real seconds to wait, after the last post, for every tracker to fuse.
    #[arg(long, default_value_t = 120.0)]
    drain_seconds: f64,
    /// The p99 POST -> frame target, milliseconds.
    #[arg(long, default_value_t = 250.0)]
    target_ms: f64,
    /// `trackers.workers` of the server (0 = one per core).
    #[arg(long, default_value_t = 0)]
    workers: usize,
    /// Folder for the server's database (default: the system's temporary folder).
    #[arg(long)]
    data_dir: Option<PathBuf>,
    /// The `lantern` binary to run as the server (default: this one).
    #[arg(long)]
    server: Option<PathBuf>,
    /// Append the run's figures as one JSON line to this file (docs/formats.md, "Soak report").
    #[arg(long)]
    json: Option<PathBuf>,
    /// Seed of the units' phases, sensor errors and faults.
    #[arg(long, default_value_t = 7)]
    seed: u64,
}

/// Everything the units, readers and the clock share.
#[derive(Default)]
struct Shared {
    /// The server's address (a new port after the restart).
    base: RwLock<String>,
    /// Send times of messages awaiting their frame, by (unit, seq).
    in_flight: Mutex<HashMap<(usize, u64), Instant>>,
    /// (real seconds since the start, ms) per frame.
    latencies: Mutex<Vec<(f64, f64)>>,
    /// The restart's window, real seconds since the start: the kill to 10 s after ready.
    restart: Mutex<Option<(f64, f64)>>,
    frames: Mutex<usize>,
    /// Messages awaiting their frame when the server was killed.
    orphaned: Mutex<usize>,
    reconnects: Mutex<usize>,
    slow_closed: Mutex<usize>,
}

impl Shared {
    fn base(&self) -> String {
        self.base.read().expect("base").clone()
    }
}

/// What one unit did.
#[derive(Default)]
struct Outcome {
    posts: usize,
    failed_posts: usize,
    duplicate_posts: usize,
    gaps: usize,
    reset: bool,
    /// Messages acknowledged and expected in the database, as (seq, t).
    stored: Vec<(u64, f64)>,
    /// Acknowledged but not stored: a reused seq after the reset, told to the unit.
    told_reused: usize,
    rejected: usize,
    last_seq: Option<u64>,
}

pub fn run(args: SoakArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.units > 0, "--units must be > 0");
    anyhow::ensure!(
        args.speed > 0.0 && args.speed.is_finite() && args.minutes > 0.0 && args.minutes.is_finite(),
        "--speed and --minutes must be positive numbers"
    );
    anyhow::ensure!(
        args.sample_seconds > 0.0 && args.sample_seconds.is_finite(),
        "--sample-seconds must be a positive number"
    );
    anyhow::ensure!(args.resets <= args.units, "--resets must be at most --units");
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    let report = runtime.block_on(soak(&args))?;
    for line in &report.lines {
        println!("{line}");
    }
    if let Some(path) = &args.json {
        let mut file = std::fs::OpenOptions::new().create(true).append(true).open(path)?;
        writeln!(file, "{}", report.json)?;
    }
    anyhow::ensure!(
        report.lost == 0 && report.stalled == 0,
        "{} acknowledged messages lost, {} trackers stalled",
        report.lost,
        report.stalled
    );
    Ok(())
}

struct Report {
    lines: Vec<String>,
    json: Value,
    lost: usize,
    stalled: usize,
}

async fn soak(args: &SoakArgs) -> anyhow::Result<Report> {
    let n = args.units;
    let (admin, commander, field, tokens) = bench_tokens(n);
    // The shipped filter defaults (config/filter.toml): the soak measures the product as it ships.
    let settings = ServerSettings {
        binary: args.server.as_deref(),
        data_dir: args.data_dir.as_deref(),
        tables: format!("[trackers]\nworkers = {}", args.workers),
    };
    let server = ServerProcess::start(&settings, &tokens)?;
    let http = reqwest::Client::new();
    let client = Client {
        http: http.clone(),
        base: server.base.clone(),
        token: admin,
    };
    upload_office(&client).await?;
    let plan = sim::building::office();
    let walks = [
        sim::walks::short_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?,
        sim::walks::long_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?,
    ];
    let incident = client
        .create_incident(
            json!({"name": format!("soak {n}"), "building": "office"}),
            &walks[0].start,
        )
        .await?;
    for i in 0..n {
        let body = json!({"id": format!("r{i}"), "callsign": format!("Unit {i}")});
        client.create_responder(incident, body, &walks[i % 2].start).await?;
    }
    let seconds = (args.minutes * 60.0).ceil() as usize;
    let period = Duration::from_secs_f64(1.0 / args.speed);
    let run_real = period.mul_f64(seconds as f64);

    let shared = Arc::new(Shared::default());
    *shared.base.write().expect("base") = server.base.clone();
    let server = Arc::new(Mutex::new(server));
    let start = Instant::now() + Duration::from_millis(500);
    let since = move |at: Instant| at.saturating_duration_since(start).as_secs_f64();

    let reader = tokio::spawn(commander_reader(shared.clone(), incident, commander.clone(), start));
    let slow: Vec<_> = (0..args.slow_readers)
        .map(|_| tokio::spawn(slow_reader(shared.clone(), incident, commander.clone())))
        .collect();

    // The faults of each unit, drawn before the clock starts.
    let mut rng = rand::rngs::StdRng::seed_from_u64(args.seed);
    let mut reset_units: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        reset_units.swap(i, rng.random_range(0..=i));
    }
    reset_units.truncate(args.resets);
    let bar = ProgressBar::new(seconds as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} simulated s  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut units = Vec::new();
    for (i, secret) in field.iter().enumerate() {
        let unit = Unit {
            index: i,
            url_path: format!("/api/v1/incidents/{incident}/responders/r{i}/messages"),
            token: secret.clone(),
            messages: unit_messages(&walks, i, args.seed, seconds),
            phase: period.mul_f64(rng.random::<f64>()),
            gaps: faults(&mut rng, seconds, args.gaps_per_hour, 10..=90),
            duplicates: faults(&mut rng, seconds, args.duplicates_per_hour, 0..=0)
                .into_iter()
                .map(|(at, _)| at)
                .collect(),
            reset_at: reset_units
                .contains(&i)
                .then(|| rng.random_range(seconds / 10..seconds * 9 / 10)),
            seed: rng.next_u64(),
        };
        let (http, shared) = (http.clone(), shared.clone());
        let bar = (i == 0).then(|| bar.clone());
        units.push(tokio::spawn(unit.post(http, shared, start, period, bar)));
    }

    // The kill -9, then the restart on the same folder, and the time until it is ready.
    let killer = (args.kill_at < 1.0).then(|| {
        let (server, shared, http) = (server.clone(), shared.clone(), http.clone());
        let at = start + run_real.mul_f64(args.kill_at.max(0.0));
        tokio::spawn(async move {
            tokio::time::sleep_until(at).await;
            let killed = Instant::now();
            // Messages awaiting a frame at the kill: the restarted server's replay fuses them
            // again, minutes later; those frames time the replay, not a POST, so they are
            // counted apart.
            let orphaned = {
                let mut in_flight = shared.in_flight.lock().expect("in flight");
                let n = in_flight.len();
                in_flight.clear();
                n
            };
            *shared.orphaned.lock().expect("orphaned") = orphaned;
            let restarted = {
                let server = server.clone();
                tokio::task::spawn_blocking(move || {
                    let mut s = server.lock().expect("server");
                    s.kill9_and_restart().map(|()| s.base.clone())
                })
                .await?
            }?;
            *shared.base.write().expect("base") = restarted.clone();
            loop {
                if let Ok(r) = http.get(format!("{restarted}/readyz")).send().await
                    && r.status().is_success()
                {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
            let ready = Instant::now();
            *shared.restart.lock().expect("restart") = Some((since(killed), since(ready) + 10.0));
            anyhow::Ok((ready - killed).as_secs_f64())
        })
    });

    // The server's memory over time, and the progress line.
    let memory: Arc<Mutex<Vec<(f64, f64)>>> = Arc::default();
    let peak = Arc::new(Mutex::new(0.0f64));
    let sampler = {
        let (server, memory, peak, shared, bar) = (
            server.clone(),
            memory.clone(),
            peak.clone(),
            shared.clone(),
            bar.clone(),
        );
        let every = Duration::from_secs_f64(args.sample_seconds);
        tokio::spawn(async move {
            let mut at = start;
            loop {
                tokio::time::sleep_until(at).await;
                let (rss, hwm) = server.lock().expect("server").memory_mb();
                if rss.is_finite() {
                    memory.lock().expect("memory").push((since(Instant::now()), rss));
                    let mut p = peak.lock().expect("peak");
                    *p = p.max(hwm).max(rss);
                }
                let mut l: Vec<f64> = shared
                    .latencies
                    .lock()
                    .expect("latencies")
                    .iter()
                    .map(|l| l.1)
                    .collect();
                l.sort_by(f64::total_cmp);
                bar.set_message(format!(
                    "frames {}  p99 {:.0} ms  RSS {rss:.0} MB  load {}",
                    shared.frames.lock().expect("frames"),
                    percentile(&l, 99.0),
                    load_average()
                ));
                at += every;
            }
        })
    };

    let load_before = load_average();
    let mut outcomes = Vec::new();
    for unit in units {
        outcomes.push(unit.await?);
    }
    bar.finish();
    let restart_s = match killer {
        Some(k) => Some(k.await??),
        None => None,
    };

    // Every tracker must fuse its last acknowledged message.
    let base = shared.base();
    let deadline = Instant::now() + Duration::from_secs_f64(args.drain_seconds);
    let stalled = loop {
        let states: Value = http
            .get(format!("{base}/api/v1/incidents/{incident}/positions"))
            .bearer_auth(&commander)
            .send()
            .await?
            .json()
            .await?;
        let fused: HashMap<String, u64> = states
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|s| Some((s["id"].as_str()?.to_string(), s["seq"].as_u64()?)))
                    .collect()
            })
            .unwrap_or_default();
        let behind: Vec<usize> = outcomes
            .iter()
            .enumerate()
            .filter(|(i, o)| o.last_seq.is_some() && fused.get(&format!("r{i}")) != o.last_seq.as_ref())
            .map(|(i, _)| i)
            .collect();
        if behind.is_empty() || Instant::now() > deadline {
            break behind;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    };
    let drained = Instant::now();
    tokio::time::sleep(Duration::from_secs(1)).await;
    sampler.abort();
    reader.abort();
    for s in slow {
        s.abort();
    }
    let (update_ms, wait_ms, filter_mb) = server_metrics(&http, &base).await;
    // The restarted server's: its counters start at the restart.
    let stages = server_stages(&http, &base).await;
    let (rss_end, hwm) = server.lock().expect("server").memory_mb();
    let peak_mb = peak.lock().expect("peak").max(hwm);
    let load_after = load_average();

    // Every acknowledged message must be in the database, with its content.
    let dir = server.lock().expect("server").dir().to_path_buf();
    let store = lantern_server::store::Store::open(&dir.join("lantern.db")).await?;
    let stored = store
        .incident_messages(incident)
        .await
        .context("reading the stored messages")?;
    let in_db: HashMap<(String, u64), f64> = stored
        .into_iter()
        .flat_map(|(r, messages)| {
            messages
                .into_iter()
                .map(move |m| ((r.clone(), m.message.seq), m.message.t))
        })
        .collect();
    let mut acknowledged = 0;
    let mut lost = Vec::new();
    for (i, o) in outcomes.iter().enumerate() {
        acknowledged += o.stored.len() + o.told_reused;
        for &(seq, t) in &o.stored {
            if in_db.get(&(format!("r{i}"), seq)) != Some(&t) {
                lost.push((i, seq));
            }
        }
    }

    let restart_window = *shared.restart.lock().expect("restart");
    let latencies = std::mem::take(&mut *shared.latencies.lock().expect("latencies"));
    let mut all: Vec<f64> = latencies.iter().map(|l| l.1).collect();
    let mut steady: Vec<f64> = latencies
        .iter()
        .filter(|(at, _)| restart_window.is_none_or(|(from, to)| *at < from || *at > to))
        .map(|l| l.1)
        .collect();
    all.sort_by(f64::total_cmp);
    steady.sort_by(f64::total_cmp);
    let missing_frames = shared.in_flight.lock().expect("in flight").len();
    let orphaned = *shared.orphaned.lock().expect("orphaned");
    let mut before_kill: Vec<f64> = latencies
        .iter()
        .filter(|(at, _)| restart_window.is_none_or(|(from, _)| *at < from))
        .map(|l| l.1)
        .collect();
    before_kill.sort_by(f64::total_cmp);
    let memory = std::mem::take(&mut *memory.lock().expect("memory"));
    let sum = |f: fn(&Outcome) -> usize| outcomes.iter().map(f).sum::<usize>();
    let (posts, failed, dup_posts, gaps) = (
        sum(|o| o.posts),
        sum(|o| o.failed_posts),
        sum(|o| o.duplicate_posts),
        sum(|o| o.gaps),
    );
    let resets = outcomes.iter().filter(|o| o.reset).count();
    let told_reused = sum(|o| o.told_reused);
    let rejected = sum(|o| o.rejected);
    // Flat after warm-up: the last third's mean against the second third's.
    let third = |k: usize| {
        let len = memory.len();
        let part = &memory[len * k / 3..len * (k + 1) / 3];
        part.iter().map(|m| m.1).sum::<f64>() / part.len().max(1) as f64
    };
    let real_s = (drained - start).as_secs_f64();
    let frames = *shared.frames.lock().expect("frames");
    let reconnects = *shared.reconnects.lock().expect("reconnects");
    let slow_closed = *shared.slow_closed.lock().expect("slow closed");
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
    let lines = vec![
        format!(
            "soak: {n} units x {} simulated min at {}x real time ({real_s:.0} s), seed {}, load {load_before} -> {load_after}",
            args.minutes, args.speed, args.seed
        ),
        format!(
            "faults: {gaps} radio gaps, {dup_posts} duplicate posts, {resets} unit resets, {} slow readers (closed or re-snapshotted {slow_closed} times), kill -9 {}",
            args.slow_readers,
            restart_s.map_or("none".to_string(), |s| format!(
                "at {:.0}% (ready again after {s:.1} s)",
                100.0 * args.kill_at
            )),
        ),
        format!(
            "posts {posts} ({failed} failed and retried), messages acknowledged {acknowledged} (rejected {rejected}, of them reused seqs after a reset {told_reused})"
        ),
        format!(
            "acknowledged-lost: {}   trackers stalled: {}   frames {frames} ({missing_frames} never came, {orphaned} awaited at the kill), websocket reconnects {reconnects}",
            lost.len(),
            stalled.len()
        ),
        format!(
            "POST -> websocket ms: p50 {:.1}  p99 {:.1}  max {:.1}; outside the restart: p50 {:.1}  p99 {:.1}; before the kill: p50 {:.1}  p99 {:.1} (target <= {})",
            percentile(&all, 50.0),
            percentile(&all, 99.0),
            percentile(&all, 100.0),
            percentile(&steady, 50.0),
            percentile(&steady, 99.0),
            percentile(&before_kill, 50.0),
            percentile(&before_kill, 99.0),
            args.target_ms
        ),
        format!(
            "server RSS: peak {peak_mb:.0} MB, end {rss_end:.0} MB, mean of the 2nd third {:.0} MB, last third {:.0} MB; filters {} MB; update/wait mean {}/{} ms",
            third(1),
            third(2),
            filter_mb.map_or("-".to_string(), |v| format!("{v:.0}")),
            ms(update_ms),
            ms(wait_ms)
        ),
        format!("after the restart, {}", stages.0),
        format!(
            "RSS over time (real s: MB): {}",
            memory
                .iter()
                .map(|(t, mb)| format!("{t:.0}: {mb:.0}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    ];
    if !lost.is_empty() {
        eprintln!("lost (unit, seq), first 20: {:?}", &lost[..lost.len().min(20)]);
    }
    if !stalled.is_empty() {
        eprintln!("stalled units: {stalled:?}");
    }
    let mut json = json!({
        "units": n, "minutes": args.minutes, "speed": args.speed, "seed": args.seed, "real_seconds": real_s,
        "kill_at": args.kill_at, "restart_ready_s": restart_s,
        "gaps": gaps, "duplicate_posts": dup_posts, "resets": resets, "slow_readers": args.slow_readers,
        "slow_reader_closes": slow_closed,
        "posts": posts, "failed_posts": failed, "acknowledged": acknowledged, "rejected": rejected,
        "reused_after_reset": told_reused, "acknowledged_lost": lost.len(), "trackers_stalled": stalled.len(),
        "frames": frames, "frames_missing": missing_frames, "reconnects": reconnects,
        "p50_ms": percentile(&all, 50.0), "p99_ms": percentile(&all, 99.0), "max_ms": percentile(&all, 100.0),
        "steady_p99_ms": percentile(&steady, 99.0), "target_ms": args.target_ms,
        "peak_rss_mb": peak_mb, "end_rss_mb": rss_end, "filter_mb": filter_mb,
        "rss_mb": memory.iter().map(|(t, mb)| json!({"s": t, "mb": mb})).collect::<Vec<_>>(),
        "update_mean_ms": update_ms, "wait_mean_ms": wait_ms,
        "load_before": load_before, "load_after": load_after,
    });
    json["frames_awaited_at_kill"] = json!(orphaned);
    json["before_kill_p99_ms"] = json!(percentile(&before_kill, 99.0));
    json["stages_after_restart"] = stages.1;
    drop(server);
    Ok(Report {
        lines,
        json,
        lost: lost.len(),
        stalled: stalled.len(),
    })
}

/// Start times (simulated seconds) and lengths of faults at `per_hour` on average.
fn faults(
    rng: &mut rand::rngs::StdRng,
    seconds: usize,
    per_hour: f64,
    length: std::ops::RangeInclusive<usize>,
) -> Vec<(usize, usize)> {
    let chance = per_hour / 3600.0;
    let mut faults = Vec::new();
    for at in 0..seconds {
        if rng.random::<f64>() < chance {
            faults.push((at, rng.random_range(length.clone())));
        }
    }
    faults
}

/// One store-and-forward field unit and its faults.
struct Unit {
    index: usize,
    url_path: String,
    token: String,
    messages: Vec<footslam::NavShoeMessage>,
    phase: Duration,
    /// (simulated second, length) of each radio gap.
    gaps: Vec<(usize, usize)>,
    /// Simulated seconds whose post is sent again 2-4 times.
    duplicates: Vec<usize>,
    reset_at: Option<usize>,
    seed: u64,
}

impl Unit {
    async fn post(
        self,
        http: reqwest::Client,
        shared: Arc<Shared>,
        start: Instant,
        period: Duration,
        bar: Option<ProgressBar>,
    ) -> Outcome {
        let mut rng = rand::rngs::StdRng::seed_from_u64(self.seed);
        let mut outcome = Outcome::default();
        let mut held: Vec<footslam::NavShoeMessage> = Vec::new();
        let mut next_seq = 0u64;
        let mut silent_until = 0;
        for (k, m) in self.messages.iter().enumerate() {
            tokio::time::sleep_until(start + self.phase + period.mul_f64(k as f64)).await;
            if let Some(b) = &bar {
                b.set_position(k as u64 + 1);
            }
            if self.reset_at == Some(k) {
                next_seq = 0;
                outcome.reset = true;
            }
            held.push(footslam::NavShoeMessage { seq: next_seq, ..*m });
            next_seq += 1;
            if let Some(&(_, len)) = self.gaps.iter().find(|g| g.0 == k) {
                silent_until = k + len;
                outcome.gaps += 1;
            }
            if k < silent_until && k + 1 < self.messages.len() {
                continue;
            }
            let body = if held.len() == 1 {
                serde_json::to_string(&held[0])
            } else {
                serde_json::to_string(&held)
            }
            .unwrap_or_default();
            let sent = Instant::now();
            {
                let mut in_flight = shared.in_flight.lock().expect("in flight");
                for h in &held {
                    in_flight.insert((self.index, h.seq), sent);
                }
            }
            outcome.posts += 1;
            let Some(reply) = self.send(&http, &shared, &body).await else {
                // Kept for the next post (the server is down or replaying).
                outcome.failed_posts += 1;
                continue;
            };
            let rejected: HashMap<u64, String> = reply["rejected"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|r| Some((r["seq"].as_u64()?, r["reason"].as_str()?.to_string())))
                        .collect()
                })
                .unwrap_or_default();
            outcome.rejected += rejected.len();
            {
                let mut in_flight = shared.in_flight.lock().expect("in flight");
                for h in &held {
                    match rejected.get(&h.seq).map(String::as_str) {
                        Some("seq_reused") => {
                            outcome.told_reused += 1;
                        }
                        _ => outcome.stored.push((h.seq, h.t)),
                    }
                    if rejected.contains_key(&h.seq) {
                        in_flight.remove(&(self.index, h.seq));
                    }
                }
            }
            let duplicates = reply["duplicates"].as_u64().unwrap_or(0);
            if duplicates as usize == held.len() {
                // A retry of a post the dead server had committed: no new frames come.
                let mut in_flight = shared.in_flight.lock().expect("in flight");
                for h in &held {
                    in_flight.remove(&(self.index, h.seq));
                }
            }
            if let Some(last) = reply["last_seq"].as_u64() {
                outcome.last_seq = Some(last);
                // A reset counter: continue after the server's last seq (docs/api.md).
                if !rejected.is_empty() && last >= next_seq {
                    next_seq = last + 1;
                }
            }
            if self.duplicates.contains(&k) {
                for _ in 0..rng.random_range(2..=4) {
                    outcome.duplicate_posts += 1;
                    let _ = self.send(&http, &shared, &body).await;
                }
            }
            held.clear();
        }
        outcome
    }

    /// One POST; the reply of a 2xx, `None` otherwise.
    async fn send(&self, http: &reqwest::Client, shared: &Shared, body: &str) -> Option<Value> {
        let response = http
            .post(format!("{}{}", shared.base(), self.url_path))
            .bearer_auth(&self.token)
            .header("content-type", "application/json")
            .body(body.to_string())
            .timeout(Duration::from_secs(30))
            .send()
            .await
            .ok()?;
        if !response.status().is_success() {
            return None;
        }
        response.json().await.ok()
    }
}

/// The measured commander: times every frame against its message's POST, reconnects when the
/// server goes away.
async fn commander_reader(shared: Arc<Shared>, incident: i64, commander: String, start: Instant) {
    loop {
        let url = format!(
            "{}/api/v1/incidents/{incident}/live?token={commander}",
            shared.base().replace("http://", "ws://")
        );
        let Ok((mut ws, _)) = tokio_tungstenite::connect_async(url).await else {
            tokio::time::sleep(Duration::from_millis(200)).await;
            continue;
        };
        while let Some(Ok(frame)) = ws.next().await {
            let Message::Text(text) = frame else { continue };
            let arrived = Instant::now();
            let Ok(v) = serde_json::from_str::<Value>(&text) else {
                continue;
            };
            let r = &v["responder"];
            let (Some(id), Some(seq)) = (r["id"].as_str(), r["seq"].as_u64()) else {
                continue;
            };
            let Some(i) = id.strip_prefix('r').and_then(|i| i.parse::<usize>().ok()) else {
                continue;
            };
            *shared.frames.lock().expect("frames") += 1;
            if let Some(sent) = shared.in_flight.lock().expect("in flight").remove(&(i, seq)) {
                let at = arrived.saturating_duration_since(start).as_secs_f64();
                shared
                    .latencies
                    .lock()
                    .expect("latencies")
                    .push((at, (arrived - sent).as_secs_f64() * 1e3));
            }
        }
        *shared.reconnects.lock().expect("reconnects") += 1;
    }
}

/// A commander on a bad link: one frame every 2 s; counts how often the server closes it or
/// sends it a fresh snapshot because it fell behind.
async fn slow_reader(shared: Arc<Shared>, incident: i64, commander: String) {
    loop {
        let url = format!(
            "{}/api/v1/incidents/{incident}/live?token={commander}",
            shared.base().replace("http://", "ws://")
        );
        let Ok((mut ws, _)) = tokio_tungstenite::connect_async(url).await else {
            tokio::time::sleep(Duration::from_millis(500)).await;
            continue;
        };
        let mut first = true;
        while let Some(Ok(frame)) = ws.next().await {
            if let Message::Text(text) = &frame
                && !first
                && text.contains("\"snapshot\"")
            {
                *shared.slow_closed.lock().expect("slow closed") += 1;
            }
            first = false;
            tokio::time::sleep(Duration::from_secs(2)).await;
        }
        *shared.slow_closed.lock().expect("slow closed") += 1;
    }
}
