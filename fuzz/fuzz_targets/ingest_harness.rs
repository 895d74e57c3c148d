//! The ingest path under hostile input: bytes are read as a field unit's misbehaviour (walks,
//! radio gaps, duplicate bursts, counter resets, seq jumps, position jumps, reordered batches,
//! mangled JSON) and posted to the real server (`lantern_server::serve` in this process, on a
//! loopback port and a fresh SQLite database), whose handler admits, stores and hands the
//! messages to the real trackers.
//!
//! After every post and every input it checks what the issue promises:
//! - no panic, and every reply is 2xx or a 4xx problem-details body (`application/problem+json`
//!   with the status and a message); never a 5xx;
//! - every message of a 2xx reply is stored (accepted, duplicate or rejected with its reason),
//!   and the rows added are the accepted plus the rejected ones kept for the record;
//! - the tracker never stalls: each responder's live position reaches the last accepted seq the
//!   replies named, with finite coordinates;
//! - every filter update took at most a second (`lantern_tracker_update_seconds`).
//!
//! One function, [`Ingest::run`], serves the libFuzzer target (`fuzz_targets/ingest.rs`) and
//! the bounded, seeded run of `cargo test` (`server/tests/ingest_fuzz.rs`). Each input gets a
//! fresh incident, so a failing input replays on its own.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

/// Field units of one input: r1 and r2, each with its bound token.
const RESPONDERS: [&str; 2] = ["r1", "r2"];
const ADMIN: &str = "fuzz-admin-4b1f0c9e";
const COMMANDER: &str = "fuzz-commander-77d2a1";
const FIELD: [&str; 2] = ["fuzz-field-r1-0e93", "fuzz-field-r2-5c21"];

/// The longest a responder may take to fuse its last accepted message before it counts as
/// stalled (the review's stalls were 10 s and for ever).
const STALL: Duration = Duration::from_secs(15);

/// The bytes of one input, read as small numbers; zeros once they run out.
struct Input<'a> {
    data: &'a [u8],
    at: usize,
}

impl Input<'_> {
    fn byte(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }

    fn more(&self) -> bool {
        self.at < self.data.len()
    }

    fn pick<T: Copy>(&mut self, choices: &[T]) -> T {
        choices[self.byte() as usize % choices.len()]
    }
}

/// What a field unit believes: its own counter, clock and drifting position.
#[derive(Clone)]
struct Unit {
    seq: u64,
    t: f64,
    x: f64,
    y: f64,
    heading: f64,
    /// The last accepted seq the server's replies named.
    last_seq: Option<u64>,
    /// The body of the last structured post (for duplicate bursts).
    last_body: Option<Value>,
}

impl Unit {
    fn new() -> Unit {
        Unit {
            seq: 0,
            t: 0.0,
            x: 0.0,
            y: 0.0,
            heading: 0.0,
            last_seq: None,
            last_body: None,
        }
    }

    /// One step of about a metre a second along the heading, the heading turned by `turn`.
    fn step(&mut self, turn: u8, dt: f64) -> Value {
        self.heading = wrap(self.heading + (f64::from(turn) - 127.5) / 127.5 * 0.8);
        self.t += dt;
        self.x += dt.min(1e6) * 0.9 * self.heading.cos();
        self.y += dt.min(1e6) * 0.9 * self.heading.sin();
        let m = self.message();
        self.seq = self.seq.wrapping_add(1);
        m
    }

    fn message(&self) -> Value {
        json!({"seq": self.seq, "t": self.t, "x": self.x, "y": self.y, "z": 0.0, "heading": self.heading})
    }
}

fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a.rem_euclid(tau);
    if w > std::f64::consts::PI { w - tau } else { w }
}

/// One post of an input: its body, and the seqs it carries if it is well formed.
struct Post {
    responder: usize,
    token: usize,
    body: String,
    seqs: Option<Vec<u64>>,
}

