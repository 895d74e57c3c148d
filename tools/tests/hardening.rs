//! The server under the attacks of the hardening review, one test per finding, each against the
//! real `lantern` binary: seq over its whole range and far ahead (across a restart), what the
//! reply says was fused, a long catch-up batch, readiness after a restart, the building's own
//! levels, upload limits, the example tokens, and the HTTP layer's defences (rate limit before
//! authentication, security headers, CORS, content types).

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use common::{COMMANDER, FIELD_R1, OPERATOR, Server};

fn messages_path(incident: i64, responder: &str) -> String {
    format!("/api/v1/incidents/{incident}/responders/{responder}/messages")
}

/// A message of a unit walking east at 1 m/s along y = 0, one per second.
fn east(seq: u64, t: f64) -> Value {
    json!({"seq": seq, "t": t, "x": t, "y": 0.0, "z": 0.0, "heading": 0.0})
}

/// Rows of one responder in `table`, as (seq, skipped) for messages.
async fn stored(dir: &Path, incident: i64, responder: &str) -> Vec<(u64, Option<String>)> {
    let pool = lantern_server::store::open_sqlite(&dir.join("lantern.db"))
        .await
        .expect("open db");
    let rows: Vec<(i64, Option<String>)> =
        sqlx::query_as("SELECT seq, skipped FROM messages WHERE incident = ? AND responder = ? ORDER BY seq")
            .bind(incident)
            .bind(responder)
            .fetch_all(&pool)
            .await
            .expect("query");
    pool.close().await;
    rows.into_iter()
        .map(|(s, k)| (lantern_server::seq::from_sql(s), k))
        .collect()
}

async fn estimates(dir: &Path, incident: i64, responder: &str) -> i64 {
    let pool = lantern_server::store::open_sqlite(&dir.join("lantern.db"))
        .await
        .expect("open db");
    let n = sqlx::query_scalar("SELECT COUNT(*) FROM estimates WHERE incident = ? AND responder = ?")
        .bind(incident)
        .bind(responder)
        .fetch_one(&pool)
        .await
        .expect("query");
    pool.close().await;
    n
}

