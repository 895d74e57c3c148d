//! The store's statements on both backends: every test body runs once on a SQLite file and once
//! on a real PostgreSQL started for it (`postgres/mod.rs`), and must see the same rows.

mod postgres;

use std::path::Path;

use footslam::{NavShoeMessage, Stairs, StartPose};
use lantern_server::admit::{Rules, Skip};
use lantern_server::store::Store;
use lantern_server::store::estimates::EstimateRow;
use lantern_server::store::events::NewEvent;
use lantern_server::store::incidents::ResponderMeta;
use lantern_server::store::is_unique_violation;
use lantern_server::store::jobs::Jobs;
use lantern_server::store::messages::Post;
use lantern_server::store::pointclouds::NewPointCloud;
use lantern_server::store::tokens::NewToken;

/// A store and what keeps its database alive.
struct Backend {
    store: Store,
    _dir: Option<tempfile::TempDir>,
    _postgres: Option<postgres::Postgres>,
}

async fn sqlite() -> Backend {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("lantern.db")).await.unwrap();
    assert_eq!(store.backend(), "sqlite");
    Backend {
        store,
        _dir: Some(dir),
        _postgres: None,
    }
}

async fn postgres() -> Backend {
    let pg = postgres::Postgres::start();
    let url = pg.create_database("lantern").await;
    let store = Store::open(Path::new(&url)).await.unwrap();
    assert_eq!(store.backend(), "postgres");
    Backend {
        store,
        _dir: None,
        _postgres: Some(pg),
    }
}

/// One `#[tokio::test]` per backend for each body.
macro_rules! on_both {
    ($($body:ident),* $(,)?) => {
        mod on_sqlite {
            $(#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn $body() {
                let b = super::sqlite().await;
                super::$body(&b.store).await;
                b.store.close().await;
            })*
        }
        mod on_postgres {
            $(#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn $body() {
                let b = super::postgres().await;
                super::$body(&b.store).await;
                b.store.close().await;
            })*
        }
    };
}

on_both!(
    messages_are_admitted_stored_and_read_back_in_seq_order,
    estimates_replace_by_seq_and_read_as_tracks,
    incidents_responders_and_buildings,
    tokens_jobs_and_events,
    pointclouds_are_added_replaced_and_removed,
);

fn start() -> StartPose {
    StartPose {
        x: 1.0,
        y: 2.0,
        z: 0.0,
        heading: 0.5,
        level: 0,
        sigma_xy: 0.0,
        sigma_heading: 0.0,
    }
}

fn message(seq: u64, x: f64) -> NavShoeMessage {
    NavShoeMessage {
        seq,
        t: seq as f64,
        x,
        y: 0.0,
        z: 0.0,
        heading: 0.25,
        stairs: if seq == 2 { Stairs::Up } else { Stairs::None },
    }
}

fn post(messages: Vec<NavShoeMessage>, last: Option<NavShoeMessage>, received_at: i64) -> Post {
    Post {
        incident: 1,
        responder: "r1".into(),
        messages,
        last,
        rules: Rules {
            seq_jump: u64::MAX,
            catch_up: 0,
            extent_m: 1e5,
        },
        received_at,
    }
}

async fn one_incident(store: &Store) -> i64 {
    let id = store.insert_incident("drill", None, &start(), None).await.unwrap();
    let meta = ResponderMeta {
        incident: id,
        id: "r1".into(),
        callsign: "Alpha".into(),
        team: "E7".into(),
        grade: "mtw".into(),
        start: start(),
    };
    store.insert_responder(&meta).await.unwrap();
    id
}