/// The real server, started once per process, and what the checks need to reach it.
pub struct Ingest {
    runtime: tokio::runtime::Runtime,
    dir: std::path::PathBuf,
    base: String,
    http: reqwest::Client,
    pub inputs: usize,
    pub posts: usize,
    /// Replies by status, and messages acknowledged (accepted, duplicate or rejected and kept).
    pub statuses: BTreeMap<u16, usize>,
    pub acknowledged: usize,
}

impl Ingest {
    /// Starts the server in this process: `particles` per filter, shipped limits otherwise
    /// (`batch_messages`, `seq_jump`, `catch_up`, the extents), rate limits out of the way.
    pub fn start(particles: usize) -> Ingest {
        let dir = std::env::temp_dir().join(format!("lantern-ingest-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("fuzz folder");
        let mut config = format!(
            "listen = \"127.0.0.1:0\"\ndatabase = {:?}\ndata_dir = {:?}\nweb_dir = {:?}\n\n\
             [limits]\nrequests_per_second = 1000000\nburst = 1000000\n\
             address_requests_per_second = 1000000\naddress_burst = 1000000\n\n\
             [filter]\nparticles = {particles}\n\n\
             [[tokens]]\nname = \"admin\"\nrole = \"admin\"\ntoken = \"{ADMIN}\"\n\n\
             [[tokens]]\nname = \"commander\"\nrole = \"commander\"\ntoken = \"{COMMANDER}\"\n",
            dir.join("lantern.db"),
            dir.join("assets"),
            dir.join("web"),
        );
        for (r, t) in RESPONDERS.iter().zip(FIELD) {
            config.push_str(&format!(
                "\n[[tokens]]\nname = \"field-{r}\"\nrole = \"field\"\ntoken = \"{t}\"\nresponder = \"{r}\"\n"
            ));
        }
        let path = dir.join("server.toml");
        std::fs::write(&path, config).expect("fuzz config");
        let config = lantern_server::Config::load(Some(&path)).expect("fuzz config loads");
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("runtime");
        let base = runtime.block_on(async {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.expect("bind");
            let base = format!("http://{}", listener.local_addr().expect("address"));
            tokio::spawn(async move {
                if let Err(e) = lantern_server::serve(config, listener, std::future::pending()).await {
                    panic!("the server stopped: {e:#}");
                }
            });
            base
        });
        let ingest = Ingest {
            runtime,
            dir,
            base,
            http: reqwest::Client::new(),
            inputs: 0,
            posts: 0,
            statuses: BTreeMap::new(),
            acknowledged: 0,
        };
        ingest.runtime.block_on(ingest.wait_ready());
        ingest
    }

    async fn wait_ready(&self) {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            if let Ok(r) = self.http.get(format!("{}/readyz", self.base)).send().await
                && r.status().is_success()
            {
                return;
            }
            assert!(Instant::now() < deadline, "the server never became ready");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// One input: a fresh incident with r1 and r2, the posts the bytes describe, then the checks.
    pub fn run(&mut self, data: &[u8]) {
        self.inputs += 1;
        let posts = plan(data);
        self.posts += posts.len();
        let (statuses, acknowledged) = self.runtime.block_on(self.check(posts));
        for s in statuses {
            *self.statuses.entry(s).or_default() += 1;
        }
        self.acknowledged += acknowledged;
    }

    /// The replies' statuses and the messages they acknowledged.
    async fn check(&self, posts: Vec<Post>) -> (Vec<u16>, usize) {
        let mut statuses = Vec::new();
        let mut acknowledged = 0;
        let incident = self.incident().await;
        let mut last_seq: [Option<u64>; 2] = [None, None];
        for post in posts {
            let before = self.stored(incident, post.responder).await;
            let url = format!(
                "{}/api/v1/incidents/{incident}/responders/{}/messages",
                self.base, RESPONDERS[post.responder]
            );
            let response = self
                .http
                .post(url)
                .bearer_auth(FIELD[post.token])
                .header("content-type", "application/json")
                .body(post.body.clone())
                .send()
                .await
                .expect("the server answers");
            let status = response.status().as_u16();
            let content_type = response
                .headers()
                .get("content-type")
                .and_then(|v| v.to_str().ok())
                .unwrap_or("")
                .to_string();
            let text = response.text().await.expect("a body");
            statuses.push(status);
            assert!(
                (200..300).contains(&status) || (400..500).contains(&status),
                "{status} for {}: {text}",
                shorten(&post.body)
            );
            if status >= 400 {
                assert_eq!(content_type, "application/problem+json", "{status}: {text}");
                let problem: Value = serde_json::from_str(&text).expect("a problem-details body");
                assert_eq!(problem["status"].as_u64(), Some(u64::from(status)), "{text}");
                assert!(
                    problem["message"].as_str().is_some_and(|m| !m.is_empty()),
                    "a message naming the problem: {text}"
                );
                continue;
            }
            assert_eq!(
                post.token, post.responder,
                "a field token posted for another responder: {text}"
            );
            let reply: lantern_server::ingest::IngestReply = serde_json::from_str(&text).expect("an ingest reply");
            let after = self.stored(incident, post.responder).await;
            let kept = reply
                .rejected
                .iter()
                .filter(|r| r.reason != lantern_server::admit::Skip::SeqReused)
                .count();
            assert_eq!(
                after.len() - before.len(),
                reply.accepted + kept,
                "rows added = accepted + rejected kept, for {}: {text}",
                shorten(&post.body)
            );
            if let Some(seqs) = &post.seqs {
                for seq in seqs {
                    assert!(after.contains(seq), "seq {seq} of a 2xx post is not stored: {text}");
                }
            }
            acknowledged += after.len() - before.len() + reply.duplicates;
            if reply.last_seq.is_some() {
                last_seq[post.responder] = reply.last_seq;
            }
        }
        for (i, seq) in last_seq.iter().enumerate() {
            if let Some(seq) = seq {
                self.wait_fused(incident, i, *seq).await;
            }
        }
        self.updates_within_a_second().await;
        (statuses, acknowledged)
    }

    async fn incident(&self) -> i64 {
        let body = json!({"name": "fuzz", "start": {"x": 0.0, "y": 0.0, "z": 0.0, "heading": 0.0, "level": 0}});
        let created = self.json("/api/v1/incidents", body).await;
        let id = created["id"].as_i64().expect("incident id");
        for r in RESPONDERS {
            self.json(
                &format!("/api/v1/incidents/{id}/responders"),
                json!({"id": r, "callsign": r}),
            )
            .await;
        }
        id
    }

    async fn json(&self, path: &str, body: Value) -> Value {
        let r = self
            .http
            .post(format!("{}{path}", self.base))
            .bearer_auth(ADMIN)
            .json(&body)
            .send()
            .await
            .expect("request");
        assert!(r.status().is_success(), "{path}: {}", r.status());
        r.json().await.expect("json")
    }

    /// The stored seqs of one responder.
    async fn stored(&self, incident: i64, responder: usize) -> BTreeSet<u64> {
        let pool = lantern_server::store::open_sqlite(&self.dir.join("lantern.db"))
            .await
            .expect("open the database");
        let rows: Vec<i64> = sqlx::query_scalar("SELECT seq FROM messages WHERE incident = ? AND responder = ?")
            .bind(incident)
            .bind(RESPONDERS[responder])
            .fetch_all(&pool)
            .await
            .expect("stored messages");
        pool.close().await;
        rows.into_iter().map(lantern_server::seq::from_sql).collect()
    }

    async fn wait_fused(&self, incident: i64, responder: usize, seq: u64) {
        let from = Instant::now();
        loop {
            let states: Value = self
                .http
                .get(format!("{}/api/v1/incidents/{incident}/positions", self.base))
                .bearer_auth(COMMANDER)
                .send()
                .await
                .expect("positions")
                .json()
                .await
                .expect("positions json");
            let state = states
                .as_array()
                .and_then(|a| a.iter().find(|s| s["id"] == RESPONDERS[responder]).cloned());
            if let Some(s) = state.filter(|s| s["seq"].as_u64() == Some(seq)) {
                for axis in ["x", "y", "z"] {
                    assert!(s[axis].as_f64().is_some_and(f64::is_finite), "{s}");
                }
                return;
            }
            assert!(
                from.elapsed() < STALL,
                "{} stalled: seq {seq} accepted, not fused after {STALL:?}: {states}",
                RESPONDERS[responder]
            );
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }

    /// Every filter update so far within the histogram's 1 s bucket.
    async fn updates_within_a_second(&self) {
        let text = self
            .http
            .get(format!("{}/metrics", self.base))
            .send()
            .await
            .expect("metrics")
            .text()
            .await
            .expect("metrics text");
        let value = |name: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(name)?.trim().parse::<f64>().ok())
        };
        if let Some(count) = value("lantern_tracker_update_seconds_count ") {
            let within = value("lantern_tracker_update_seconds_bucket{le=\"1\"} ").unwrap_or(0.0);
            assert_eq!(
                within,
                count,
                "{} of {count} filter updates took over 1 s",
                count - within
            );
        }
    }
}

impl Drop for Ingest {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn shorten(body: &str) -> String {
    body.chars().take(300).collect()
}

/// The posts an input describes: each op byte picks a misbehaviour, the following bytes its
/// sizes, turns and targets.
fn plan(data: &[u8]) -> Vec<Post> {
    let mut input = Input { data, at: 0 };
    let mut units = [Unit::new(), Unit::new()];
    let mut posts = Vec::new();
    while input.more() && posts.len() < 64 {
        let op = input.byte();
        let r = usize::from(op >> 7);
        let unit = &mut units[r];
        let mut body = match op % 10 {
            // A walk of 1..=24 seconds, in one post.
            0..=2 => {
                let n = 1 + usize::from(input.byte() % 24);
                (0..n).map(|_| unit.step(input.byte(), 1.0)).collect::<Vec<_>>()
            }
            // A radio gap: the clock (and maybe the position) moves on, then a few steps.
            3 => {
                let gap = input.pick(&[5.0, 120.0, 3600.0, 1e6, 1e10, 1e300]);
                unit.t += gap;
                if input.byte().is_multiple_of(2) {
                    unit.x += input.pick(&[3.0, 50.0, 500.0]);
                }
                let n = 1 + usize::from(input.byte() % 4);
                (0..n).map(|_| unit.step(input.byte(), 1.0)).collect()
            }
            // A duplicate burst: the last post again, several times.
            4 => {
                let Some(last) = unit.last_body.clone() else { continue };
                for _ in 0..(1 + input.byte() % 4) {
                    posts.push(Post {
                        responder: r,
                        token: r,
                        body: last.to_string(),
                        seqs: seqs_of(&last),
                    });
                }
                continue;
            }
            // The unit resets: its counter and clock start again, then it walks on (and may
            // learn the server's last seq from the next reply: a re-sync puts it after it).
            5 => {
                if input.byte().is_multiple_of(2) {
                    unit.seq = 0;
                    unit.t = 0.0;
                } else {
                    unit.seq = unit.last_seq.map_or(0, |s| s.saturating_add(1));
                }
                let n = 1 + usize::from(input.byte() % 6);
                (0..n).map(|_| unit.step(input.byte(), 1.0)).collect()
            }
            // A seq far ahead: a corrupted counter.
            6 => {
                let jump = input.pick(&[2, 1_000, 1_000_001, 1 << 40, 1 << 63, u64::MAX - 3]);
                unit.seq = unit.seq.wrapping_add(jump);
                let n = 1 + usize::from(input.byte() % 3);
                (0..n).map(|_| unit.step(input.byte(), 1.0)).collect()
            }
            // A position jump, out of range, or a heading beyond pi.
            7 => {
                let mut m = unit.step(input.byte(), 1.0);
                match input.byte() % 4 {
                    0 => m["x"] = json!(unit.x + 11.0),
                    1 => m["x"] = json!(1e300),
                    2 => m["heading"] = json!(4.0),
                    _ => m["t"] = json!(unit.t - 30.0),
                }
                vec![m]
            }
            // A reordered batch.
            8 => {
                let n = 2 + usize::from(input.byte() % 10);
                let mut batch: Vec<Value> = (0..n).map(|_| unit.step(input.byte(), 1.0)).collect();
                for i in (1..n).rev() {
                    batch.swap(i, usize::from(input.byte()) % (i + 1));
                }
                batch
            }
            // Mangled JSON: a valid batch with its text cut, bytes replaced or fields retyped.
            _ => {
                let n = 1 + usize::from(input.byte() % 3);
                let batch: Vec<Value> = (0..n).map(|_| unit.step(input.byte(), 1.0)).collect();
                posts.push(Post {
                    responder: r,
                    token: r,
                    body: mangle(&mut input, Value::Array(batch)),
                    seqs: None,
                });
                continue;
            }
        };
        // A post of one message is sent as the object itself, as a unit at 1 Hz does.
        let body = if body.len() == 1 {
            body.pop().expect("one")
        } else {
            Value::Array(body)
        };
        // Now and then the other responder's token: a 403, never stored.
        let token = if input.byte() % 16 == 15 { 1 - r } else { r };
        unit.last_body = Some(body.clone());
        posts.push(Post {
            responder: r,
            token,
            body: body.to_string(),
            seqs: seqs_of(&body),
        });
    }
    posts
}

fn seqs_of(body: &Value) -> Option<Vec<u64>> {
    let all = match body {
        Value::Array(a) => a.iter().collect::<Vec<_>>(),
        one => vec![one],
    };
    all.iter().map(|m| m["seq"].as_u64()).collect()
}

/// A batch's JSON text, damaged the way a radio link or a buggy unit damages it.
fn mangle(input: &mut Input, batch: Value) -> String {
    let text = batch.to_string();
    match input.byte() % 6 {
        0 => text[..usize::from(input.byte()) % text.len()].to_string(),
        1 => {
            let mut bytes = text.into_bytes();
            for _ in 0..(1 + input.byte() % 4) {
                let at = usize::from(input.byte()) * 7 % bytes.len();
                bytes[at] = input.byte();
            }
            String::from_utf8_lossy(&bytes).into_owned()
        }
        2 => {
            let mut batch = batch;
            let field = input.pick(&["seq", "t", "x", "heading", "stairs", "z"]);
            let values = [
                json!(-1),
                json!(1.5),
                json!("7"),
                json!(null),
                json!([1]),
                json!(18446744073709551615u64),
                json!("sideways"),
            ];
            let value = values[usize::from(input.byte()) % values.len()].clone();
            batch[0][field] = value;
            batch.to_string()
        }
        // A seq past u64: its digits put in front of the real ones.
        3 => text.replacen("\"seq\":", "\"seq\":18446744073709551616", 1),
        4 => {
            let mut batch = batch;
            if let Some(m) = batch[0].as_object_mut() {
                m.remove(input.pick(&["seq", "t", "x", "y", "z", "heading"]));
                m.insert("extra".into(), json!({"deep": [[[[1]]]]}));
            }
            batch.to_string()
        }
        _ => {
            let depth = 1 + usize::from(input.byte()) * 64;
            format!("{}{}", "[".repeat(depth), "]".repeat(depth))
        }
    }
}
