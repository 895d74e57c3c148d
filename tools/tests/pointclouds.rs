//! Several clouds of one building through the real server: two clouds cut from one surveyed
//! room, each expressed in the frame of its own geo-reference, merged in the building frame
//! within 2 cm of each other; listing, replacing the default through the single upload,
//! removing; and bad files that never disturb the clouds already there.

mod common;

use std::collections::HashMap;
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use serde_json::Value;

use common::{COMMANDER, OPERATOR, Server};

/// The building's frame: the plan's geo-reference.
const BUILDING: stereo::GeoReference = stereo::GeoReference {
    lat: 48.08,
    lon: 11.28,
    height: 590.0,
    rotation_deg: 20.0,
};

/// A survey frame 230 m away, 4 m higher, turned by -35 degrees.
const SURVEY: stereo::GeoReference = stereo::GeoReference {
    lat: 48.08 + 150.0 / 111_200.0,
    lon: 11.28 + 170.0 / 74_400.0,
    height: 594.0,
    rotation_deg: -35.0,
};

fn plan() -> String {
    use floorplan::{Feature, FeatureKind, FloorPlan, GeoReference, Level};
    FloorPlan {
        name: "Surveyed Hall".into(),
        georef: Some(GeoReference {
            lat: BUILDING.lat,
            lon: BUILDING.lon,
            height: BUILDING.height,
            rotation_deg: BUILDING.rotation_deg,
        }),
        levels: vec![Level {
            level: 0,
            name: "Ground".into(),
            elevation: 0.0,
            height: 3.0,
        }],
        features: vec![Feature {
            id: Some("outline".into()),
            level: 0,
            kind: FeatureKind::Outline {
                polygon: vec![[0.0, 0.0], [12.0, 0.0], [12.0, 6.0], [0.0, 6.0], [0.0, 0.0]],
            },
        }],
    }
    .to_geojson_string()
}

/// The room's floor and walls as WGS84 points (latitude, longitude in degrees, ellipsoidal
/// height): a surveyed building, seeded.
fn surveyed_room(n: usize) -> Vec<[f64; 3]> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(22);
    // Building frame -> WGS84 through the local tangent plane: small enough (12 m) that the
    // flat-earth step is the survey's own geometry, not the transform under test.
    let (s, c) = BUILDING.rotation_deg.to_radians().sin_cos();
    (0..n)
        .map(|i| {
            let (x, y, z) = if i % 3 == 0 {
                (rng.random_range(0.0..12.0), rng.random_range(0.0..6.0), 0.0)
            } else {
                let t = rng.random_range(0.0..36.0);
                let (x, y) = match t {
                    t if t < 12.0 => (t, 0.0),
                    t if t < 24.0 => (t - 12.0, 6.0),
                    t if t < 30.0 => (0.0, t - 24.0),
                    t => (12.0, t - 30.0),
                };
                (x, y, rng.random_range(0.0..3.0))
            };
            let (e, n) = (c * x - s * y, s * x + c * y);
            [
                BUILDING.lat + n / 111_200.0,
                BUILDING.lon + e / 74_400.0,
                BUILDING.height + z,
            ]
        })
        .collect()
}

fn xyz(points: &[[f64; 3]]) -> String {
    points
        .iter()
        .map(|p| format!("{:.5} {:.5} {:.5}\n", p[0], p[1], p[2]))
        .collect()
}