async fn messages_are_admitted_stored_and_read_back_in_seq_order(store: &Store) {
    assert_eq!(one_incident(store).await, 1);
    let first = post(vec![message(0, 0.0), message(1, 0.5), message(2, 1.0)], None, 1000);
    let admitted = store.commit_posts(&[&first]).await.unwrap();
    assert_eq!(admitted[0].accepted(), 3);
    // A retry of the same post: duplicates, nothing stored twice.
    let retry = post(first.messages.clone(), admitted[0].last.clone(), 2000);
    let again = store.commit_posts(&[&retry]).await.unwrap();
    assert_eq!((again[0].accepted(), again[0].duplicates), (0, 3));
    // Two posts in one group: the second is admitted after the first. seq 1 with other content
    // is a counter that started again; the top of the u64 range sorts last.
    let a = post(vec![message(5, 1.5)], Some(message(2, 1.0)), 3000);
    let b = post(
        vec![message(1, 9.0), message(u64::MAX, 2.0)],
        Some(message(5, 1.5)),
        3000,
    );
    let group = store.commit_posts(&[&a, &b]).await.unwrap();
    assert_eq!(group[0].accepted(), 1);
    assert_eq!(group[1].accepted(), 1);
    assert_eq!(group[1].rejected[0].reason, Skip::SeqReused);

    let all = store.fusable_after(1, "r1", None, 100).await.unwrap();
    let seqs: Vec<u64> = all.iter().map(|m| m.message.seq).collect();
    assert_eq!(seqs, [0, 1, 2, 5, u64::MAX]);
    assert_eq!(all[1].message.x, 0.5, "the first content of seq 1 is kept");
    assert_eq!(all[2].message.stairs, Stairs::Up);
    assert_eq!(all[2].received_at, 1000);
    assert_eq!(all[3].received_at, 3000);
    let after: Vec<u64> = store
        .fusable_after(1, "r1", Some(2), 100)
        .await
        .unwrap()
        .iter()
        .map(|m| m.message.seq)
        .collect();
    assert_eq!(after, [5, u64::MAX]);
    assert!(
        store
            .fusable_after(1, "r1", Some(u64::MAX), 100)
            .await
            .unwrap()
            .is_empty()
    );
    assert_eq!(store.fusable_after(1, "r1", None, 2).await.unwrap().len(), 2, "limit");
    assert_eq!(
        store.last_accepted(1, "r1").await.unwrap().map(|m| m.seq),
        Some(u64::MAX)
    );
    assert_eq!(store.last_accepted(1, "r2").await.unwrap(), None);
    let stored = store.incident_messages(1).await.unwrap();
    assert_eq!(stored["r1"].len(), 5, "the reused seq is not stored twice");
}

fn estimate(seq: u64, x: f64) -> footslam::Estimate {
    footslam::Estimate {
        seq,
        t: seq as f64,
        x,
        y: -1.0,
        z: 3.0,
        level: 1,
        heading: 0.1,
        radius95: 2.5,
        converged: seq > 1,
        modes: 1,
        mode_weight: 1.0,
        mode_radius95: 2.5,
    }
}

fn row(seq: u64, x: f64, at: i64) -> EstimateRow {
    EstimateRow {
        incident: 1,
        responder: "r1".into(),
        at,
        estimate: estimate(seq, x),
    }
}

async fn estimates_replace_by_seq_and_read_as_tracks(store: &Store) {
    one_incident(store).await;
    store
        .insert_estimates(&[row(0, 0.0, 100), row(1, 1.0, 200), row(1, 1.5, 200)])
        .await
        .unwrap();
    // A rebuilt tracker writes seq 2 and seq 1 again.
    store
        .insert_estimates(&[row(1, 1.25, 200), row(2, 2.0, 300)])
        .await
        .unwrap();
    let track = store.tracks(1, None, None).await.unwrap();
    let xs: Vec<(u64, f64)> = track.iter().map(|p| (p.seq, p.fix.x)).collect();
    assert_eq!(xs, [(0, 0.0), (1, 1.25), (2, 2.0)]);
    assert_eq!(
        (track[2].fix.level, track[2].fix.converged, track[0].fix.converged),
        (1, true, false)
    );
    assert_eq!(track[1].fix.radius95, 2.5);
    let window = store.tracks(1, Some(150), Some(250)).await.unwrap();
    assert_eq!(window.iter().map(|p| p.seq).collect::<Vec<_>>(), [1]);
    let last_two = store.estimates_after(1, "r1", None, 2).await.unwrap();
    assert_eq!(last_two.iter().map(|p| p.seq).collect::<Vec<_>>(), [1, 2]);
    let newer = store.estimates_after(1, "r1", Some(0), 10).await.unwrap();
    assert_eq!(newer.iter().map(|p| p.seq).collect::<Vec<_>>(), [1, 2]);
    let last = store.last_positions(1).await.unwrap();
    assert_eq!(last.len(), 1);
    assert_eq!(
        (last[0].point.seq, last[0].callsign.as_str(), last[0].team.as_str()),
        (2, "Alpha", "E7")
    );
}

