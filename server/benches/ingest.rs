//! Durable ingest over real HTTP on loopback: batches of 1,000 stored messages (a unit's
//! catch-up, or a replay of a stored walk) posted to one responder, each batch committed to
//! SQLite (WAL, synchronous = FULL) before its 200. The tracker runs 64 particles so that it
//! keeps up and the figure is the ingest path's, not the filter's.
//!
//! cargo bench -p lantern-server --bench ingest

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lantern_server::auth::Role;
use lantern_server::config::{Config, TokenConfig};
use serde_json::json;

const BATCH: u64 = 1000;

fn ingest(c: &mut Criterion) {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("runtime");
    let dir = tempfile::tempdir().expect("temp dir");
    let mut config = Config {
        database: dir.path().join("bench.db"),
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
    let (base, http) = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.expect("bind");
        let base = format!("http://{}", listener.local_addr().expect("addr"));
        tokio::spawn(lantern_server::serve(config, listener, std::future::pending()));
        let http = reqwest::Client::new();
        for _ in 0..100 {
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
        assert_eq!(r.status().as_u16(), 201);
        let r = http
            .post(format!("{base}/api/v1/incidents/1/responders"))
            .bearer_auth("bench")
            .json(&json!({"id": "r1", "callsign": "B"}))
            .send()
            .await
            .expect("responder");
        assert_eq!(r.status().as_u16(), 201);
        (base, http)
    });
    let url = format!("{base}/api/v1/incidents/1/responders/r1/messages");
    let mut next_seq = 0u64;
    let mut group = c.benchmark_group("server_ingest");
    group.throughput(Throughput::Elements(BATCH));
    group.sample_size(20);
    group.bench_function("batch_1000_durable", |b| {
        b.iter(|| {
            // A straight walk at 1 m/s, continuing from the previous batch.
            let batch: Vec<_> = (next_seq..next_seq + BATCH)
                .map(|s| json!({"seq": s, "t": s as f64, "x": (s % 1000) as f64 * 0.01, "y": 0.0, "z": 0.0, "heading": 0.0}))
                .collect();
            next_seq += BATCH;
            let reply: serde_json::Value = runtime.block_on(async {
                let r = http.post(&url).bearer_auth("bench").json(&batch).send().await.expect("post");
                r.json().await.expect("reply")
            });
            assert_eq!(reply["accepted"].as_u64(), Some(BATCH), "{reply}");
        })
    });
    group.finish();
}

criterion_group!(benches, ingest);
criterion_main!(benches);
