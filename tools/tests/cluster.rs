//! Two `lantern serve` on one real PostgreSQL (started by the test, `postgres/mod.rs`): the
//! incident is tracked by the server holding its lease, the other stores what is posted to it
//! and follows the estimates; a kill -9 of the holder loses no acknowledged message and the
//! other server takes the incident over, its tracker rebuilt from the stored messages, within
//! 10 s. A background job cut off by a kill -9 of its server is failed by the other server,
//! naming the dead one, instead of staying `running`.

mod common;
#[path = "../../server/tests/postgres/mod.rs"]
mod postgres;

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use common::{COMMANDER, FIELD_R1, OPERATOR, Server};
use serde_json::{Value, json};

/// A straight walk at 1 m/s along x.
fn batch(seqs: std::ops::Range<u64>) -> Value {
    Value::Array(
        seqs.map(|s| json!({"seq": s, "t": s as f64, "x": s as f64, "y": 0.0, "z": 0.0, "heading": 0.0}))
            .collect(),
    )
}

/// Posts seqs `range` to `server` in batches of 5; the seqs it acknowledged as accepted.
async fn post_walk(server: &Server, range: std::ops::Range<u64>) -> Vec<u64> {
    let mut acknowledged = Vec::new();
    let mut from = range.start;
    while from < range.end {
        let to = (from + 5).min(range.end);
        let (status, reply) = server
            .post("/api/v1/incidents/1/responders/r1/messages", FIELD_R1, batch(from..to))
            .await;
        assert_eq!(status, 200, "{reply}");
        assert_eq!(reply["accepted"].as_u64(), Some(to - from), "{reply}");
        acknowledged.extend(from..to);
        from = to;
    }
    acknowledged
}