async fn incidents_responders_and_buildings(store: &Store) {
    let plan = floorplan::FloorPlan::from_geojson_str(&office_plan()).unwrap();
    store.insert_building("office", &plan, &office_plan()).await.unwrap();
    let taken = store
        .insert_building("office", &plan, &office_plan())
        .await
        .unwrap_err();
    assert!(is_unique_violation(&taken), "{taken}");
    assert_eq!(store.building("office").await.unwrap().unwrap().plan, office_plan());
    assert_eq!(store.buildings().await.unwrap().len(), 1);
    let levels = store.building_levels("office").await.unwrap().expect("levels");
    assert_eq!(levels.elevation(1), plan.levels[1].elevation);

    store.put_prior("office", "plan", &[1, 2, 3]).await.unwrap();
    store.put_prior("office", "plan", &[4, 5]).await.unwrap();
    assert_eq!(store.prior_data("office", "plan").await.unwrap(), Some(vec![4, 5]));
    assert_eq!(store.prior_kinds("office").await.unwrap(), ["plan"]);
    assert!(!store.has_asset("office", "potree").await.unwrap());
    store
        .put_asset("office", "potree", Path::new("/data/office/potree"), 1 << 40)
        .await
        .unwrap();
    assert!(store.has_asset("office", "potree").await.unwrap());

    let georef = floorplan::GeoReference {
        lat: 48.0,
        lon: 11.0,
        height: 600.0,
        rotation_deg: 0.0,
    };
    let a = store
        .insert_incident("a", Some("office"), &start(), None)
        .await
        .unwrap();
    let b = store.insert_incident("b", None, &start(), Some(&georef)).await.unwrap();
    assert_eq!((a, b), (1, 2));
    assert!(store.incident_exists(2).await.unwrap() && !store.incident_exists(3).await.unwrap());
    assert_eq!(store.georef(b).await.unwrap(), Some(georef));
    assert_eq!(store.incident_ids().await.unwrap(), [1, 2]);
    let row = store.incident(a).await.unwrap().unwrap();
    assert_eq!((row.name.as_str(), row.building.as_deref()), ("a", Some("office")));
    for id in ["r2", "r1"] {
        let meta = ResponderMeta {
            incident: a,
            id: id.into(),
            callsign: id.to_uppercase(),
            team: String::new(),
            grade: "mti600".into(),
            start: start(),
        };
        store.insert_responder(&meta).await.unwrap();
    }
    let again = ResponderMeta {
        incident: a,
        id: "r1".into(),
        callsign: "again".into(),
        team: String::new(),
        grade: "mtw".into(),
        start: start(),
    };
    assert!(is_unique_violation(&store.insert_responder(&again).await.unwrap_err()));
    let listed = store.responders(Some(a)).await.unwrap();
    assert_eq!(listed.iter().map(|m| m.id.as_str()).collect::<Vec<_>>(), ["r1", "r2"]);
    assert_eq!(listed[0].start.heading, 0.5);
    assert_eq!(store.responder(a, "r2").await.unwrap().unwrap().grade, "mti600");
    assert!(store.responder(b, "r2").await.unwrap().is_none());
}

fn cloud(path: &str, georef: Option<&str>) -> NewPointCloud {
    NewPointCloud {
        building: "office".into(),
        source: "aerial".into(),
        format: "laz".into(),
        scale: 0.01,
        up: "-y".into(),
        georef: georef.map(String::from),
        transform: "[[1,0,0,2.5],[0,1,0,0],[0,0,1,0]]".into(),
        path: path.into(),
        bytes: 5 << 30,
    }
}