/// Waits for `/readyz` 200; returns every 503 body seen before it.
async fn wait_ready(server: &Server) -> Vec<Value> {
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut not_ready = Vec::new();
    loop {
        let (status, body) = server.call(reqwest::Method::GET, "/readyz", None, None).await;
        if status == 200 {
            return not_ready;
        }
        assert_eq!(status, 503, "{body}");
        not_ready.push(body);
        assert!(Instant::now() < deadline, "never ready: {not_ready:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn seq_keeps_its_whole_range_and_a_seq_far_ahead_never_freezes_a_responder() {
    let server = Server::start("");
    let incident = server.incident(None).await;
    // r1: up to 2^64 - 1, the top of the documented range.
    let r1 = messages_path(incident, "r1");
    let top_seqs = u64::MAX - 5..=u64::MAX;
    let batch: Vec<Value> = top_seqs.clone().enumerate().map(|(i, s)| east(s, i as f64)).collect();
    let (status, reply) = server.post(&r1, FIELD_R1, Value::Array(batch)).await;
    assert_eq!(status, 200, "{reply}");
    assert_eq!(reply["last_seq"].as_u64(), Some(u64::MAX), "{reply}");
    let top = server.wait_fused(incident, "r1", u64::MAX).await;
    assert_eq!(top["t"], 5.0, "{top}");

    // r2: seqs across 2^63 (where a signed column turns negative), then 10^12 ahead (a
    // corrupted counter), then on from where it was.
    let r2 = messages_path(incident, "r2");
    let half = 1u64 << 63;
    let batch: Vec<Value> = (0..6).map(|i| east(half - 3 + i, i as f64)).collect();
    assert_eq!(server.post(&r2, common::ADMIN, Value::Array(batch)).await.0, 200);
    let (status, refused) = server
        .post(&r2, common::ADMIN, east(half + 2 + 1_000_000_000_000, 6.0))
        .await;
    assert_eq!(status, 409, "{refused}");
    let why = refused["message"].as_str().unwrap();
    assert!(
        why.contains("limits.seq_jump") && why.contains(&format!("continue from seq {}", half + 3)),
        "{why}"
    );
    assert!(
        why.contains(&format!("/api/v1/incidents/{incident}/responders")),
        "{why}"
    );
    let batch: Vec<Value> = (6..16).map(|i| east(half - 3 + i, i as f64)).collect();
    let (status, reply) = server.post(&r2, common::ADMIN, Value::Array(batch)).await;
    assert_eq!(
        (status, reply["accepted"].as_u64(), reply["last_seq"].as_u64()),
        (200, Some(10), Some(half + 12))
    );
    let live = server.wait_fused(incident, "r2", half + 12).await;
    assert_eq!(live["t"], 15.0, "every message fused in order: {live}");

    // After kill -9 the replay gives the same positions, in the same order.
    let dir = server.kill9();
    let rows = stored(&dir, incident, "r1").await;
    assert_eq!(rows.last(), Some(&(u64::MAX, None)), "stored as itself, last in order");
    let server = Server::start_in(dir, "");
    wait_ready(&server).await;
    let (_, states) = server
        .get(&format!("/api/v1/incidents/{incident}/positions"), COMMANDER)
        .await;
    let state = |id: &str| {
        states
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == id)
            .unwrap()
            .clone()
    };
    assert_eq!(state("r1")["seq"].as_u64(), Some(u64::MAX), "{states}");
    for field in ["x", "y", "heading", "radius95"] {
        assert_eq!(state("r1")[field], top[field], "r1 {field}");
        assert_eq!(state("r2")[field], live[field], "r2 {field}");
    }
    // And fusion goes on after the restart.
    let (status, reply) = server.post(&r2, common::ADMIN, east(half + 13, 16.0)).await;
    assert_eq!((status, reply["accepted"].as_u64()), (200, Some(1)), "{reply}");
    server.wait_fused(incident, "r2", half + 13).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_reply_says_which_messages_were_rejected_and_why_and_keeps_them() {
    let server = Server::start("");
    let incident = server.incident(None).await;
    let path = messages_path(incident, "r1");
    let batch: Vec<Value> = (0..5).map(|s| east(s, s as f64)).collect();
    assert_eq!(server.post(&path, FIELD_R1, Value::Array(batch)).await.0, 200);
    let bad = json!([
        {"seq": 5, "t": 5.0, "x": 1e300, "y": 0.0, "z": 0.0, "heading": 0.0},
        {"seq": 6, "t": 3.0, "x": 4.0, "y": 0.0, "z": 0.0, "heading": 0.0},
        {"seq": 7, "t": 5.0, "x": 15.0, "y": 0.0, "z": 0.0, "heading": 0.0},
        {"seq": 2, "t": 2.0, "x": 2.0, "y": 0.0, "z": 0.0, "heading": 0.0},
        {"seq": 8, "t": 5.0, "x": 5.0, "y": 0.0, "z": 0.0, "heading": 0.0},
        {"seq": 1, "t": 9.0, "x": 9.0, "y": 0.0, "z": 0.0, "heading": 0.0},
    ]);
    let (status, reply) = server.post(&path, FIELD_R1, bad).await;
    assert_eq!(status, 200, "{reply}");
    let rejected: Vec<(u64, &str)> = reply["rejected"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["seq"].as_u64().unwrap(), r["reason"].as_str().unwrap()))
        .collect();
    assert_eq!(
        rejected,
        vec![
            (1, "seq_reused"),
            (5, "out_of_range"),
            (6, "time_backwards"),
            (7, "jump")
        ],
        "{reply}"
    );
    assert_eq!(
        (
            reply["accepted"].as_u64(),
            reply["duplicates"].as_u64(),
            reply["last_seq"].as_u64()
        ),
        (Some(1), Some(1), Some(8)),
        "seq 2 is a true duplicate, seq 8 the one fused: {reply}"
    );
    assert!(
        reply["rejected"][3]["message"]
            .as_str()
            .unwrap()
            .contains("jump of 11.0 m"),
        "{reply}"
    );
    server.wait_fused(incident, "r1", 8).await;
    let dir = server.kill9();
    let rows = stored(&dir, incident, "r1").await;
    let skipped: Vec<(u64, Option<&str>)> = rows.iter().map(|(s, k)| (*s, k.as_deref())).collect();
    assert_eq!(
        &skipped[5..],
        &[
            (5, Some("out_of_range")),
            (6, Some("time_backwards")),
            (7, Some("jump")),
            (8, None)
        ],
        "rejected messages are stored with their reason"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_long_catch_up_batch_is_fused_as_a_bounded_number_of_steps() {
    let server = Server::start("");
    let incident = server.incident(None).await;
    let path = messages_path(incident, "r1");
    // The review's batch: 10,000 messages of a straight walk at 1 m/s.
    let batch: Vec<Value> = (0..10_000).map(|s| east(s, s as f64)).collect();
    let (status, reply) = server.post(&path, FIELD_R1, Value::Array(batch)).await;
    assert_eq!(status, 200, "{reply}");
    assert_eq!(reply["accepted"].as_u64(), Some(10_000), "{reply}");
    let merged = reply["merged"].as_u64().unwrap();
    assert!(merged >= 10_000 - 600, "{reply}");
    let end = server.wait_fused(incident, "r1", 9_999).await;
    assert_eq!(end["t"], 9_999.0, "{end}");
    // Estimates are stored every 250 ms: let the last batch land before the count.
    tokio::time::sleep(Duration::from_millis(600)).await;
    let dir = server.kill9();
    let fused = estimates(&dir, incident, "r1").await;
    assert_eq!(fused as u64, 10_000 - merged, "one filter update per fused step");
    assert!(fused <= 600, "{fused} updates for one post");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn readyz_is_503_until_every_stored_message_is_back_in_its_tracker() {
    // Enough particles that the replay takes a while in a debug build.
    let env = [("LANTERN_FILTER__PARTICLES", "3000")];
    let dir = tempfile::tempdir().expect("temp dir").keep();
    let server = Server::start_in_with(dir, "", &env);
    let incident = server.incident(None).await;
    let path = messages_path(incident, "r1");
    let batch: Vec<Value> = (0..400).map(|s| east(s, s as f64)).collect();
    assert_eq!(server.post(&path, FIELD_R1, Value::Array(batch)).await.0, 200);
    let live = server.wait_fused(incident, "r1", 399).await;
    let dir = server.kill9();

    let server = Server::start_in_with(dir, "", &env);
    let before = wait_ready(&server).await;
    assert!(
        before.iter().any(|b| b["stored"] == 400
            && b["replayed"].as_u64().unwrap() < 400
            && b["message"].as_str().unwrap().contains("of 400")),
        "a 503 saying how far the replay is, before it is done: {before:?}"
    );
    // Ready means the positions are the ones from before the restart.
    let (_, states) = server
        .get(&format!("/api/v1/incidents/{incident}/positions"), COMMANDER)
        .await;
    let r1 = states.as_array().unwrap().iter().find(|s| s["id"] == "r1").unwrap();
    assert_eq!((r1["seq"].as_u64(), &r1["x"]), (Some(399), &live["x"]), "{states}");
}

/// A plan of four floors 4.5, 3.2, 3.2 and 3.8 m high (floors at 0, 4.5, 7.7 and 10.9 m).
fn uneven_plan() -> String {
    use floorplan::{Feature, FeatureKind, FloorPlan, GeoReference, Level};
    let ring = |x0: f64, y0: f64, x1: f64, y1: f64| vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]];
    let mut elevation = 0.0;
    let mut levels = Vec::new();
    let mut features = Vec::new();
    for (level, height) in [4.5, 3.2, 3.2, 3.8].into_iter().enumerate() {
        levels.push(Level {
            level: level as i32,
            name: format!("L{level}"),
            elevation,
            height,
        });
        elevation += height;
        features.push(Feature {
            id: Some(format!("outline-{level}")),
            level: level as i32,
            kind: FeatureKind::Outline {
                polygon: ring(0.0, 0.0, 10.0, 10.0),
            },
        });
        if level < 3 {
            features.push(Feature {
                id: Some(format!("stairs-{level}")),
                level: level as i32,
                kind: FeatureKind::Stairs {
                    polygon: ring(4.0, 4.0, 6.0, 8.0),
                    from_level: level as i32,
                    to_level: level as i32 + 1,
                    bottom_edge: [[4.0, 4.0], [6.0, 4.0]],
                    top_edge: [[4.0, 8.0], [6.0, 8.0]],
                },
            });
        }
    }
    FloorPlan {
        name: "Uneven".into(),
        georef: Some(GeoReference {
            lat: 48.0,
            lon: 11.0,
            height: 500.0,
            rotation_deg: 0.0,
        }),
        levels,
        features,
    }
    .to_geojson_string()
}

async fn wait_job(server: &Server, job: i64) -> Value {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let (_, j) = server.get(&format!("/api/v1/jobs/{job}"), COMMANDER).await;
        if j["state"] == "done" || j["state"] == "failed" {
            return j;
        }
        assert!(Instant::now() < deadline, "job {job} still {j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn levels_states_trails_exports_and_cot_come_from_the_buildings_own_floors() {
    let server = Server::start("");
    let (status, created) = server
        .call(
            reqwest::Method::POST,
            "/api/v1/buildings",
            Some(OPERATOR),
            Some(uneven_plan()),
        )
        .await;
    assert_eq!(status, 201, "{created}");
    let job = wait_job(&server, created["job"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "done", "{job}");
    let (status, incident) = server
        .post(
            "/api/v1/incidents",
            OPERATOR,
            json!({"name": "uneven", "building": "uneven", "start": {"x": 5.0, "y": 5.0, "z": 0.0, "heading": 0.0, "level": 0}}),
        )
        .await;
    assert_eq!(status, 201, "{incident}");
    let incident = incident["id"].as_i64().unwrap();
    let (status, _) = server
        .post(
            &format!("/api/v1/incidents/{incident}/responders"),
            OPERATOR,
            json!({"id": "r1", "callsign": "One"}),
        )
        .await;
    assert_eq!(status, 201);
    // Up the stairs on the spot to level 3's floor (10.9 m): `round(10.9 / 3 m)` would say level 4.
    let climb: Vec<Value> = (0..40)
        .map(|s| {
            let z = (s as f64 * 0.4).min(10.9);
            let stairs = if z < 10.9 { "up" } else { "none" };
            json!({"seq": s, "t": s as f64, "x": 0.0, "y": 0.0, "z": z, "heading": 0.0, "stairs": stairs})
        })
        .collect();
    assert_eq!(
        server
            .post(&messages_path(incident, "r1"), FIELD_R1, Value::Array(climb))
            .await
            .0,
        200
    );
    let state = server.wait_fused(incident, "r1", 39).await;
    assert!((state["z"].as_f64().unwrap() - 10.9).abs() < 0.5, "{state}");
    assert_eq!(state["level"], 3, "{state}");
    // Trails and exports read the stored estimates, written every 250 ms.
    let deadline = Instant::now() + Duration::from_secs(10);
    let last = loop {
        let (_, trails) = server
            .get(&format!("/api/v1/incidents/{incident}/trails"), COMMANDER)
            .await;
        let points = trails["responders"][0]["points"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        if points.len() == 40 {
            break points[39].clone();
        }
        assert!(Instant::now() < deadline, "{trails}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(last["level"], 3, "{last}");
    let (_, csv) = server
        .text(&format!("/api/v1/incidents/{incident}/export.csv"), COMMANDER)
        .await;
    let row: Vec<&str> = csv.lines().last().unwrap().split(',').collect();
    assert_eq!(row[7], "3", "{csv}");
    // CoT: the height above the ellipsoid of level 3's floor (500 m + 10.9 m).
    let (_, cot) = server
        .text(&format!("/api/v1/incidents/{incident}/cot"), COMMANDER)
        .await;
    assert!(cot.contains(r#"hae="510.90""#) && cot.contains(r#"level="3""#), "{cot}");
}

#[test]
fn serve_refuses_the_example_tokens_saying_how_to_make_real_ones() {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = dir.path().join("server.toml");
    let text = format!(
        "listen = \"127.0.0.1:0\"\ndatabase = \"{}\"\n\n[[tokens]]\nname = \"admin\"\nrole = \"admin\"\ntoken = \"change-me-admin\"\n",
        dir.path().join("lantern.db").display()
    );
    std::fs::write(&config, text).expect("config");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lantern"))
        .args(["serve", "--config"])
        .arg(&config)
        .output()
        .expect("run lantern serve");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "started with an example token: {stderr}");
    assert!(
        stderr.contains("example token") && stderr.contains("openssl rand -hex 32"),
        "{stderr}"
    );
    assert!(
        !dir.path().join("lantern.db").exists(),
        "refused before anything is opened"
    );
}

/// A plan whose outline is `side` metres square, on one level.
fn square_plan(side: f64) -> String {
    use floorplan::{Feature, FeatureKind, FloorPlan, Level};
    FloorPlan {
        name: "Square".into(),
        georef: None,
        levels: vec![Level {
            level: 0,
            name: "G".into(),
            elevation: 0.0,
            height: 3.0,
        }],
        features: vec![Feature {
            id: Some("outline".into()),
            level: 0,
            kind: FeatureKind::Outline {
                polygon: vec![[0.0, 0.0], [side, 0.0], [side, side], [0.0, side], [0.0, 0.0]],
            },
        }],
    }
    .to_geojson_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploads_over_their_limits_and_the_http_layers_defences() {
    let server = Server::start(
        "cors_origins = [\"https://ops.example\"]\n[limits]\nfailed_auth_burst = 5\npointcloud_bytes = 1000\n",
    );
    // The outline that aborted the server (a 640 GB allocation in the prior build): 422 at once.
    let (status, refused) = server
        .call(
            reqwest::Method::POST,
            "/api/v1/buildings",
            Some(OPERATOR),
            Some(square_plan(100_000.0)),
        )
        .await;
    assert_eq!(status, 422, "{refused}");
    assert!(
        refused["message"].as_str().unwrap().contains("limits.plan_extent_m"),
        "{refused}"
    );
    let (status, created) = server
        .call(
            reqwest::Method::POST,
            "/api/v1/buildings",
            Some(OPERATOR),
            Some(square_plan(20.0)),
        )
        .await;
    assert_eq!(status, 201, "{created}");
    // A point cloud over `limits.pointcloud_bytes`: 413 naming the limit, nothing kept.
    let response = server
        .http
        .put(format!("{}/api/v1/buildings/square/pointcloud?format=xyz", server.base))
        .bearer_auth(OPERATOR)
        .body("1 2 3\n".repeat(500))
        .send()
        .await
        .expect("upload");
    assert_eq!(response.status().as_u16(), 413);
    let body = response.text().await.unwrap();
    assert!(body.contains("limits.pointcloud_bytes"), "{body}");
    let kept = std::fs::read_dir(server.dir.join("assets/square/pointclouds")).map_or(0, |d| d.count());
    assert_eq!(kept, 0, "nothing of the refused cloud is kept");

    // Every response carries the security headers; the viewer's policy forbids framing.
    let response = server
        .http
        .get(format!("{}/api/v1/health", server.base))
        .send()
        .await
        .unwrap();
    let header = |name: &str| response.headers().get(name).map(|v| v.to_str().unwrap().to_string());
    assert_eq!(header("x-content-type-options").as_deref(), Some("nosniff"));
    assert!(
        header("content-security-policy")
            .unwrap()
            .contains("frame-ancestors 'none'")
    );
    assert_eq!(header("x-frame-options").as_deref(), Some("DENY"));
    // CORS: the configured origin only.
    let preflight = |origin: &'static str| {
        server
            .http
            .request(reqwest::Method::OPTIONS, format!("{}/api/v1/incidents", server.base))
            .header("origin", origin)
            .header("access-control-request-method", "GET")
            .header("access-control-request-headers", "authorization")
            .send()
    };
    let ok = preflight("https://ops.example").await.unwrap();
    assert_eq!(
        ok.headers()
            .get("access-control-allow-origin")
            .map(|v| v.to_str().unwrap()),
        Some("https://ops.example")
    );
    let other = preflight("https://elsewhere.example").await.unwrap();
    assert!(other.headers().get("access-control-allow-origin").is_none());
    // A body that is not JSON: 415.
    let incident = server.incident(None).await;
    let response = server
        .http
        .post(format!("{}{}", server.base, messages_path(incident, "r1")))
        .bearer_auth(FIELD_R1)
        .header("content-type", "text/plain")
        .body(east(0, 0.0).to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 415);

    // Bad tokens from one address: 401 for the burst, then 429 before any token is looked at,
    // a good token from that address included.
    let mut statuses = Vec::new();
    for i in 0..20 {
        let bad = format!("guess-{i}");
        statuses.push(server.get(&format!("/api/v1/incidents/{incident}"), &bad).await.0);
    }
    assert_eq!(&statuses[..5], &[401; 5], "{statuses:?}");
    assert!(statuses[6..].iter().all(|&s| s == 429), "{statuses:?}");
    let (status, body) = server.get(&format!("/api/v1/incidents/{incident}"), COMMANDER).await;
    assert_eq!(status, 429, "{body}");
    assert!(
        body["message"]
            .as_str()
            .unwrap()
            .contains("limits.failed_auth_per_second"),
        "{body}"
    );
}

/// `openssl` makes a CA and a certificate for 127.0.0.1 signed by it, in `dir` under `name`.
fn make_certificate(dir: &Path, name: &str) {
    let run = |args: &[&str]| {
        let out = std::process::Command::new("openssl")
            .args(args)
            .current_dir(dir)
            .output()
            .expect("openssl");
        assert!(
            out.status.success(),
            "openssl {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let (ca_key, ca, key, csr, cert) = (
        format!("{name}-ca.key"),
        format!("{name}-ca.pem"),
        format!("{name}.key"),
        format!("{name}.csr"),
        format!("{name}.pem"),
    );
    let ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"];
    let subject = format!("/CN=Lantern test CA {name}");
    run(&[
        &["req", "-x509"][..],
        &ec,
        &["-keyout", &ca_key, "-out", &ca, "-days", "2", "-subj", &subject],
    ]
    .concat());
    run(&[
        &["req"][..],
        &ec,
        &["-keyout", &key, "-out", &csr, "-subj", "/CN=127.0.0.1"],
    ]
    .concat());
    let ext = format!("{name}.ext");
    std::fs::write(
        dir.join(&ext),
        "subjectAltName=IP:127.0.0.1\nbasicConstraints=CA:FALSE\nkeyUsage=digitalSignature\nextendedKeyUsage=serverAuth\n",
    )
    .unwrap();
    run(&[
        "x509",
        "-req",
        "-in",
        &csr,
        "-CA",
        &ca,
        "-CAkey",
        &ca_key,
        "-CAcreateserial",
        "-out",
        &cert,
        "-days",
        "2",
        "-extfile",
        &ext,
    ]);
}

/// One HTTPS request trusting only `ca`; `Err` when the connection or the handshake fails.
async fn https(
    base: &str,
    ca: &Path,
    method: &str,
    path: &str,
    token: &str,
    body: Option<&str>,
) -> Result<(u16, String), String> {
    use rustls::pki_types::pem::PemObject;
    use rustls::pki_types::{CertificateDer, ServerName};
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut roots = rustls::RootCertStore::empty();
    for c in CertificateDer::pem_file_iter(ca).unwrap() {
        roots.add(c.unwrap()).unwrap();
    }
    #[allow(deprecated)]
    let provider = std::sync::Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_root_certificates(roots)
        .with_no_client_auth();
    let connector = tokio_rustls::TlsConnector::from(std::sync::Arc::new(config));
    let addr = base.trim_start_matches("https://");
    let tcp = tokio::net::TcpStream::connect(addr).await.map_err(|e| e.to_string())?;
    let name = ServerName::try_from("127.0.0.1").unwrap().to_owned();
    let mut tls = connector.connect(name, tcp).await.map_err(|e| e.to_string())?;
    let body = body.unwrap_or("");
    let request = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {token}\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    tls.write_all(request.as_bytes()).await.map_err(|e| e.to_string())?;
    let mut response = Vec::new();
    let _ = tls.read_to_end(&mut response).await;
    let text = String::from_utf8_lossy(&response).to_string();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .ok_or(format!("no status in {text:?}"))?;
    Ok((status, text.split("\r\n\r\n").nth(1).unwrap_or("").to_string()))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn https_with_a_certificate_reloaded_when_its_files_change_and_a_field_unit_trusting_its_ca() {
    let dir = tempfile::tempdir().expect("temp dir").keep();
    make_certificate(&dir, "first");
    make_certificate(&dir, "second");
    let (cert, key) = (dir.join("server.pem"), dir.join("server.key"));
    std::fs::copy(dir.join("first.pem"), &cert).unwrap();
    std::fs::copy(dir.join("first.key"), &key).unwrap();
    let extra = format!(
        "[tls]\ncert = \"{}\"\nkey = \"{}\"\ncheck_s = 0.2\n",
        cert.display(),
        key.display()
    );
    let server = Server::start_in_with(dir.clone(), &extra, &[]);
    assert!(server.base.starts_with("https://"), "{}", server.base);
    let (first_ca, second_ca) = (dir.join("first-ca.pem"), dir.join("second-ca.pem"));
    let health = |ca: std::path::PathBuf| {
        let base = server.base.clone();
        async move { https(&base, &ca, "GET", "/api/v1/health", "", None).await }
    };
    assert_eq!(health(first_ca.clone()).await.map(|r| r.0), Ok(200));
    assert!(
        health(second_ca.clone()).await.is_err(),
        "a certificate from another CA is refused"
    );
    // Plain HTTP to the TLS port gets no HTTP answer.
    let plain = server
        .http
        .get(format!("{}/api/v1/health", server.base.replacen("https", "http", 1)))
        .send()
        .await;
    assert!(plain.is_err() || plain.unwrap().status().as_u16() != 200);

    // A renewed certificate: written over the files, served without a restart.
    std::fs::copy(dir.join("second.key"), &key).unwrap();
    std::fs::copy(dir.join("second.pem"), &cert).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while health(second_ca.clone()).await.is_err() {
        assert!(Instant::now() < deadline, "the new certificate was never served");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(
        health(first_ca.clone()).await.is_err(),
        "the old one is no longer served"
    );

    // A field unit posts over HTTPS, trusting the configured CA.
    let body = json!({"name": "tls", "start": {"x": 0.0, "y": 0.0, "z": 0.0}}).to_string();
    let (status, created) = https(
        &server.base,
        &second_ca,
        "POST",
        "/api/v1/incidents",
        OPERATOR,
        Some(&body),
    )
    .await
    .unwrap();
    assert_eq!(status, 201, "{created}");
    let incident: Value = serde_json::from_str(&created).unwrap();
    let path = format!("/api/v1/incidents/{}/responders", incident["id"]);
    let body = json!({"id": "r1", "callsign": "One"}).to_string();
    assert_eq!(
        https(&server.base, &second_ca, "POST", &path, OPERATOR, Some(&body))
            .await
            .unwrap()
            .0,
        201
    );
    let endpoint = fieldunit::Endpoint {
        base_url: server.base.clone(),
        incident: incident["id"].to_string(),
        responder: "r1".into(),
        token: FIELD_R1.into(),
        ca: Some(second_ca.clone()),
    };
    // The unit's client blocks: off the runtime's threads.
    let stats = tokio::task::spawn_blocking(move || {
        let backoff = fieldunit::Backoff::new(Duration::from_millis(50), Duration::from_millis(200));
        let mut unit = fieldunit::Uploader::new(&endpoint, Duration::from_secs(5), backoff).unwrap();
        let message = footslam::NavShoeMessage {
            seq: 0,
            t: 0.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
            heading: 0.0,
            stairs: footslam::Stairs::None,
        };
        unit.offer(message, Instant::now()).unwrap();
        unit.drain(Instant::now() + Duration::from_secs(10)).unwrap();
        unit.stats().clone()
    })
    .await
    .unwrap();
    assert_eq!(stats.delivered, 1, "{stats:?}");
    // The SIGHUP reload path with an unchanged certificate keeps serving it.
    let _ = std::process::Command::new("kill")
        .args(["-HUP", &server.pid().to_string()])
        .status();
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert_eq!(health(second_ca).await.map(|r| r.0), Ok(200));
}