async fn wait_job(server: &Server, job: i64) -> Value {
    let deadline = Instant::now() + Duration::from_secs(240);
    loop {
        let (status, view) = server.get(&format!("/api/v1/jobs/{job}"), OPERATOR).await;
        assert_eq!(status, 200, "{view}");
        if view["state"] == "done" || view["state"] == "failed" {
            return view;
        }
        assert!(Instant::now() < deadline, "job {job} still {view}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn upload(server: &Server, method: reqwest::Method, path: &str, body: String) -> (u16, Value) {
    let response = server
        .http
        .request(method, format!("{}{path}", server.base))
        .bearer_auth(OPERATOR)
        .body(body)
        .send()
        .await
        .expect("upload");
    let status = response.status().as_u16();
    (status, response.json().await.expect("json reply"))
}

/// Every point of the building's octree.
fn octree_points(server: &Server, building: &str) -> Vec<[f64; 3]> {
    let octree =
        potree::reader::Octree::open(&server.dir.join("assets").join(building).join("potree")).expect("octree");
    octree
        .nodes
        .iter()
        .flat_map(|node| octree.points(node).expect("node points"))
        .map(|p| p.position)
        .collect()
}

/// How many of `points` lie within `r` of `p`, through a grid of cells of `r`.
struct Near {
    cells: HashMap<[i64; 3], Vec<[f64; 3]>>,
    r: f64,
}

impl Near {
    fn new(points: &[[f64; 3]], r: f64) -> Near {
        let mut cells: HashMap<[i64; 3], Vec<[f64; 3]>> = HashMap::new();
        for p in points {
            cells.entry(p.map(|v| (v / r).floor() as i64)).or_default().push(*p);
        }
        Near { cells, r }
    }

    fn count(&self, p: [f64; 3]) -> usize {
        let c = p.map(|v| (v / self.r).floor() as i64);
        let mut n = 0;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(cell) = self.cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        n += cell
                            .iter()
                            .filter(|q| (0..3).map(|i| (q[i] - p[i]).powi(2)).sum::<f64>().sqrt() <= self.r)
                            .count();
                    }
                }
            }
        }
        n
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_clouds_with_different_geo_references_merge_within_2_cm() {
    let server = Server::start("");
    let (status, reply) = server
        .call(
            reqwest::Method::POST,
            "/api/v1/buildings?id=hall",
            Some(OPERATOR),
            Some(plan()),
        )
        .await;
    assert_eq!(status, 201, "{reply}");

    // One survey cut in two overlapping halves: the west half in the building's frame, the east
    // half in the survey frame 230 m away (each through map_3d's geodetic -> ENU, point by point).
    let room = surveyed_room(24_000);
    let in_building: Vec<[f64; 3]> = room.iter().map(|p| BUILDING.to_building(p[0], p[1], p[2])).collect();
    let west: Vec<usize> = (0..room.len()).filter(|&i| in_building[i][0] < 7.0).collect();
    let east: Vec<usize> = (0..room.len()).filter(|&i| in_building[i][0] > 5.0).collect();
    let west_xyz: Vec<[f64; 3]> = west.iter().map(|&i| in_building[i]).collect();
    let east_xyz: Vec<[f64; 3]> = east
        .iter()
        .map(|&i| SURVEY.to_building(room[i][0], room[i][1], room[i][2]))
        .collect();
    // Without the transform the halves would be far apart.
    assert!(
        (east_xyz[0][0] - in_building[east[0]][0]).abs() + (east_xyz[0][1] - in_building[east[0]][1]).abs() > 100.0
    );

    let (status, a) = upload(
        &server,
        reqwest::Method::POST,
        "/api/v1/buildings/hall/pointclouds?format=xyz&source=indoor",
        xyz(&west_xyz),
    )
    .await;
    assert_eq!(status, 202, "{a}");
    let job = wait_job(&server, a["job"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "done", "{job}");
    let georef = format!(
        "{},{},{},{}",
        SURVEY.lat, SURVEY.lon, SURVEY.height, SURVEY.rotation_deg
    );
    let (status, b) = upload(
        &server,
        reqwest::Method::POST,
        &format!("/api/v1/buildings/hall/pointclouds?format=xyz&source=aerial&georef={georef}"),
        xyz(&east_xyz),
    )
    .await;
    assert_eq!(status, 202, "{b}");
    let job = wait_job(&server, b["job"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "done", "{job}");
    assert_eq!(job["result"]["clouds"], 2, "{job}");
    assert_eq!(job["result"]["points"].as_u64(), Some((west.len() + east.len()) as u64));

    let (status, listed) = server.get("/api/v1/buildings/hall/pointclouds", OPERATOR).await;
    assert_eq!(status, 200, "{listed}");
    let listed = listed.as_array().unwrap().clone();
    assert_eq!(listed.len(), 2, "{listed:?}");
    assert_eq!(
        (
            listed[0]["source"].as_str(),
            listed[0]["default"].as_bool(),
            listed[0]["points"].as_u64()
        ),
        (Some("indoor"), Some(true), Some(west.len() as u64))
    );
    assert_eq!(
        (
            listed[1]["source"].as_str(),
            listed[1]["default"].as_bool(),
            listed[1]["state"].as_str()
        ),
        (Some("aerial"), Some(false), Some("ready"))
    );
    assert_eq!(listed[1]["georef"]["rotation_deg"], SURVEY.rotation_deg);
    // The survey frame's place in the building's: a turn of 55 degrees and about 230 m.
    let to = &listed[1]["to_building"];
    let turn = to[1][0]
        .as_f64()
        .unwrap()
        .atan2(to[0][0].as_f64().unwrap())
        .to_degrees();
    assert!((turn + 55.0).abs() < 0.1, "{to}");
    let shift = to[0][3].as_f64().unwrap().hypot(to[1][3].as_f64().unwrap());
    assert!((shift - 227.0).abs() < 5.0, "{to}");
    let (_, commander) = server.get("/api/v1/buildings/hall/pointclouds", COMMANDER).await;
    assert_eq!(commander["status"], 403, "{commander}");

    // Every point of both halves is in the octree within 2 cm of where the survey put it, and
    // each point of the overlap is there twice: once from each cloud.
    let merged = octree_points(&server, "hall");
    assert_eq!(merged.len(), west.len() + east.len());
    let near = Near::new(&merged, 0.02);
    let missing = east
        .iter()
        .chain(&west)
        .filter(|&&i| near.count(in_building[i]) == 0)
        .count();
    assert_eq!(missing, 0, "points farther than 2 cm from their place");
    let overlap: Vec<usize> = west.iter().copied().filter(|i| east.contains(i)).collect();
    assert!(overlap.len() > 2000, "{}", overlap.len());
    let single = overlap.iter().filter(|&&i| near.count(in_building[i]) < 2).count();
    assert!(
        single * 100 < overlap.len(),
        "{single} of {} overlap points not doubled",
        overlap.len()
    );

    // A bad cloud: a line in the middle that is no point. The job fails naming the line, and the
    // other clouds and the octree stay.
    let mut bad = xyz(&west_xyz[..500]);
    bad.push_str("1.0 2.0 oops\n");
    bad.push_str(&xyz(&west_xyz[500..1000]));
    let (status, c) = upload(
        &server,
        reqwest::Method::POST,
        "/api/v1/buildings/hall/pointclouds?format=xyz",
        bad,
    )
    .await;
    assert_eq!(status, 202, "{c}");
    let job = wait_job(&server, c["job"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "failed", "{job}");
    let message = job["message"].as_str().unwrap();
    assert!(
        message.contains("line 501") && message.contains("other clouds are unchanged"),
        "{message}"
    );
    let (_, after) = server.get("/api/v1/buildings/hall/pointclouds", OPERATOR).await;
    assert_eq!(after.as_array().unwrap().len(), 2, "{after}");
    assert_eq!(octree_points(&server, "hall").len(), west.len() + east.len());
    // A file that is no cloud of its format is refused at once, and a geo-reference that makes no
    // sense names the field.
    let (status, refused) = upload(
        &server,
        reqwest::Method::POST,
        "/api/v1/buildings/hall/pointclouds?format=las",
        "not a LAS file".into(),
    )
    .await;
    assert_eq!(status, 400, "{refused}");
    let (status, refused) = upload(
        &server,
        reqwest::Method::POST,
        "/api/v1/buildings/hall/pointclouds?format=xyz&transform=2,0,0,0,0,1,0,0,0,0,1,0",
        "1 2 3\n".into(),
    )
    .await;
    assert_eq!(status, 400, "{refused}");
    assert!(
        refused["message"].as_str().unwrap().contains("`transform`"),
        "{refused}"
    );

    // The single upload replaces the default cloud (the west half), keeping its id.
    let first = listed[0]["id"].as_i64().unwrap();
    let (status, d) = upload(
        &server,
        reqwest::Method::PUT,
        "/api/v1/buildings/hall/pointcloud?format=xyz&source=indoor",
        xyz(&west_xyz[..3000]),
    )
    .await;
    assert_eq!(status, 202, "{d}");
    assert_eq!(d["id"].as_i64(), Some(first));
    let job = wait_job(&server, d["job"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "done", "{job}");
    assert_eq!(job["result"]["points"].as_u64(), Some((3000 + east.len()) as u64));
    let (_, one) = server
        .get(&format!("/api/v1/buildings/hall/pointclouds/{first}"), OPERATOR)
        .await;
    assert_eq!(one["points"].as_u64(), Some(3000), "{one}");

    // Removing the east half leaves the west one's octree.
    let second = listed[1]["id"].as_i64().unwrap();
    let (status, removed) = server
        .call(
            reqwest::Method::DELETE,
            &format!("/api/v1/buildings/hall/pointclouds/{second}"),
            Some(OPERATOR),
            None,
        )
        .await;
    assert_eq!(status, 202, "{removed}");
    let job = wait_job(&server, removed["job"].as_i64().unwrap()).await;
    assert_eq!(job["state"], "done", "{job}");
    assert_eq!(octree_points(&server, "hall").len(), 3000);
    let (status, gone) = server
        .call(
            reqwest::Method::DELETE,
            &format!("/api/v1/buildings/hall/pointclouds/{second}"),
            Some(OPERATOR),
            None,
        )
        .await;
    assert_eq!(status, 404, "{gone}");
    let (status, _) = server.get("/api/v1/buildings/nowhere/pointclouds", OPERATOR).await;
    assert_eq!(status, 404);
}