async fn pointclouds_are_added_replaced_and_removed(store: &Store) {
    let plan = floorplan::FloorPlan::from_geojson_str(&office_plan()).unwrap();
    store.insert_building("office", &plan, &office_plan()).await.unwrap();
    assert_eq!(store.plan_from("office").await.unwrap().as_deref(), Some("upload"));
    assert!(store.default_pointcloud("office").await.unwrap().is_none());
    let a = store.insert_pointcloud(&cloud("/d/a.laz", None), true).await.unwrap();
    let georef = r#"{"lat":48.0,"lon":11.0,"height":600.0,"rotation_deg":30.0}"#;
    let b = store
        .insert_pointcloud(&cloud("/d/b.laz", Some(georef)), false)
        .await
        .unwrap();
    assert!(b > a);
    let listed = store.pointclouds("office").await.unwrap();
    assert_eq!(listed.iter().map(|c| c.id).collect::<Vec<_>>(), [a, b]);
    let first = &listed[0];
    assert_eq!(
        (first.state.as_str(), first.points, first.is_default),
        ("checking", None, true)
    );
    assert_eq!((first.scale, first.up.as_str(), first.bytes), (0.01, "-y", 5 << 30));
    assert_eq!(listed[1].georef.as_deref(), Some(georef));

    store.pointcloud_ready(b, 1_234_567).await.unwrap();
    let got = store.pointcloud("office", b).await.unwrap().unwrap();
    assert_eq!((got.state.as_str(), got.points), ("ready", Some(1_234_567)));
    assert!(store.pointcloud("other", b).await.unwrap().is_none());
    // The default is the one marked so, not the newest.
    assert_eq!(store.default_pointcloud("office").await.unwrap().unwrap().id, a);

    let mut new = cloud("/d/a2.ply", None);
    new.format = "ply".into();
    new.source = "indoor".into();
    assert!(store.replace_pointcloud(a, &new, 99).await.unwrap());
    let got = store.pointcloud("office", a).await.unwrap().unwrap();
    assert_eq!(
        (
            got.path.as_str(),
            got.format.as_str(),
            got.source.as_str(),
            got.points,
            got.is_default
        ),
        ("/d/a2.ply", "ply", "indoor", Some(99), true)
    );
    new.building = "other".into();
    assert!(
        !store.replace_pointcloud(a, &new, 1).await.unwrap(),
        "not a cloud of `other`"
    );

    assert!(store.delete_pointcloud("office", a).await.unwrap());
    assert!(!store.delete_pointcloud("office", a).await.unwrap());
    assert_eq!(store.pointclouds("office").await.unwrap().len(), 1);
    assert_eq!(store.default_pointcloud("office").await.unwrap().unwrap().id, b);

    let mut rebuilt = plan.clone();
    rebuilt.name = "Office, scanned".into();
    rebuilt.levels.truncate(1);
    store.put_reconstructed_plan("office", &rebuilt).await.unwrap();
    assert_eq!(store.plan_from("office").await.unwrap().as_deref(), Some("pointclouds"));
    let row = store.building("office").await.unwrap().unwrap();
    assert_eq!(row.name, "Office, scanned");
    assert_eq!(
        store.building_levels("office").await.unwrap().unwrap().elevation(0),
        0.0
    );
    assert_eq!(
        floorplan::FloorPlan::from_geojson_str(&row.plan).unwrap().levels.len(),
        1
    );

    store
        .put_asset("office", "potree", Path::new("/d/potree"), 10)
        .await
        .unwrap();
    store.delete_asset("office", "potree").await.unwrap();
    assert!(!store.has_asset("office", "potree").await.unwrap());
}

fn office_plan() -> String {
    serde_json::json!({
        "type": "FeatureCollection",
        "name": "Office",
        "levels": [
            {"level": 0, "name": "ground", "elevation": 0.0, "height": 3.0},
            {"level": 1, "name": "first", "elevation": 3.5, "height": 3.0}
        ],
        "features": []
    })
    .to_string()
}

