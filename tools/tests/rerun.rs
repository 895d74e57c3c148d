//! Rerun recordings written by the real `lantern` binary (`track --rerun`, `eval --rerun`,
//! `export --rerun`, `rerun picture`), read back with rerun's own decoder
//! (`lantern_server::rerun::Recording`): the entities of docs/formats.md "Rerun" with the expected counts
//! and values. Needs `--features rerun`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use lantern_server::rerun::{Recording, paths};

mod common;

fn lantern(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lantern"))
        .args(args)
        .output()
        .expect("lantern runs")
}

fn ok(args: &[&str]) -> String {
    let out = lantern(args);
    assert!(
        out.status.success(),
        "lantern {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lantern-rerun-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The JSON lines of `lantern track --out` of one type.
fn lines_of(path: &Path, kind: &str) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .expect("track output")
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).expect("json line"))
        .filter(|v| v["type"] == kind)
        .collect()
}

#[test]
fn track_recording_holds_every_entity_with_the_expected_counts() {
    let dir = tmp("track");
    let (walk, truth, plan, prior) = (
        dir.join("walk.jsonl"),
        dir.join("truth.jsonl"),
        dir.join("plan.geojson"),
        dir.join("prior.bin"),
    );
    let printed = ok(&[
        "sim",
        "walk",
        "--walk",
        "short",
        "--sensor",
        "mtw",
        "--seed",
        "1",
        "--out",
        s(&walk),
        "--truth",
        s(&truth),
    ]);
    let start = printed
        .lines()
        .find_map(|l| l.strip_prefix("start: "))
        .and_then(|l| l.split(' ').next())
        .expect("start pose printed")
        .to_string();
    // The first 400 messages (6.7 min): enough for stairs, resamplings and several GTPs.
    let text = std::fs::read_to_string(&walk).unwrap();
    let first: Vec<&str> = text.lines().take(400).collect();
    std::fs::write(&walk, first.join("\n") + "\n").unwrap();
    ok(&["sim", "building", "--out", s(&plan)]);
    ok(&["prior", "build", "--plan", s(&plan), "--out", s(&prior)]);
    let (out, rrd) = (dir.join("track.jsonl"), dir.join("track.rrd"));
    ok(&[
        "track",
        "--walk",
        s(&walk),
        "--start",
        &start,
        "--particles",
        "300",
        "--prior",
        s(&prior),
        "--out",
        s(&out),
        "--rerun",
        s(&rrd),
        "--rerun-every",
        "7",
        "--rerun-map-every",
        "50",
        "--rerun-plan",
        s(&plan),
        "--rerun-truth",
        s(&truth),
    ]);

    let estimates = lines_of(&out, "estimate");
    let path = lines_of(&out, "path");
    let n = estimates.len();
    assert_eq!(n, 400, "every message fused");
    let rec = Recording::read_with(&rrd, |e| [paths::ESTIMATE, paths::ESS, paths::GTP_ERROR].contains(&e)).unwrap();
    assert_eq!(rec.application.as_deref(), Some("lantern"));
    assert!(
        rec.timelines.contains("seq") && rec.timelines.contains("t"),
        "{:?}",
        rec.timelines
    );

    // Per message: estimate, its disc, the NavShoe input, the scalars.
    for e in [
        paths::ESTIMATE,
        paths::NAVSHOE,
        paths::DISC95,
        paths::ESS,
        paths::OFFSET_SPREAD,
        paths::RADIUS95,
    ] {
        assert_eq!(rec.entity(e).unwrap().temporal_rows, n, "{e}");
    }
    let estimate = rec.entity(paths::ESTIMATE).unwrap();
    for (row, e) in estimate.sorted_rows().iter().zip(&estimates) {
        assert_eq!(row.seq, e["seq"].as_i64());
        let want = [
            e["x"].as_f64().unwrap() as f32,
            e["y"].as_f64().unwrap() as f32,
            e["z"].as_f64().unwrap() as f32,
        ];
        assert_eq!(row.positions, vec![want], "seq {:?}", row.seq);
    }
    assert_eq!(rec.entity(paths::DISC95).unwrap().total("LineStrips3D:strips"), n);
    let ess = rec.entity(paths::ESS).unwrap();
    assert!(
        ess.rows
            .iter()
            .all(|r| r.scalars.len() == 1 && (1.0..=300.0 + 1e-6).contains(&r.scalars[0]))
    );
    // The cloud every 7th fused message, 300 points, 300 colours each.
    let particles = rec.entity(paths::PARTICLES).unwrap();
    assert_eq!(particles.temporal_rows, n.div_ceil(7));
    assert!(particles.instances["Points3D:positions"].iter().all(|&k| k == 300));
    assert!(particles.instances["Points3D:colors"].iter().all(|&k| k == 300));
    // Learned hexagons every 50th, on the ground floor at least; at the first message nothing is
    // learned yet, so that one logs no level.
    let learned = rec.entity(&paths::learned(0)).unwrap();
    assert_eq!(learned.temporal_rows, n.div_ceil(50) - 1);
    assert!(learned.instances["Points3D:positions"].last().copied().unwrap() > 20);
    // The prior and the plan: static, per level of the office (-1..4).
    for level in -1..=4 {
        assert_eq!(
            rec.entity(&paths::prior(level)).unwrap().static_rows,
            1,
            "prior level {level}"
        );
        let walls = rec.entity(&paths::plan(level, "walls")).unwrap();
        assert_eq!(walls.static_rows, 1);
        assert!(walls.total("LineStrips3D:strips") > 20, "walls on level {level}");
        assert_eq!(
            rec.entity(&paths::plan(level, "gtps"))
                .unwrap()
                .total("Points3D:positions"),
            // Four per floor; level 0 also has the outdoor S1, A1 and A2.
            if level == 0 { 7 } else { 4 }
        );
    }
    assert!(
        rec.entity(&paths::plan(0, "doors"))
            .unwrap()
            .total("LineStrips3D:strips")
            > 20
    );
    assert!(
        rec.entity(&paths::plan(0, "stairs"))
            .unwrap()
            .total("LineStrips3D:strips")
            >= 2
    );
    // Truth: every GTP once, one error scalar per visit.
    let visits = std::fs::read_to_string(&truth).unwrap().lines().count();
    assert_eq!(rec.entity(paths::GTP_ERROR).unwrap().temporal_rows, visits);
    assert!(rec.entity(paths::TRUE_GTPS).unwrap().total("Points3D:positions") >= 10);
    // Paths at the end: the non-real-time one has a point per path line.
    assert_eq!(rec.entity(paths::PATH).unwrap().temporal_rows, 1);
    let strip_points = rec.entity(paths::REALTIME_PATH).unwrap();
    assert_eq!(strip_points.temporal_rows, 1);
    assert!(!path.is_empty());

    // The picture of level 0 is drawn from the recording.
    let png = dir.join("level0.png");
    ok(&["rerun", "picture", s(&rrd), "--level", "0", "--out", s(&png)]);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let summary = ok(&["rerun", "summary", s(&rrd)]);
    assert!(
        summary.contains("filter/particles: 0 static + 58 timed rows"),
        "{summary}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn track_refuses_a_recording_it_cannot_write() {
    let dir = tmp("bad");
    let walk = dir.join("walk.jsonl");
    std::fs::write(&walk, "{\"seq\":0,\"t\":0,\"x\":0,\"y\":0,\"z\":0,\"heading\":0}\n").unwrap();
    let missing = dir.join("no/such/folder/out.rrd");
    let (walk, estimates) = (s(&walk).to_string(), dir.join("t.jsonl"));
    let track = |rerun: &[&str]| {
        let mut args = vec!["track", "--walk", &walk, "--start", "0,0,0,0", "--out", s(&estimates)];
        args.extend_from_slice(rerun);
        lantern(&args)
    };
    let out = track(&["--rerun", s(&missing)]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not exist"), "{err}");
    let out = track(&["--rerun", s(&dir.join("x.rrd")), "--rerun-every", "0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rerun-every must be at least 1"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn eval_writes_one_recording_per_table_run() {
    let dir = tmp("eval");
    let rr = dir.join("rr");
    ok(&[
        "eval",
        "--walk",
        "short",
        "--particles",
        "50",
        "--seeds",
        "0",
        "--no-prior",
        "--out",
        s(&dir.join("out")),
        "--rerun",
        s(&rr),
        "--rerun-every",
        "100",
        "--rerun-map-every",
        "500",
    ]);
    let mut files: Vec<String> = std::fs::read_dir(&rr)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let want: Vec<String> = (1..=6).map(|i| format!("short_sensor{i}_none.rrd")).collect();
    assert_eq!(files, want);
    let rec = Recording::read(&rr.join(&want[0])).unwrap();
    let n = rec.entity(paths::ESTIMATE).unwrap().temporal_rows;
    assert!(n > 1400, "the short walk is 25 min of messages: {n}");
    assert_eq!(rec.entity(paths::PARTICLES).unwrap().temporal_rows, n.div_ceil(100));
    assert!(
        rec.entity(paths::PARTICLES).unwrap().instances["Points3D:positions"]
            .iter()
            .all(|&k| k == 50)
    );
    assert_eq!(rec.entity(paths::TRUE_PATH).unwrap().static_rows, 1);
    // The short walk visits 21 GTPs: one error each, and 21 distinct names... minus repeats.
    assert_eq!(rec.entity(paths::GTP_ERROR).unwrap().temporal_rows, 21);
    assert_eq!(rec.entity(paths::TRUE_GTPS).unwrap().total("Points3D:positions"), 19);
    assert_eq!(
        (-1..=4)
            .filter(|&l| rec.entities.contains_key(&paths::plan(l, "walls")))
            .count(),
        6
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// An incident as the server stores it: building with the office plan, two responders, their
/// messages (one missing seq, stairs flags, one stored but not fused) and estimates.
async fn stored_incident(db: &Path) -> (usize, usize) {
    let pool = lantern_server::store::open_sqlite(db).await.unwrap();
    let plan = sim::building::office();
    sqlx::query("INSERT INTO buildings (id, name, plan, levels, created_at) VALUES ('office', 'Office', ?, '[]', 0)")
        .bind(plan.to_geojson_string())
        .execute(&pool)
        .await
        .unwrap();
    let start = r#"{"x":35.0,"y":-1.5,"z":0.0,"heading":1.5708,"level":0,"sigma_xy":0.0,"sigma_heading":0.0}"#;
    sqlx::query("INSERT INTO incidents (id, name, building, start, created_at) VALUES (7, 'drill', 'office', ?, 0)")
        .bind(start)
        .execute(&pool)
        .await
        .unwrap();
    let (mut messages, mut estimates) = (0, 0);
    for (k, id) in ["r1", "r2"].iter().enumerate() {
        sqlx::query(
            "INSERT INTO responders (incident, id, callsign, team, grade, start, created_at)
             VALUES (7, ?, ?, 'A', 'mtw', ?, ?)",
        )
        .bind(id)
        .bind(format!("Alpha {k}"))
        .bind(start)
        .bind(1_700_000_000_000i64 + k as i64)
        .execute(&pool)
        .await
        .unwrap();
        // r1: seq 0..30 without 12; r2: seq 0..20. Stairs up at 5 and 6; seq 9 is not fused.
        let seqs: Vec<i64> = (0..if k == 0 { 30 } else { 20 })
            .filter(|&s| !(k == 0 && s == 12))
            .collect();
        for &seq in &seqs {
            let at = 1_700_000_001_000i64 + seq * 1000;
            let stairs = if seq == 5 || seq == 6 { "up" } else { "none" };
            sqlx::query(
                "INSERT INTO messages (incident, responder, seq, t, x, y, z, heading, stairs, received_at)
                 VALUES (7, ?, ?, ?, ?, 0.5, 0.0, 0.0, ?, ?)",
            )
            .bind(id)
            .bind(lantern_server::seq::to_sql(seq as u64))
            .bind(seq as f64)
            .bind(seq as f64 * 1.2)
            .bind(stairs)
            .bind(at)
            .execute(&pool)
            .await
            .unwrap();
            messages += 1;
            if seq == 9 {
                continue;
            }
            sqlx::query(
                "INSERT INTO estimates (incident, responder, seq, at, t, x, y, z, level, heading, radius95, converged)
                 VALUES (7, ?, ?, ?, ?, 35.0, ?, 0.0, 0, 1.57, ?, ?)",
            )
            .bind(id)
            .bind(lantern_server::seq::to_sql(seq as u64))
            .bind(at)
            .bind(seq as f64)
            .bind(-1.5 + seq as f64 * 1.2)
            .bind(if seq < 15 { 3.0 } else { 1.0 })
            .bind(seq >= 15)
            .execute(&pool)
            .await
            .unwrap();
            estimates += 1;
        }
    }
    pool.close().await;
    (messages, estimates)
}

#[test]
fn export_recording_holds_every_responder_input_and_event() {
    let dir = tmp("export");
    let db = dir.join("lantern.db");
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let (messages, estimates) = runtime.block_on(stored_incident(&db));
    assert_eq!((messages, estimates), (49, 47));
    let rrd = dir.join("incident.rrd");
    ok(&["export", "--db", s(&db), "--incident", "7", "--rerun", s(&rrd)]);

    let rec = Recording::read_with(&rrd, |e| e.ends_with("/events") || e.ends_with("/fused")).unwrap();
    assert!(
        rec.timelines.contains("received") && rec.timelines.contains("seq"),
        "{:?}",
        rec.timelines
    );
    let fused = |r: &str| rec.entity(&paths::responder(r, "fused")).unwrap();
    assert_eq!(fused("r1").temporal_rows, 28);
    assert_eq!(fused("r2").temporal_rows, 19);
    let first = fused("r2").sorted_rows()[0].clone();
    assert_eq!(first.positions, vec![[35.0, -1.5, 0.0]]);
    assert_eq!(
        rec.entity(&paths::responder("r1", "navshoe")).unwrap().temporal_rows,
        29
    );
    assert_eq!(rec.entity(&paths::responder("r2", "disc95")).unwrap().temporal_rows, 19);
    assert_eq!(
        rec.entity(&paths::responder("r1", "track"))
            .unwrap()
            .total("LineStrips3D:strips"),
        1
    );
    // The raw input is anchored at the start pose: the unit's x axis points north.
    // Events: r1 has a gap after 11, stairs at 5 and 6, seq 9 unfused, converged at 15 (5);
    // r2 the same without the gap (4); the incident has both registrations.
    let texts = |e: &str| -> Vec<String> {
        rec.entity(e)
            .unwrap()
            .sorted_rows()
            .iter()
            .flat_map(|r| r.texts.clone())
            .collect()
    };
    let r1 = texts(&paths::responder("r1", "events"));
    assert_eq!(r1.len(), 5, "{r1:?}");
    assert!(r1.contains(&"1 messages missing after seq 11".to_string()), "{r1:?}");
    assert!(r1.contains(&"seq 9: stored, not fused".to_string()), "{r1:?}");
    assert_eq!(texts(&paths::responder("r2", "events")).len(), 4);
    assert_eq!(texts(paths::INCIDENT_EVENTS).len(), 2);
    // The building's plan, per level.
    assert_eq!(
        (-1..=4)
            .filter(|&l| rec.entities.contains_key(&paths::plan(l, "walls")))
            .count(),
        6
    );

    let out = lantern(&[
        "export",
        "--db",
        s(&db),
        "--incident",
        "99",
        "--rerun",
        s(&dir.join("none.rrd")),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("incident 99 is not in"));
    assert!(!dir.join("none.rrd").exists(), "no recording for a missing incident");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `lantern serve` with a Rerun viewer address configured: the address is a plain TCP listener
/// of this test standing in for the viewer (no viewer here), so the test sees the server's gRPC
/// client connect (the HTTP/2 preface) when an operator asks, and not before.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn server_streams_a_responder_filter_to_the_configured_viewer_on_request() {
    use common::{COMMANDER, FIELD_R1, OPERATOR};
    use tokio::io::AsyncReadExt;

    let viewer = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let viewer_port = viewer.local_addr().unwrap().port();
    let server = common::Server::start(&format!(
        "rerun_address = \"rerun+http://127.0.0.1:{viewer_port}/proxy\""
    ));
    async fn call(
        server: &common::Server,
        method: reqwest::Method,
        path: &str,
        token: &str,
        body: Option<serde_json::Value>,
    ) -> (u16, serde_json::Value) {
        server
            .call(method, path, Some(token), body.map(|b| b.to_string()))
            .await
    }
    let (status, incident) = call(
        &server,
        reqwest::Method::POST,
        "/api/v1/incidents",
        OPERATOR,
        Some(serde_json::json!({"name": "drill", "start": {"x": 0.0, "y": 0.0, "z": 0.0}})),
    )
    .await;
    assert_eq!(status, 201, "{incident}");
    let id = incident["id"].as_i64().unwrap();
    let responders = format!("/api/v1/incidents/{id}/responders");
    let (status, _) = call(
        &server,
        reqwest::Method::POST,
        &responders,
        OPERATOR,
        Some(serde_json::json!({"id": "r1", "callsign": "Alpha"})),
    )
    .await;
    assert_eq!(status, 201);
    let messages = |from: u64, to: u64| {
        let m: Vec<serde_json::Value> = (from..to)
            .map(|seq| serde_json::json!({"seq": seq, "t": seq as f64, "x": seq as f64, "y": 0.0, "z": 0.0, "heading": 0.0}))
            .collect();
        serde_json::Value::Array(m)
    };
    let post = format!("{responders}/r1/messages");
    assert_eq!(
        call(&server, reqwest::Method::POST, &post, FIELD_R1, Some(messages(0, 5)))
            .await
            .0,
        200
    );
    // Nothing connects to the viewer until an operator asks.
    let early = tokio::time::timeout(std::time::Duration::from_millis(500), viewer.accept()).await;
    assert!(early.is_err(), "connected before being asked");
    let rerun = format!("{responders}/r1/rerun");
    assert_eq!(
        call(&server, reqwest::Method::POST, &rerun, COMMANDER, None).await.0,
        403,
        "a commander may not"
    );
    let (status, reply) = call(&server, reqwest::Method::POST, &rerun, OPERATOR, None).await;
    assert_eq!(status, 202, "{reply}");
    assert_eq!(reply["address"], format!("rerun+http://127.0.0.1:{viewer_port}/proxy"));
    assert_eq!(
        call(&server, reqwest::Method::POST, &post, FIELD_R1, Some(messages(5, 10)))
            .await
            .0,
        200
    );
    let (mut socket, _) = tokio::time::timeout(std::time::Duration::from_secs(20), viewer.accept())
        .await
        .expect("the server connects to the configured viewer")
        .unwrap();
    let mut preface = [0u8; 24];
    tokio::time::timeout(std::time::Duration::from_secs(10), socket.read_exact(&mut preface))
        .await
        .expect("bytes from the server")
        .unwrap();
    assert_eq!(&preface, b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n", "a gRPC (HTTP/2) client");
    // Stopping is acknowledged, and the filter keeps fusing.
    let (status, reply) = call(&server, reqwest::Method::DELETE, &rerun, OPERATOR, None).await;
    assert_eq!((status, reply["streaming"].as_bool()), (200, Some(false)));
    assert_eq!(
        call(&server, reqwest::Method::POST, &post, FIELD_R1, Some(messages(10, 12)))
            .await
            .0,
        200
    );
}
