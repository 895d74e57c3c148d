//! The server against the real `lantern` binary on a loopback port, with real HTTP and websocket
//! clients: ingest (durability across `kill -9`, idempotency, batch catch-up), bad input, roles,
//! rate limits, the live stream (snapshot, updates, a slow client re-snapshotted), exports, jobs,
//! TAK push and the OpenAPI document.

mod common;

use std::io::BufRead;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use futures_util::StreamExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

use common::{ADMIN, COMMANDER, FIELD_R1, OPERATOR, Server};

/// A unit walking east at 1 m/s along y = 0, then turning north: one message per second.
fn walk(n: u64) -> Vec<Value> {
    (0..n)
        .map(|seq| {
            let t = seq as f64;
            let (x, y, heading) = if seq < 20 {
                (t, 0.0, 0.0)
            } else {
                (20.0, t - 20.0, std::f64::consts::FRAC_PI_2)
            };
            json!({"seq": seq, "t": t, "x": x, "y": y, "z": 0.0, "heading": heading})
        })
        .collect()
}

fn messages_path(incident: i64, responder: &str) -> String {
    format!("/api/v1/incidents/{incident}/responders/{responder}/messages")
}

async fn count_rows(dir: &Path, incident: i64, responder: &str) -> Vec<i64> {
    let pool = lantern_server::store::open_sqlite(&dir.join("lantern.db"))
        .await
        .expect("open db");
    let seqs: Vec<i64> =
        sqlx::query_scalar("SELECT seq FROM messages WHERE incident = ? AND responder = ? ORDER BY seq")
            .bind(incident)
            .bind(responder)
            .fetch_all(&pool)
            .await
            .expect("query");
    pool.close().await;
    seqs.into_iter()
        .map(|s| lantern_server::seq::from_sql(s) as i64)
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ingest_is_idempotent_durable_and_replayed_after_kill_9() {
    let server = Server::start("");
    let incident = server.incident(None).await;
    let path = messages_path(incident, "r1");
    let msgs = walk(40);
    // One at a time, as at 1 Hz.
    for m in &msgs[..10] {
        let (status, reply) = server.post(&path, FIELD_R1, m.clone()).await;
        assert_eq!(status, 200, "{reply}");
        assert_eq!(reply["accepted"], 1);
    }
    // The same message again (the acknowledgement was lost): a duplicate, not an error.
    let (status, reply) = server.post(&path, FIELD_R1, msgs[9].clone()).await;
    assert_eq!(
        (status, reply["accepted"].as_u64(), reply["duplicates"].as_u64()),
        (200, Some(0), Some(1)),
        "{reply}"
    );
    // Catch-up after a radio gap: a batch overlapping what was stored.
    let (status, reply) = server.post(&path, FIELD_R1, Value::Array(msgs[5..40].to_vec())).await;
    assert_eq!(status, 200, "{reply}");
    assert_eq!(
        (
            reply["accepted"].as_u64(),
            reply["duplicates"].as_u64(),
            reply["last_seq"].as_u64()
        ),
        (Some(30), Some(5), Some(39))
    );
    let before = server.wait_fused(incident, "r1", 39).await;
    assert_eq!(before["trail"].as_array().map(Vec::len), Some(40));
    // The walk ends 20 m east, 19 m north of the start: the fused position must be near it.
    let (x, y) = (before["x"].as_f64().unwrap(), before["y"].as_f64().unwrap());
    assert!(
        (x - 20.0).hypot(y - 19.0) < 5.0,
        "fused end ({x}, {y}) far from (20, 19)"
    );

    // kill -9, restart on the same database: every message is there, the replay gives the
    // same fused position bit for bit.
    let dir = server.kill9();
    assert_eq!(count_rows(&dir, incident, "r1").await, (0..40).collect::<Vec<i64>>());
    let server = Server::start_in(dir, "");
    let after = server.wait_fused(incident, "r1", 39).await;
    for field in ["x", "y", "z", "heading", "radius95", "level", "converged"] {
        assert_eq!(before[field], after[field], "{field} differs after replay");
    }
    // And the restarted tracker goes on from there.
    let (status, reply) = server
        .post(
            &path,
            FIELD_R1,
            json!({"seq": 40, "t": 40.0, "x": 20.0, "y": 20.0, "z": 0.0, "heading": std::f64::consts::FRAC_PI_2}),
        )
        .await;
    assert_eq!((status, reply["accepted"].as_u64()), (200, Some(1)));
    server.wait_fused(incident, "r1", 40).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_acknowledged_message_survives_kill_9_mid_stream() {
    let server = Server::start("");
    let incident = server.incident(None).await;
    let path = messages_path(incident, "r2");
    let url = format!("{}{path}", server.base);
    let http = server.http.clone();
    // A unit posting as fast as it can; we keep the seqs the server acknowledged.
    let acknowledged = Arc::new(AtomicUsize::new(0));
    let counter = acknowledged.clone();
    let poster = tokio::spawn(async move {
        let mut acked = Vec::new();
        for (seq, m) in walk(100_000).into_iter().enumerate() {
            let sent = http.post(&url).bearer_auth(ADMIN).json(&m).send().await;
            match sent {
                Ok(r) if r.status().as_u16() == 200 => acked.push(seq as i64),
                _ => break,
            }
            counter.store(acked.len(), Ordering::Relaxed);
        }
        acked
    });
    // Killed mid-stream, whatever the host's speed: once the unit is well under way.
    let under_way = Instant::now();
    while acknowledged.load(Ordering::Relaxed) < 50 {
        assert!(
            under_way.elapsed() < Duration::from_secs(60),
            "the unit's posts were not acknowledged"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    let dir = server.kill9();
    let acked = poster.await.expect("poster");
    assert!(acked.len() > 20, "only {} acknowledged before the kill", acked.len());
    let stored = count_rows(&dir, incident, "r2").await;
    let missing: Vec<_> = acked.iter().filter(|s| stored.binary_search(s).is_err()).collect();
    assert!(missing.is_empty(), "acknowledged but not stored: {missing:?}");
    // The restarted server fuses everything stored.
    let server = Server::start_in(dir, "");
    let last = *stored.last().expect("stored rows") as u64;
    server.wait_fused(incident, "r2", last).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_gets_4xx_json_naming_the_problem() {
    let server = Server::start("[limits]\nbody_bytes = 65536\nbatch_messages = 100");
    let incident = server.incident(None).await;
    let path = messages_path(incident, "r1");
    let post_raw = |body: String| {
        let request = server
            .http
            .post(format!("{}{path}", server.base))
            .bearer_auth(FIELD_R1)
            .header("content-type", "application/json")
            .body(body);
        async move {
            let r = request.send().await.expect("request");
            let status = r.status().as_u16();
            let content_type = r
                .headers()
                .get("content-type")
                .map(|v| v.to_str().unwrap_or("").to_string())
                .unwrap_or_default();
            let value: Value = serde_json::from_str(&r.text().await.expect("body")).expect("a JSON error body");
            (status, content_type, value)
        }
    };
    let cases: Vec<(String, u16, &str)> = vec![
        ("{\"seq\": 1, \"t\": ".into(), 400, "not JSON"),
        (
            r#"{"seq": 0, "t": 0, "x": 0, "y": 0, "z": 0, "heading": 0, "colour": 3}"#.into(),
            400,
            "unknown field `colour`",
        ),
        (
            r#"{"seq": "zero", "t": 0, "x": 0, "y": 0, "z": 0, "heading": 0}"#.into(),
            400,
            "invalid type: string \"zero\"",
        ),
        (
            r#"{"seq": 0, "t": 0, "x": 0, "y": 0, "z": 0}"#.into(),
            400,
            "missing field `heading`",
        ),
        (
            r#"{"seq": 0, "t": 0, "x": 0, "y": 0, "z": 0, "heading": 4.0}"#.into(),
            400,
            "field `heading` = 4",
        ),
        (
            r#"[{"seq": 0, "t": 0, "x": 0, "y": 0, "z": 0, "heading": 0}, {"seq": 1, "t": 1, "x": 0, "y": 0, "z": 0}]"#
                .into(),
            400,
            "message[1]: missing field `heading`",
        ),
        ("42".into(), 400, "a message object or an array"),
        (
            serde_json::to_string(&walk(101)).unwrap(),
            413,
            "exceeds the limit of 100",
        ),
        (format!("[{}]", vec!["{}"; 30_000].join(",")), 413, "too large"),
    ];
    for (body, status, needle) in cases {
        let (got, content_type, value) = post_raw(body.clone()).await;
        assert_eq!(got, status, "{} -> {value}", &body[..body.len().min(80)]);
        assert_eq!(content_type, "application/problem+json");
        let message = value["message"].as_str().unwrap_or("");
        assert!(message.contains(needle), "{needle:?} not in {message:?}");
        assert!(value["error"].is_string());
    }
    // Nothing was stored by the bad posts.
    assert_eq!(count_rows(&server.dir, incident, "r1").await.len(), 0);
    // Unknown responder, unknown route, bad path parameter: JSON too.
    let (status, value) = server
        .post(&messages_path(incident, "r9"), ADMIN, walk(1)[0].clone())
        .await;
    assert_eq!(status, 404);
    assert!(value["message"].as_str().unwrap().contains("responder `r9`"), "{value}");
    let (status, value) = server.get("/api/v1/incidents/abc/positions", COMMANDER).await;
    assert_eq!(status, 400);
    assert!(value["error"].is_string(), "{value}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn roles_allow_and_refuse() {
    let server = Server::start("[limits]\nrequests_per_second = 2\nburst = 40");
    let incident = server.incident(None).await;
    let m = walk(1)[0].clone();
    let positions = format!("/api/v1/incidents/{incident}/positions");
    // No token, unknown token: 401.
    let (status, value) = server.call(reqwest::Method::GET, &positions, None, None).await;
    assert_eq!(status, 401, "{value}");
    assert_eq!(server.get(&positions, "nope").await.0, 401);
    // Field units post only for their own responder, and read nothing.
    assert_eq!(
        server.post(&messages_path(incident, "r1"), FIELD_R1, m.clone()).await.0,
        200
    );
    let (status, value) = server.post(&messages_path(incident, "r2"), FIELD_R1, m.clone()).await;
    assert_eq!(status, 403);
    assert!(
        value["message"]
            .as_str()
            .unwrap()
            .contains("only for its own responder"),
        "{value}"
    );
    assert_eq!(server.get(&positions, FIELD_R1).await.0, 403);
    // Commanders read (their token configured by digest) but do not post or create.
    assert_eq!(server.get(&positions, COMMANDER).await.0, 200);
    assert_eq!(
        server
            .post(&messages_path(incident, "r2"), COMMANDER, m.clone())
            .await
            .0,
        403
    );
    let incident_body = json!({"name": "x", "start": {"x": 0, "y": 0, "z": 0}});
    assert_eq!(
        server
            .post("/api/v1/incidents", COMMANDER, incident_body.clone())
            .await
            .0,
        403
    );
    // Operators create and read; admins post for anyone.
    assert_eq!(server.post("/api/v1/incidents", OPERATOR, incident_body).await.0, 201);
    assert_eq!(server.get(&positions, OPERATOR).await.0, 200);
    assert_eq!(
        server.post(&messages_path(incident, "r2"), ADMIN, m.clone()).await.0,
        200
    );
    // A flood from one token is rate limited; another token is not affected.
    let mut limited = 0;
    for _ in 0..60 {
        if server.get(&positions, OPERATOR).await.0 == 429 {
            limited += 1;
        }
    }
    assert!(limited >= 15, "only {limited} of 60 flooding requests were limited");
    assert_eq!(server.get(&positions, COMMANDER).await.0, 200);
}

async fn connect_live(
    server: &Server,
    incident: i64,
) -> tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>> {
    let url = format!(
        "{}/api/v1/incidents/{incident}/live?token={COMMANDER}",
        server.base.replace("http://", "ws://")
    );
    let (ws, _) = tokio_tungstenite::connect_async(url).await.expect("websocket");
    ws
}

async fn next_json(
    ws: &mut (impl StreamExt<Item = Result<Message, tokio_tungstenite::tungstenite::Error>> + Unpin),
) -> Value {
    loop {
        let frame = tokio::time::timeout(Duration::from_secs(30), ws.next())
            .await
            .expect("a frame in time")
            .expect("open")
            .expect("frame");
        if let Message::Text(text) = frame {
            return serde_json::from_str(&text).expect("JSON frame");
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_stream_sends_snapshot_then_updates() {
    let server = Server::start("");
    let incident = server.incident(None).await;
    // A field token cannot watch.
    let url = format!(
        "{}/api/v1/incidents/{incident}/live?token={FIELD_R1}",
        server.base.replace("http://", "ws://")
    );
    assert!(tokio_tungstenite::connect_async(url).await.is_err());
    let mut ws = connect_live(&server, incident).await;
    let snapshot = next_json(&mut ws).await;
    assert_eq!(snapshot["type"], "snapshot");
    assert_eq!(snapshot["incident"], incident);
    let ids: Vec<&str> = snapshot["responders"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["r1", "r2"]);
    assert!(snapshot["responders"][0]["seq"].is_null());
    let msgs = walk(3);
    for m in &msgs {
        server.post(&messages_path(incident, "r1"), FIELD_R1, m.clone()).await;
    }
    // One update per fused message while the client keeps up; updates that arrive while a frame
    // is still being sent are merged into the newest (docs/api.md), so seqs may be skipped, never
    // repeated, and each trail holds every fused point.
    let mut last = None;
    while last != Some(2) {
        let update = next_json(&mut ws).await;
        assert_eq!(update["type"], "update");
        assert_eq!(update["responder"]["id"], "r1");
        let seq = update["responder"]["seq"].as_u64().unwrap();
        assert!(last.is_none_or(|l| seq > l), "seq {seq} after {last:?}");
        assert_eq!(update["responder"]["trail"].as_array().unwrap().len(), seq as usize + 1);
        assert!(update["responder"]["last_message_at"].as_i64().unwrap() > 1_700_000_000_000);
        last = Some(seq);
    }
    ws.close(None).await.expect("close");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_stops_reading_is_dropped_to_a_fresh_snapshot() {
    let server = Server::start("[live]\nchannel = 4\ntrail = 60\nsend_timeout_ms = 20000");
    let incident = server.incident(None).await;
    let mut ws = connect_live(&server, incident).await;
    assert_eq!(next_json(&mut ws).await["type"], "snapshot");
    // The client reads nothing while 6000 updates (about 5 kB each with their trails) are
    // fused: far more than the socket buffers hold and the channel keeps.
    let all = walk(6000);
    for chunk in all.chunks(1000) {
        let (status, reply) = server
            .post(&messages_path(incident, "r1"), FIELD_R1, Value::Array(chunk.to_vec()))
            .await;
        assert_eq!(status, 200, "{reply}");
    }
    server.wait_fused(incident, "r1", 5999).await;
    // Now it reads: among the frames there is a fresh snapshot, and frames end at seq 5999.
    let mut snapshots = 0;
    let mut frames = 0;
    loop {
        let frame = next_json(&mut ws).await;
        frames += 1;
        let last_seq = match frame["type"].as_str() {
            Some("snapshot") => {
                snapshots += 1;
                frame["responders"][0]["seq"].as_u64()
            }
            _ => frame["responder"]["seq"].as_u64(),
        };
        if last_seq == Some(5999) {
            break;
        }
    }
    assert!(snapshots >= 1, "no fresh snapshot in {frames} frames");
    assert!(
        frames < 6000,
        "{frames} frames: the missed updates were buffered, not dropped"
    );
    let (_, metrics) = server.text("/metrics", COMMANDER).await;
    assert!(metrics.contains("lantern_live_resnapshots_total"), "{metrics}");
}

/// What a client that reads every frame as it comes saw of responder r1.
#[derive(Debug, Default)]
struct Followed {
    frames: usize,
    snapshots: usize,
    /// r1's seq in the frame where it first reached the awaited one.
    reached: Option<u64>,
    /// Frames whose r1 seq was lower than one seen before (stale after a snapshot).
    backwards: usize,
    /// How the socket ended, if it did before the awaited seq.
    closed: Option<String>,
}

/// Reads frames, taking `per_frame` over each (a viewer parsing and drawing), until r1's seq
/// reaches `seq`, the socket ends, or 120 s pass.
async fn follow_until(
    mut ws: impl StreamExt<Item = Result<Message, tokio_tungstenite::tungstenite::Error>> + Unpin,
    seq: u64,
    per_frame: Duration,
) -> Followed {
    let mut seen = Followed::default();
    let mut last: Option<u64> = None;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    loop {
        let frame = match tokio::time::timeout_at(deadline, ws.next()).await {
            Ok(Some(Ok(frame))) => frame,
            Ok(end) => {
                seen.closed = Some(format!("{end:?}"));
                return seen;
            }
            Err(_) => {
                seen.closed = Some("no frame with the last seq within 120 s".into());
                return seen;
            }
        };
        let Message::Text(text) = frame else { continue };
        let v: Value = serde_json::from_str(&text).expect("JSON frame");
        seen.frames += 1;
        tokio::time::sleep(per_frame).await;
        let r1 = match v["type"].as_str() {
            Some("snapshot") => {
                seen.snapshots += 1;
                v["responders"]
                    .as_array()
                    .and_then(|a| a.iter().find(|r| r["id"] == "r1"))
                    .and_then(|r| r["seq"].as_u64())
            }
            _ => (v["responder"]["id"] == "r1")
                .then(|| v["responder"]["seq"].as_u64())
                .flatten(),
        };
        if let Some(s) = r1 {
            if last.is_some_and(|l| s < l) {
                seen.backwards += 1;
            }
            last = Some(last.map_or(s, |l| l.max(s)));
            if s == seq {
                seen.reached = Some(s);
                return seen;
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reading_client_is_never_dropped_by_a_catch_up_burst() {
    // A channel of 256 updates and 5 s per frame (the defaults); trails of 600 points make each
    // update about 50 kB, so that the burst (about 100 updates a second from the 64-particle
    // filter of a debug build, 30 MB in all) fills the socket buffers of a client that reads
    // one frame per 40 ms, and then the channel.
    let server = Server::start("[live]\ntrail = 600");
    let incident = server.incident(None).await;
    let mut ws = connect_live(&server, incident).await;
    assert_eq!(next_json(&mut ws).await["type"], "snapshot");
    let reader = tokio::spawn(follow_until(ws, 599, Duration::from_millis(40)));
    // A unit back from a radio gap posts ten minutes in one batch.
    let (status, reply) = server
        .post(&messages_path(incident, "r1"), FIELD_R1, Value::Array(walk(600)))
        .await;
    assert_eq!(status, 200, "{reply}");
    assert_eq!(reply["accepted"], 600);
    let seen = reader.await.expect("reader");
    eprintln!("the reading client saw {seen:?}");
    assert_eq!(seen.closed, None, "the reading client was dropped: {seen:?}");
    assert_eq!(seen.reached, Some(599), "{seen:?}");
    assert_eq!(
        seen.backwards, 0,
        "updates older than what the client had seen came after a snapshot: {seen:?}"
    );
    // Once behind, it was sent the newest state of r1 each time, not every update in turn.
    assert!(seen.frames < 600, "{seen:?}");
    let (_, metrics) = server.text("/metrics", COMMANDER).await;
    let dropped = metrics
        .lines()
        .find_map(|l| l.strip_prefix("lantern_live_dropped_total "))
        .unwrap_or("0");
    assert_eq!(dropped, "0", "{metrics}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exports_geojson_csv_and_cot() {
    let server = Server::start("");
    let georef = json!({"lat": 48.0833, "lon": 11.2789, "height": 600.0, "rotation_deg": 0.0});
    let incident = server.incident(Some(georef)).await;
    let (status, _) = server
        .post(&messages_path(incident, "r1"), FIELD_R1, Value::Array(walk(25)))
        .await;
    assert_eq!(status, 200);
    let last = server.wait_fused(incident, "r1", 24).await;
    // Estimates reach SQLite in batches just after the live update.
    tokio::time::sleep(Duration::from_millis(500)).await;

    let (status, geo) = server
        .get(&format!("/api/v1/incidents/{incident}/export.geojson"), COMMANDER)
        .await;
    assert_eq!(status, 200);
    assert_eq!(geo["type"], "FeatureCollection");
    assert_eq!(geo["lantern_frame"], "wgs84");
    let features = geo["features"].as_array().unwrap();
    assert_eq!(features.len(), 1, "only r1 has a track");
    let coords = features[0]["geometry"]["coordinates"].as_array().unwrap();
    assert_eq!(coords.len(), 25);
    let end = coords.last().unwrap();
    let (lon, lat) = (end[0].as_f64().unwrap(), end[1].as_f64().unwrap());
    // The fused end, converted: within metres of the origin plus (x east, y north).
    let expect_lat = 48.0833 + last["y"].as_f64().unwrap() / 111_200.0;
    let expect_lon = 11.2789 + last["x"].as_f64().unwrap() / (111_320.0 * 48.0833f64.to_radians().cos());
    assert!(
        (lat - expect_lat).abs() < 1e-5 && (lon - expect_lon).abs() < 1e-5,
        "({lat}, {lon}) vs ({expect_lat}, {expect_lon})"
    );

    let (status, csv) = server
        .text(&format!("/api/v1/incidents/{incident}/export.csv"), COMMANDER)
        .await;
    assert_eq!(status, 200);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 26, "header and 25 rows");
    assert_eq!(lines[0], "responder,seq,at_ms,t,x,y,z,level,heading,radius95,converged");
    assert!(lines[25].starts_with("r1,24,"), "{}", lines[25]);
    let x: f64 = lines[25].split(',').nth(4).unwrap().parse().unwrap();
    assert!((x - last["x"].as_f64().unwrap()).abs() < 1e-3);

    let (status, cot) = server
        .text(&format!("/api/v1/incidents/{incident}/cot"), COMMANDER)
        .await;
    assert_eq!(status, 200);
    assert_eq!(cot.lines().count(), 1);
    assert!(
        cot.contains(&format!(r#"uid="lantern-incident{incident}-r1""#)),
        "{cot}"
    );
    assert!(
        cot.contains(r#"type="a-f-G-U-C""#) && cot.contains(r#"callsign="Unit r1""#),
        "{cot}"
    );
    let lat_attr: f64 = cot
        .split("lat=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((lat_attr - expect_lat).abs() < 1e-5);

    // Without a geo-reference, CoT is refused with a reason.
    let plain = server.incident(None).await;
    let (status, value) = server.get(&format!("/api/v1/incidents/{plain}/cot"), COMMANDER).await;
    assert_eq!(status, 422);
    assert!(value["message"].as_str().unwrap().contains("geo-reference"));

    // Trails by time range: everything, then nothing before the epoch.
    let (_, trails) = server
        .get(&format!("/api/v1/incidents/{incident}/trails"), COMMANDER)
        .await;
    assert_eq!(trails["responders"][0]["points"].as_array().unwrap().len(), 25);
    let (_, none) = server
        .get(&format!("/api/v1/incidents/{incident}/trails?to=0"), COMMANDER)
        .await;
    assert_eq!(none["responders"].as_array().unwrap().len(), 0);
    // The non-real-time path covers every fused message.
    let (status, path) = server
        .get(&format!("/api/v1/incidents/{incident}/responders/r1/path"), COMMANDER)
        .await;
    assert_eq!(status, 200, "{path}");
    assert_eq!(path["points"].as_array().unwrap().len(), 25);
}

/// A one-level, 12 x 6 m building with one room and a door.
fn small_plan() -> String {
    use floorplan::{Feature, FeatureKind, FloorPlan, GeoReference, Level};
    let ring = |x0: f64, y0: f64, x1: f64, y1: f64| vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]];
    let on_ground = |id: &str, kind| Feature {
        id: Some(id.into()),
        level: 0,
        kind,
    };
    let plan = FloorPlan {
        name: "Small Hall".into(),
        georef: Some(GeoReference {
            lat: 48.0,
            lon: 11.0,
            height: 500.0,
            rotation_deg: 0.0,
        }),
        levels: vec![Level {
            level: 0,
            name: "Ground".into(),
            elevation: 0.0,
            height: 3.0,
        }],
        features: vec![
            on_ground(
                "outline",
                FeatureKind::Outline {
                    polygon: ring(0.0, 0.0, 12.0, 6.0),
                },
            ),
            on_ground(
                "hall",
                FeatureKind::Room {
                    polygon: ring(0.0, 0.0, 8.0, 6.0),
                    name: Some("Hall".into()),
                    closed: false,
                },
            ),
            on_ground(
                "office",
                FeatureKind::Room {
                    polygon: ring(8.0, 0.0, 12.0, 6.0),
                    name: Some("Office".into()),
                    closed: false,
                },
            ),
            on_ground(
                "wall",
                FeatureKind::Wall {
                    line: vec![[8.0, 0.0], [8.0, 6.0]],
                    material: None,
                },
            ),
            on_ground(
                "door",
                FeatureKind::Door {
                    line: vec![[8.0, 2.5], [8.0, 3.5]],
                },
            ),
            on_ground(
                "S1",
                FeatureKind::Gtp {
                    name: "S1".into(),
                    point: [1.0, 3.0],
                },
            ),
        ],
    };
    plan.to_geojson_string()
}

async fn wait_job(server: &Server, job: i64) -> Value {
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut seen_progress = Vec::new();
    loop {
        let (status, j) = server.get(&format!("/api/v1/jobs/{job}"), COMMANDER).await;
        assert_eq!(status, 200, "{j}");
        seen_progress.push(j["progress"].as_f64().unwrap());
        if j["state"] == "done" || j["state"] == "failed" {
            assert!(
                seen_progress.windows(2).all(|w| w[1] >= w[0]),
                "progress went backwards: {seen_progress:?}"
            );
            return j;
        }
        assert!(Instant::now() < deadline, "job {job} still {j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn building_upload_runs_the_prior_job_and_feeds_the_trackers() {
    let server = Server::start("");
    let plan = small_plan();
    let (status, created) = server
        .call(
            reqwest::Method::POST,
            "/api/v1/buildings",
            Some(OPERATOR),
            Some(plan.clone()),
        )
        .await;
    assert_eq!(status, 201, "{created}");
    assert_eq!(created["id"], "small-hall");
    let job = wait_job(&server, created["job"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "done", "{job}");
    assert_eq!(job["progress"], 1.0);
    assert!(job["result"]["bytes"].as_u64().unwrap() > 100, "{job}");
    let (_, building) = server.get("/api/v1/buildings/small-hall", COMMANDER).await;
    assert_eq!(building["priors"], json!(["plan"]));
    assert_eq!(building["levels"][0]["name"], "Ground");
    let (_, hex) = server
        .get("/api/v1/buildings/small-hall/prior/hexagons?level=0", COMMANDER)
        .await;
    let hexagons = hex["hexagons"].as_array().unwrap();
    assert!(!hexagons.is_empty(), "{hex}");
    assert!(
        hexagons.iter().all(
            |h| (-1.0..13.0).contains(&h["x"].as_f64().unwrap()) && (-1.0..7.0).contains(&h["y"].as_f64().unwrap())
        )
    );
    // The same id again is a conflict; a broken plan names its problem.
    assert_eq!(
        server
            .call(reqwest::Method::POST, "/api/v1/buildings", Some(OPERATOR), Some(plan))
            .await
            .0,
        409
    );
    let (status, bad) = server
        .call(
            reqwest::Method::POST,
            "/api/v1/buildings",
            Some(OPERATOR),
            Some(r#"{"type":"Feature"}"#.into()),
        )
        .await;
    assert_eq!(status, 400);
    assert!(bad["message"].as_str().unwrap().contains("FeatureCollection"), "{bad}");

    // An incident in the building; a responder starting at the named entry S1 is fused with the
    // stored prior.
    let body = json!({"name": "fire", "building": "small-hall", "start": {"x": 0, "y": 0, "z": 0, "heading": 0.0}});
    let (_, incident) = server.post("/api/v1/incidents", OPERATOR, body).await;
    let incident = incident["id"].as_i64().unwrap();
    let (status, r) = server
        .post(
            &format!("/api/v1/incidents/{incident}/responders"),
            OPERATOR,
            json!({"id": "r1", "callsign": "A", "entry": "S1"}),
        )
        .await;
    assert_eq!(status, 201, "{r}");
    let (_, responders) = server
        .get(&format!("/api/v1/incidents/{incident}/responders"), COMMANDER)
        .await;
    assert_eq!(
        (
            responders[0]["start"]["x"].as_f64(),
            responders[0]["start"]["y"].as_f64()
        ),
        (Some(1.0), Some(3.0))
    );
    let steps: Vec<Value> = (0..8)
        .map(|s| json!({"seq": s, "t": s as f64, "x": 0.8 * s as f64, "y": 0.0, "z": 0.0, "heading": 0.0}))
        .collect();
    assert_eq!(
        server
            .post(&messages_path(incident, "r1"), ADMIN, Value::Array(steps))
            .await
            .0,
        200
    );
    let state = server.wait_fused(incident, "r1", 7).await;
    assert!((state["x"].as_f64().unwrap() - 6.6).abs() < 2.0, "{state}");
    // CoT uses the building's geo-reference.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let (status, cot) = server
        .text(&format!("/api/v1/incidents/{incident}/cot"), COMMANDER)
        .await;
    assert_eq!(status, 200, "{cot}");
    assert!(cot.contains("lat=\"48.0000"), "{cot}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn point_cloud_upload_is_streamed_and_converted_in_a_job() {
    let server = Server::start("");
    let (status, _) = server
        .call(
            reqwest::Method::POST,
            "/api/v1/buildings?id=hall",
            Some(OPERATOR),
            Some(small_plan()),
        )
        .await;
    assert_eq!(status, 201);
    // 40,000 points of a 12 x 6 x 3 m box's floor and walls, as XYZ text (about 1 MB).
    let mut xyz = String::new();
    for i in 0..40_000u32 {
        let (u, v) = (f64::from(i % 200) / 200.0, f64::from(i / 200) / 200.0);
        xyz.push_str(&format!(
            "{:.3} {:.3} {:.3}\n",
            12.0 * u,
            6.0 * v,
            if i % 2 == 0 { 0.0 } else { 3.0 * v }
        ));
    }
    let response = server
        .http
        .put(format!("{}/api/v1/buildings/hall/pointcloud?format=xyz", server.base))
        .bearer_auth(OPERATOR)
        .body(xyz.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 202);
    let reply: Value = response.json().await.unwrap();
    assert_eq!(reply["bytes"].as_u64(), Some(xyz.len() as u64));
    let job = wait_job(&server, reply["job"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "done", "{job}");
    assert_eq!(job["result"]["points"].as_u64(), Some(40_000));
    let (status, metadata) = server
        .get("/api/v1/buildings/hall/pointcloud/metadata.json", COMMANDER)
        .await;
    assert_eq!(status, 200);
    assert_eq!(metadata["points"].as_u64(), Some(40_000), "{metadata}");
    // HTTP Range on the octree.
    let part = server
        .http
        .get(format!("{}/api/v1/buildings/hall/pointcloud/octree.bin", server.base))
        .bearer_auth(COMMANDER)
        .header("range", "bytes=0-99")
        .send()
        .await
        .unwrap();
    assert_eq!(part.status().as_u16(), 206);
    assert_eq!(part.bytes().await.unwrap().len(), 100);
    let (_, building) = server.get("/api/v1/buildings/hall", COMMANDER).await;
    assert_eq!(building["has_pointcloud"], true);
    // A bad format is refused before anything is written.
    let (status, value) = server
        .call(
            reqwest::Method::PUT,
            "/api/v1/buildings/hall/pointcloud?format=dwg",
            Some(OPERATOR),
            Some("x".into()),
        )
        .await;
    assert_eq!(status, 400);
    assert!(value["message"].as_str().unwrap().contains("`format`"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tak_push_over_udp_and_openapi_and_health() {
    let tak = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let addr = tak.local_addr().unwrap();
    let server = Server::start(&format!(
        "[tak]\naddress = \"{addr}\"\nprotocol = \"udp\"\ninterval_s = 0.2"
    ));
    let incident = server
        .incident(Some(
            json!({"lat": 48.0833, "lon": 11.2789, "height": 600.0, "rotation_deg": 0.0}),
        ))
        .await;
    assert_eq!(
        server
            .post(&messages_path(incident, "r1"), FIELD_R1, Value::Array(walk(3)))
            .await
            .0,
        200
    );
    let mut buf = vec![0u8; 65536];
    let (n, _) = tokio::time::timeout(Duration::from_secs(20), tak.recv_from(&mut buf))
        .await
        .expect("a CoT datagram")
        .unwrap();
    let event = String::from_utf8_lossy(&buf[..n]);
    assert!(event.starts_with("<event ") && event.ends_with("</event>"), "{event}");
    assert!(event.contains(&format!("lantern-incident{incident}-r1")));

    let (status, doc) = server
        .call(reqwest::Method::GET, "/api/v1/openapi.json", None, None)
        .await;
    assert_eq!(status, 200);
    assert!(
        doc["paths"]["/api/v1/incidents/{incident}/responders/{responder}/messages"]["post"].is_object(),
        "{doc}"
    );
    assert!(doc["paths"]["/api/v1/incidents/{incident}/live"]["get"].is_object());
    let (status, health) = server.call(reqwest::Method::GET, "/api/v1/health", None, None).await;
    assert_eq!((status, health["status"].as_str()), (200, Some("ok")));
    assert_eq!(server.call(reqwest::Method::GET, "/readyz", None, None).await.0, 200);
    let (_, metrics) = server.text("/metrics", COMMANDER).await;
    assert!(metrics.contains("lantern_messages_total 3"), "{metrics}");
}

async fn stored_token(server: &Server, body: Value) -> (i64, String) {
    let (status, created) = server.post("/api/v1/tokens", ADMIN, body).await;
    assert_eq!(status, 201, "{created}");
    let secret = created["token"].as_str().expect("token").to_string();
    assert_eq!(secret.len(), 64, "{created}");
    (created["id"].as_i64().expect("id"), secret)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stored_tokens_are_hashed_and_their_roles_allow_and_refuse() {
    let server = Server::start("");
    let incident = server.incident(None).await;
    let other = server.incident(None).await;
    let m = walk(1)[0].clone();
    let (field_id, field) = stored_token(
        &server,
        json!({"name": "unit-r2", "role": "field-unit", "responder": "r2", "incident": incident}),
    )
    .await;
    let (_, commander) = stored_token(
        &server,
        json!({"name": "cmd-1", "role": "commander", "incident": incident}),
    )
    .await;
    let (_, operator) = stored_token(&server, json!({"name": "ops", "role": "operator"})).await;

    // The field unit posts for its own responder in its own incident only, and reads nothing.
    assert_eq!(
        server.post(&messages_path(incident, "r2"), &field, m.clone()).await.0,
        200
    );
    assert_eq!(
        server.post(&messages_path(incident, "r1"), &field, m.clone()).await.0,
        403
    );
    assert_eq!(server.post(&messages_path(other, "r2"), &field, m.clone()).await.0, 403);
    assert_eq!(
        server
            .get(&format!("/api/v1/incidents/{incident}/positions"), &field)
            .await
            .0,
        403
    );
    // The commander reads its incident, not the other one; it creates nothing.
    assert_eq!(
        server
            .get(&format!("/api/v1/incidents/{incident}/positions"), &commander)
            .await
            .0,
        200
    );
    let (status, refused) = server
        .get(&format!("/api/v1/incidents/{other}/positions"), &commander)
        .await;
    assert_eq!(status, 403, "{refused}");
    assert!(
        refused["message"].as_str().unwrap().contains("reads only incident"),
        "{refused}"
    );
    assert_eq!(
        server
            .post("/api/v1/tokens", &commander, json!({"name": "x", "role": "admin"}))
            .await
            .0,
        403
    );
    let (_, listed) = server.get("/api/v1/incidents", &commander).await;
    assert_eq!(listed.as_array().map(|a| a.len()), Some(1), "{listed}");
    assert_eq!(listed[0]["id"].as_i64(), Some(incident));
    // The operator creates incidents but manages no tokens.
    let body = json!({"name": "x", "start": {"x": 0, "y": 0, "z": 0}});
    assert_eq!(server.post("/api/v1/incidents", &operator, body).await.0, 201);
    assert_eq!(server.get("/api/v1/tokens", &operator).await.0, 403);
    assert_eq!(
        server
            .post("/api/v1/tokens", &operator, json!({"name": "y", "role": "admin"}))
            .await
            .0,
        403
    );

    // Bad input names the field; names are unique across config and database.
    let (status, bad) = server
        .post("/api/v1/tokens", ADMIN, json!({"name": "z", "role": "chief"}))
        .await;
    assert_eq!(status, 400);
    assert!(bad["message"].as_str().unwrap().contains("`role`"), "{bad}");
    let (status, bad) = server
        .post(
            "/api/v1/tokens",
            ADMIN,
            json!({"name": "z", "role": "operator", "responder": "r1"}),
        )
        .await;
    assert_eq!(status, 400);
    assert!(bad["message"].as_str().unwrap().contains("`responder`"), "{bad}");
    assert_eq!(
        server
            .post("/api/v1/tokens", ADMIN, json!({"name": "ops", "role": "admin"}))
            .await
            .0,
        409
    );
    assert_eq!(
        server
            .post("/api/v1/tokens", ADMIN, json!({"name": "commander", "role": "admin"}))
            .await
            .0,
        409
    );

    // The list names every token, config and stored, and holds no secret.
    let (status, list) = server.get("/api/v1/tokens", ADMIN).await;
    assert_eq!(status, 200);
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    for name in ["admin", "operator", "commander", "field-r1", "unit-r2", "cmd-1", "ops"] {
        assert!(names.contains(&name), "{name} missing from {list}");
    }
    let listed = list.to_string();
    for secret in [&field, &commander, &operator] {
        assert!(!listed.contains(secret.as_str()), "a secret is listed: {listed}");
    }
    // Only digests are stored.
    let pool = lantern_server::store::open_sqlite(&server.dir.join("lantern.db"))
        .await
        .expect("db");
    let digests: Vec<Vec<u8>> = sqlx::query_scalar("SELECT sha256 FROM tokens ORDER BY id")
        .fetch_all(&pool)
        .await
        .expect("tokens");
    pool.close().await;
    assert_eq!(digests.len(), 3);
    assert_eq!(digests[0], lantern_server::auth::digest(&field).to_vec());

    // Revoked: refused from the next request on, and after a restart; the others survive it.
    let (status, revoked) = server
        .call(
            reqwest::Method::DELETE,
            &format!("/api/v1/tokens/{field_id}"),
            Some(ADMIN),
            None,
        )
        .await;
    assert_eq!(status, 200, "{revoked}");
    assert_eq!(
        server.post(&messages_path(incident, "r2"), &field, m.clone()).await.0,
        401
    );
    assert_eq!(
        server
            .call(reqwest::Method::DELETE, "/api/v1/tokens/999", Some(ADMIN), None)
            .await
            .0,
        404
    );
    let restarted = Server::start_in(server.kill9(), "");
    assert_eq!(restarted.post(&messages_path(incident, "r2"), &field, m).await.0, 401);
    assert_eq!(
        restarted
            .get(&format!("/api/v1/incidents/{incident}/positions"), &commander)
            .await
            .0,
        200
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_first_admin_token_is_printed_once_when_none_is_configured() {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = dir.path().join("server.toml");
    std::fs::write(
        &config,
        format!(
            "listen = \"127.0.0.1:0\"\ndatabase = {:?}\ndata_dir = {:?}\n[filter]\nparticles = 64\n",
            dir.path().join("lantern.db"),
            dir.path().join("assets")
        ),
    )
    .expect("config");
    let start = || common::spawn(&config);
    let (mut child, mut stdout, base) = start();
    let mut line = String::new();
    stdout.read_line(&mut line).expect("token line");
    let secret = line
        .trim()
        .strip_prefix("first admin token (shown once, stored hashed): ")
        .unwrap_or_else(|| panic!("unexpected line {line:?}"))
        .to_string();
    let http = reqwest::Client::new();
    let created = http
        .post(format!("{base}/api/v1/tokens"))
        .bearer_auth(&secret)
        .json(&json!({"name": "ops", "role": "operator"}))
        .send()
        .await
        .expect("create");
    assert_eq!(created.status().as_u16(), 201);
    child.kill().expect("kill");
    child.wait().expect("reap");
    // The second start generates nothing; the first admin token still works.
    let (mut child, _stdout, base) = start();
    let listed = http
        .get(format!("{base}/api/v1/tokens"))
        .bearer_auth(&secret)
        .send()
        .await
        .expect("list");
    assert_eq!(listed.status().as_u16(), 200);
    let list: Value = listed.json().await.expect("json");
    let admins = list
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["name"] == "first-admin")
        .count();
    assert_eq!(admins, 1, "{list}");
    assert_eq!(list.as_array().unwrap().len(), 2, "{list}");
    child.kill().expect("kill");
    child.wait().expect("reap");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_point_cloud_without_a_plan_is_reconstructed_into_a_building_with_a_prior() {
    let server = Server::start("");
    // A synthetic scan (seeded) of the small hall: floor and ceiling of 12 x 6 m, 2.7 m high,
    // the outline walls, and the wall at x = 8 m with a door (y 2.5-3.5, 2 m high), 1 cm noise.
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let mut xyz = String::new();
    let mut point = |x: f64, y: f64, z: f64, rng: &mut rand::rngs::StdRng| {
        let mut n = || rng.random_range(-0.01..0.01);
        xyz.push_str(&format!("{:.3} {:.3} {:.3}\n", x + n(), y + n(), z + n()));
    };
    for _ in 0..40_000 {
        let (x, y) = (rng.random_range(0.0..12.0), rng.random_range(0.0..6.0));
        point(x, y, 0.0, &mut rng);
        let (x, y) = (rng.random_range(0.0..12.0), rng.random_range(0.0..6.0));
        point(x, y, 2.7, &mut rng);
    }
    for _ in 0..60_000 {
        let (z, s) = (rng.random_range(0.0..2.7), rng.random_range(0.0..36.0));
        let (x, y) = match s {
            s if s < 12.0 => (s, 0.0),
            s if s < 24.0 => (s - 12.0, 6.0),
            s if s < 30.0 => (0.0, s - 24.0),
            s => (12.0, s - 30.0),
        };
        point(x, y, z, &mut rng);
    }
    let mut middle = 0;
    while middle < 15_000 {
        let (y, z) = (rng.random_range(0.0..6.0), rng.random_range(0.0..2.7));
        if !(2.5..3.5).contains(&y) || z >= 2.0 {
            point(8.0, y, z, &mut rng);
            middle += 1;
        }
    }
    let response = server
        .http
        .put(format!(
            "{}/api/v1/buildings/scanned-hall/pointcloud?format=xyz&name=Scanned%20Hall",
            server.base
        ))
        .bearer_auth(OPERATOR)
        .body(xyz)
        .send()
        .await
        .expect("upload");
    assert_eq!(response.status().as_u16(), 202);
    let reply: Value = response.json().await.expect("json");
    assert_eq!(reply["reconstruct"], true, "{reply}");
    let job = wait_job(&server, reply["job"].as_i64().expect("job")).await;
    assert_eq!(job["state"], "done", "{job}");
    assert_eq!(job["progress"].as_f64(), Some(1.0), "{job}");
    assert_eq!(job["result"]["points"].as_u64(), Some(155_000), "{job}");
    assert_eq!(job["result"]["levels"].as_u64(), Some(1), "{job}");
    assert!(
        job["result"]["walls"].as_u64().unwrap() >= 5,
        "outline and the middle wall: {job}"
    );
    assert!(
        job["result"]["doors"].as_u64().unwrap() >= 1,
        "the door in the middle wall: {job}"
    );
    // The building exists with the reconstructed plan, its prior and its octree.
    let (status, building) = server.get("/api/v1/buildings/scanned-hall", COMMANDER).await;
    assert_eq!(status, 200, "{building}");
    assert_eq!(building["name"], "Scanned Hall");
    // Built from its scan: a `scan` prior, whose trackers take the scan profile.
    assert_eq!(building["priors"], json!(["scan"]), "{building}");
    assert_eq!(building["has_pointcloud"], true);
    let (status, text) = server.text("/api/v1/buildings/scanned-hall/plan", COMMANDER).await;
    assert_eq!(status, 200);
    let rebuilt = floorplan::FloorPlan::from_geojson_str(&text).expect("stored plan parses");
    // The middle wall is found within 0.2 m of x = 8 m.
    let middle = rebuilt.features.iter().any(|f| match &f.kind {
        floorplan::FeatureKind::Wall { line, .. } => {
            line.iter().all(|p| (p[0] - 8.0).abs() < 0.2) && (line[0][1] - line[line.len() - 1][1]).abs() > 1.5
        }
        _ => false,
    });
    assert!(middle, "no wall near x = 8 m in {text}");
    let (status, hexagons) = server
        .get("/api/v1/buildings/scanned-hall/prior/hexagons", COMMANDER)
        .await;
    assert_eq!(status, 200);
    assert!(
        hexagons["hexagons"].as_array().unwrap().len() > 50,
        "{}",
        hexagons["hexagons"].as_array().unwrap().len()
    );
    // A bad axis is refused, naming the query field.
    let (status, value) = server
        .call(
            reqwest::Method::PUT,
            "/api/v1/buildings/other/pointcloud?format=ply&up=w",
            Some(OPERATOR),
            Some("x".into()),
        )
        .await;
    assert_eq!(status, 400);
    assert!(value["message"].as_str().unwrap().contains("`up`"), "{value}");
}