async fn tokens_jobs_and_events(store: &Store) {
    let digest = [7u8; 32];
    let token = NewToken {
        name: "unit-1",
        role: "field",
        sha256: &digest,
        responder: Some("r1"),
        incident: Some(1),
    };
    let id = store.insert_token(&token).await.unwrap();
    assert!(is_unique_violation(&store.insert_token(&token).await.unwrap_err()));
    assert_eq!(store.token_count().await.unwrap(), 1);
    let live = store.live_tokens().await.unwrap();
    assert_eq!((live[0].sha256.as_slice(), live[0].incident), (&digest[..], Some(1)));
    let (name, first) = store.revoke_token(id).await.unwrap().unwrap();
    let (_, second) = store.revoke_token(id).await.unwrap().unwrap();
    assert_eq!(
        (name.as_str(), second),
        ("unit-1", first),
        "revoking twice keeps the first time"
    );
    assert!(store.live_tokens().await.unwrap().is_empty());
    assert!(store.revoke_token(99).await.unwrap().is_none());
    assert_eq!(store.tokens().await.unwrap()[0].revoked_at, Some(first));

    let jobs = Jobs::new(store.clone(), "test-server".into(), 5_000);
    let job = jobs.create("prior", "waiting").await.unwrap();
    jobs.running(job, "building").await.unwrap();
    jobs.set_progress(job, 0.4);
    let view = jobs.get(job).await.unwrap().unwrap();
    assert_eq!((view.state.as_str(), view.progress), ("running", 0.4));
    jobs.done(job, "built", serde_json::json!({"bytes": 12})).await.unwrap();
    let view = jobs.get(job).await.unwrap().unwrap();
    assert_eq!((view.state.as_str(), view.progress), ("done", 1.0));
    assert_eq!(view.result, Some(serde_json::json!({"bytes": 12})));
    let cut = jobs.create("prior", "waiting").await.unwrap();
    jobs.running(cut, "building").await.unwrap();
    jobs.fail_interrupted().await.unwrap();
    assert_eq!(jobs.get(cut).await.unwrap().unwrap().state, "failed");
    assert!(jobs.get(99).await.unwrap().is_none());

    one_incident(store).await;
    let new = NewEvent {
        incident: 1,
        responder: "r1",
        kind: "no_motion",
        still_s: 31.5,
        position: [1.0, 2.0, 3.5],
        level: 1,
        raised_by: "commander",
    };
    let (event, created) = store.raise_event(&new).await.unwrap();
    assert!(created);
    assert_eq!(
        store.raise_event(&new).await.unwrap(),
        (event, false),
        "one open alarm per responder"
    );
    assert!(store.acknowledge_event(1, event, "chief").await.unwrap());
    assert!(!store.acknowledge_event(1, event, "chief").await.unwrap());
    let stored = store.event(1, event).await.unwrap().unwrap();
    assert_eq!(
        (stored.callsign.as_deref(), stored.acknowledged_by.as_deref()),
        (Some("Alpha"), Some("chief"))
    );
    assert_eq!((stored.still_s, stored.z, stored.level), (31.5, 3.5, 1));
    let (next, created) = store.raise_event(&new).await.unwrap();
    assert!(created && next != event, "acknowledged: a new one may be raised");
    assert_eq!(store.events(1).await.unwrap().len(), 2);
}

/// Leases exist on PostgreSQL only (SQLite has one server, which holds every incident).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lease_has_one_holder_until_it_expires() {
    let b = postgres().await;
    let store = &b.store;
    one_incident(store).await;
    assert!(store.hold_lease(1, "a", 400).await.unwrap());
    assert!(!store.hold_lease(1, "b", 400).await.unwrap(), "held by a");
    assert!(store.hold_lease(1, "a", 400).await.unwrap(), "a renews");
    assert_eq!(store.lease_holder(1).await.unwrap().as_deref(), Some("a"));
    tokio::time::sleep(std::time::Duration::from_millis(600)).await;
    assert_eq!(store.lease_holder(1).await.unwrap(), None, "expired");
    assert!(store.hold_lease(1, "b", 400).await.unwrap(), "taken over");
    assert!(!store.hold_lease(1, "a", 400).await.unwrap(), "a lost it");
    store.release_leases("b").await.unwrap();
    assert!(store.hold_lease(1, "a", 400).await.unwrap(), "released: free at once");
    let sqlite = sqlite().await;
    assert!(sqlite.store.hold_lease(1, "anyone", 1).await.unwrap());
}
