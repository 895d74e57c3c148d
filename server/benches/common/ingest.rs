// The ingest bench, compiled into `cargo bench -p lantern --bench ingest` (the command the
// service's documentation names) and `cargo bench -p lantern-server --bench ingest`; each names
// the test PostgreSQL helper as `crate::postgres`. (A plain comment: the file is a module of
// both benches.)
//
// Durable ingest over real HTTP on loopback, on both backends in one run: batches of 1,000
// stored messages (a unit's catch-up, or a replay of a stored walk) posted to one responder,
// each batch committed before its 200, to SQLite (WAL, synchronous = FULL) and to a real
// PostgreSQL started for the run (fsync and synchronous_commit on, its defaults; the binaries as
// in `server/tests/postgres/mod.rs`). The tracker runs 64 particles so that it keeps up and the
// figure is the ingest path's, not the filter's. After criterion's figures the run prints both
// backends side by side (batches alternated, so both see the same machine load) and their
// ratio. `RUST_LOG` (e.g. `sqlx=debug`) shows the servers' logs.

use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use lantern_server::auth::Role;
use lantern_server::config::{Config, TokenConfig};
use serde_json::json;

const BATCH: u64 = 1000;

/// A server on one backend with an incident and responder `r1`, and the next seq to post.
struct Target {
    name: &'static str,
    url: String,
    http: reqwest::Client,
    next_seq: u64,
}

impl Target {
    /// Posts the next batch: a straight walk at 1 m/s, continuing from the previous batch.
    async fn post(&mut self) {
        let batch: Vec<_> = (self.next_seq..self.next_seq + BATCH)
            .map(
                |s| json!({"seq": s, "t": s as f64, "x": (s % 1000) as f64 * 0.01, "y": 0.0, "z": 0.0, "heading": 0.0}),
            )
            .collect();
        self.next_seq += BATCH;
        let r = self
            .http
            .post(&self.url)
            .bearer_auth("bench")
            .json(&batch)
            .send()
            .await
            .expect("post");
        let reply: serde_json::Value = r.json().await.expect("reply");
        assert_eq!(reply["accepted"].as_u64(), Some(BATCH), "{}: {reply}", self.name);
    }
}

async fn start(name: &'static str, database: std::path::PathBuf) -> Target {
    let mut config = Config {
        database,
        ..Config::default()
    };
    config.filter.particles = 64;
    config.limits.requests_per_second = 100_000;
    config.limits.burst = 100_000;
    config.limits.address_requests_per_second = 100_000;
    config.limits.address_burst = 100_000;
    config.tokens = vec![TokenConfig {
        name: "admin".into(),
        role: Role::Admin,
        token: Some("bench".into()),
        sha256: None,
        responder: None,
        incident: None,
    }];
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.expect("bind");
    let base = format!("http://{}", listener.local_addr().expect("addr"));
    tokio::spawn(lantern_server::serve(config, listener, std::future::pending()));
    let http = reqwest::Client::new();
    for _ in 0..200 {
        if http
            .get(format!("{base}/readyz"))
            .send()
            .await
            .is_ok_and(|r| r.status().is_success())
        {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let incident = json!({"name": "bench", "start": {"x": 0, "y": 0, "z": 0}});
    let r = http
        .post(format!("{base}/api/v1/incidents"))
        .bearer_auth("bench")
        .json(&incident)
        .send()
        .await
        .expect("incident");
    assert_eq!(r.status().as_u16(), 201, "{name}");
    let r = http
        .post(format!("{base}/api/v1/incidents/1/responders"))
        .bearer_auth("bench")
        .json(&json!({"id": "r1", "callsign": "B"}))
        .send()
        .await
        .expect("responder");
    assert_eq!(r.status().as_u16(), 201, "{name}");
    // On PostgreSQL the incident is tracked once this server holds its lease.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    Target {
        name,
        url: format!("{base}/api/v1/incidents/1/responders/r1/messages"),
        http,
        next_seq: 0,
    }
}

pub fn ingest(c: &mut Criterion) {
    if std::env::var_os("RUST_LOG").is_some() {
        lantern_server::init_logging(false);
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("runtime");
    let dir = tempfile::tempdir().expect("temp dir");
    let pg = crate::postgres::Postgres::start();
    let mut targets = runtime.block_on(async {
        let url = pg.create_database("bench").await;
        vec![
            start("sqlite", dir.path().join("bench.db")).await,
            start("postgres", url.into()).await,
        ]
    });
    let mut group = c.benchmark_group("server_ingest");
    group.throughput(Throughput::Elements(BATCH));
    group.sample_size(20);
    for target in &mut targets {
        let id = format!("batch_1000_durable/{}", target.name);
        group.bench_function(id, |b| b.iter(|| runtime.block_on(target.post())));
    }
    group.finish();

    // Side by side: the backends take turns, batch by batch.
    const ROUNDS: usize = 30;
    let mut spent = vec![Duration::ZERO; targets.len()];
    for _ in 0..ROUNDS {
        for (target, spent) in targets.iter_mut().zip(&mut spent) {
            let started = Instant::now();
            runtime.block_on(target.post());
            *spent += started.elapsed();
        }
    }
    let rate = |d: Duration| (ROUNDS as u64 * BATCH) as f64 / d.as_secs_f64();
    let (sqlite, postgres) = (rate(spent[0]), rate(spent[1]));
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "ingest side by side on {} ({cores} cores), {ROUNDS} batches of {BATCH} each, taking turns:\n  \
         sqlite   {sqlite:>9.0} messages/s ({:.1} ms a batch)\n  postgres {postgres:>9.0} messages/s ({:.1} ms a batch)\n  \
         postgres/sqlite time ratio {:.2} (target: within 2)",
        host.trim(),
        spent[0].as_secs_f64() * 1000.0 / ROUNDS as f64,
        spent[1].as_secs_f64() * 1000.0 / ROUNDS as f64,
        spent[1].as_secs_f64() / spent[0].as_secs_f64(),
    );
}