async fn holder(db: &sqlx::PgPool) -> Option<String> {
    sqlx::query_scalar("SELECT holder FROM incident_leases WHERE incident = 1")
        .fetch_optional(db)
        .await
        .expect("lease row")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_servers_share_an_incident_and_the_survivor_takes_over_after_a_kill() {
    let pg = postgres::Postgres::start();
    let url = pg.create_database("lantern").await;
    let db = sqlx::PgPool::connect(&url).await.expect("test connection");
    let start = |id: &str| {
        let dir = tempfile::tempdir().expect("temp dir").keep();
        let env = [("LANTERN_DATABASE", url.as_str()), ("LANTERN_CLUSTER__SERVER_ID", id)];
        Server::start_in_with(dir, "", &env)
    };
    let a = start("a");
    let b = start("b");
    assert_eq!(a.incident(None).await, 1);

    // Within a lease round one of them holds the incident.
    let deadline = Instant::now() + Duration::from_secs(10);
    let first = loop {
        if let Some(h) = holder(&db).await {
            break h;
        }
        assert!(Instant::now() < deadline, "nobody took the incident's lease");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    let (holding, other) = if first == "a" { (a, b) } else { (b, a) };
    let other_id = if first == "a" { "b" } else { "a" };

    // Posts to either server are stored and fused by the holder; both serve the positions.
    let mut acknowledged = post_walk(&holding, 0..20).await;
    acknowledged.extend(post_walk(&other, 20..40).await);
    acknowledged.extend(post_walk(&holding, 40..50).await);
    let fused = holding.wait_fused(1, "r1", 49).await;
    let followed = other.wait_fused(1, "r1", 49).await;
    assert_eq!(fused["x"], followed["x"], "the follower shows the holder's estimate");
    let (status, reply) = other.get("/api/v1/incidents/1/responders/r1/path", COMMANDER).await;
    assert_eq!(status, 503, "the path is the holder's: {reply}");
    assert!(
        reply["message"].as_str().unwrap().contains(&format!("`{first}`")),
        "{reply}"
    );

    // kill -9 of the holder; the survivor goes on taking messages at once and takes over.
    let killed_at = Instant::now();
    holding.kill9();
    acknowledged.extend(post_walk(&other, 50..60).await);
    let taken = loop {
        if holder(&db).await.as_deref() == Some(other_id) {
            break killed_at.elapsed();
        }
        assert!(
            killed_at.elapsed() < Duration::from_secs(10),
            "no take-over within 10 s"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let after = other.wait_fused(1, "r1", 59).await;
    let caught_up = killed_at.elapsed();
    eprintln!(
        "take-over: lease taken {:.2} s after the kill, last message fused {:.2} s after it",
        taken.as_secs_f64(),
        caught_up.as_secs_f64()
    );
    assert!(caught_up < Duration::from_secs(10), "fused only after {caught_up:?}");
    // The rebuilt tracker fused the whole walk: it is near its end (metres along x).
    let x = after["x"].as_f64().unwrap();
    assert!((x - 59.0).abs() < 5.0, "x = {x} after a straight 59 m walk");

    // Not one acknowledged message lost, none stored twice.
    let stored: Vec<i64> =
        sqlx::query_scalar("SELECT seq FROM messages WHERE incident = 1 AND responder = 'r1' ORDER BY seq")
            .fetch_all(&db)
            .await
            .expect("stored seqs");
    let stored: BTreeSet<u64> = stored.into_iter().map(lantern_server::seq::from_sql).collect();
    let acknowledged: BTreeSet<u64> = acknowledged.into_iter().collect();
    assert_eq!(acknowledged.len(), 60);
    assert_eq!(stored, acknowledged);
    db.close().await;
}

/// A job's view through `server`.
async fn job(server: &Server, id: i64) -> Value {
    let (status, view) = server.get(&format!("/api/v1/jobs/{id}"), COMMANDER).await;
    assert_eq!(status, 200, "{view}");
    view
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_cut_off_by_a_kill_is_failed_by_the_other_server_naming_it() {
    let pg = postgres::Postgres::start();
    let url = pg.create_database("lantern").await;
    let start = |id: &str| {
        let dir = tempfile::tempdir().expect("temp dir").keep();
        let env = [("LANTERN_DATABASE", url.as_str()), ("LANTERN_CLUSTER__SERVER_ID", id)];
        Server::start_in_with(dir, "", &env)
    };
    let a = start("a");
    let b = start("b");

    // A large generated building (a courtyard of four 100 m wings, eight floors over a
    // basement): its prior takes many seconds to build even with the prior builder optimised, so
    // the job is running at the kill (the office's took under 1.5 s).
    let settings = sim::generate::Settings {
        shape: Some(sim::generate::Shape::Courtyard),
        upper_floors: (7, 7),
        basement: 1.0,
        wing_length: (100.0, 100.0),
        ..sim::generate::Settings::test(10_001)
    };
    let plan = sim::generate::generate(&settings).plan.to_geojson_string();
    let (status, created) = a
        .call(reqwest::Method::POST, "/api/v1/buildings", Some(OPERATOR), Some(plan))
        .await;
    assert_eq!(status, 201, "{created}");
    let id = created["job"].as_i64().expect("job id");
    let deadline = Instant::now() + Duration::from_secs(10);
    while job(&a, id).await["state"] != "running" {
        assert!(Instant::now() < deadline, "job {id} never ran: {}", job(&a, id).await);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // The other server sees it running (renewed by `a`), and leaves it so.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let seen = job(&b, id).await;
    assert_eq!(seen["state"], "running", "{seen}");

    let killed_at = Instant::now();
    a.kill9();
    let failed = loop {
        let view = job(&b, id).await;
        if view["state"] != "running" {
            break view;
        }
        assert!(
            killed_at.elapsed() < Duration::from_secs(10),
            "job {id} still running 10 s after its server was killed: {view}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    let after = killed_at.elapsed();
    eprintln!(
        "job failed {:.2} s after its server's kill: {failed}",
        after.as_secs_f64()
    );
    assert_eq!(failed["state"], "failed", "{failed}");
    let message = failed["message"].as_str().expect("message");
    assert!(message.contains("`a`"), "the reason names the dead server: {message}");
    // Not before the lease (5 s by default) ran out: a live server's job is never taken.
    assert!(after >= Duration::from_secs(3), "failed after only {after:?}");
}
