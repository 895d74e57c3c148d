//! `lantern bench sharing`: what FeetSLAM map sharing (`trackers.map_sharing`) does to the
//! accuracy of the responders who enter after others.
//!
//! For each condition (with and without the office's plan prior, sharing off and on) a fresh
//! server is started and three simulated responders of one incident walk the office one after
//! the other: A the long walk, then B the short walk, then C the long walk again, each with its
//! own MTw-grade sensor (seeded). A responder's tracker starts at its first message, so with
//! sharing on B starts from what A walked and C from what A and B walked. Each walk is posted in
//! batches of 1,000 (a unit catching up) and fused before the next responder starts. The errors
//! of the real-time estimates (`/trails`) and of the non-real-time path (`/path`) at the walks'
//! ground-truth points are the figures; A is the control (sharing cannot reach it).

use std::time::Duration;

use anyhow::Context;
use serde_json::{Value, json};
use sim::evaluate::{Fix, accuracy, errors_at_gtps};

use super::bench::{ServerProcess, ServerSettings};
use super::demo::{Client, token, upload_office};

#[derive(clap::Args)]
pub struct Args {
    /// Particles per responder filter.
    #[arg(long, default_value_t = 2000)]
    particles: usize,
    /// Seed of the sensors (responder k uses seed + k).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// `trackers.map_sharing_weight`: weight of each other responder's learned map.
    #[arg(long, default_value_t = 1.0)]
    weight: f64,
    /// Only the conditions without the plan prior (the ones sharing is for).
    #[arg(long)]
    no_plan_only: bool,
    /// The `lantern` binary to run as the server (default: this one).
    #[arg(long)]
    server: Option<std::path::PathBuf>,
}

/// The responders in the order they enter: (id, walk index, sensor seed offset).
const ORDER: [(&str, usize, u64); 3] = [("A", 1, 1), ("B", 0, 2), ("C", 1, 3)];

pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.particles > 0, "--particles must be > 0");
    anyhow::ensure!(
        args.weight > 0.0 && args.weight.is_finite(),
        "--weight must be a positive number"
    );
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    let plan = sim::building::office();
    let walks = [
        sim::walks::short_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?,
        sim::walks::long_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?,
    ];
    println!("| prior | sharing | responder (walk) | RT mean / max m | non-RT mean / max m |\n|---|---|---|---|---|");
    let priors: &[bool] = if args.no_plan_only { &[false] } else { &[false, true] };
    for &with_plan in priors {
        for sharing in [false, true] {
            let rows = runtime.block_on(condition(&args, &walks, with_plan, sharing))?;
            for (id, walk, rt, path) in rows {
                println!(
                    "| {} | {} | {id} ({walk}) | {:.2} / {:.2} | {:.2} / {:.2} |",
                    if with_plan { "plan" } else { "none" },
                    if sharing { "on" } else { "off" },
                    rt.mean,
                    rt.max,
                    path.mean,
                    path.max
                );
            }
        }
    }
    Ok(())
}

type Row = (String, String, sim::evaluate::Accuracy, sim::evaluate::Accuracy);

async fn condition(
    args: &Args,
    walks: &[sim::walks::TrueWalk; 2],
    with_plan: bool,
    sharing: bool,
) -> anyhow::Result<Vec<Row>> {
    let admin = token();
    let settings = ServerSettings {
        binary: args.server.as_deref(),
        data_dir: None,
        tables: format!(
            "[filter]\nparticles = {}\n\n[trackers]\nmap_sharing = {sharing}\nmap_sharing_weight = {}",
            args.particles, args.weight
        ),
    };
    let server = ServerProcess::start(&settings, &[("admin".into(), admin.clone(), None)])?;
    let client = Client {
        http: reqwest::Client::new(),
        base: server.base.clone(),
        token: admin,
    };
    if with_plan {
        upload_office(&client).await?;
    }
    let mut body = json!({"name": "map sharing"});
    if with_plan {
        body["building"] = json!("office");
    }
    let incident = client.create_incident(body, &walks[0].start).await?;
    for (id, w, seed) in ORDER {
        let walk = &walks[w];
        client
            .create_responder(incident, json!({"id": id, "callsign": id}), &walk.start)
            .await?;
        let model = sim::sensor::SensorModel::of_grade(sim::sensor::Grade::Mtw, args.seed + seed);
        let messages = model.messages(walk);
        let path = format!("/api/v1/incidents/{incident}/responders/{id}/messages");
        for batch in messages.chunks(1000) {
            let (status, reply) = client
                .send(reqwest::Method::POST, &path, Some(serde_json::to_string(batch)?))
                .await?;
            anyhow::ensure!(status == 200, "posting for {id}: {status} {reply}");
        }
        let last = messages.last().map_or(0, |m| m.seq);
        wait_fused(&client, incident, id, last).await?;
    }
    // The estimate writer stores in batches: give it its flush interval.
    tokio::time::sleep(Duration::from_secs(1)).await;
    let (status, trails) = client
        .send(
            reqwest::Method::GET,
            &format!("/api/v1/incidents/{incident}/trails?from=0&to={}", i64::MAX),
            None,
        )
        .await?;
    anyhow::ensure!(status == 200, "trails: {status} {trails}");
    let mut rows = Vec::new();
    for (id, w, _) in ORDER {
        let walk = &walks[w];
        let points = trails["responders"]
            .as_array()
            .and_then(|a| a.iter().find(|r| r["id"] == id))
            .map(|r| r["points"].clone())
            .unwrap_or(Value::Null);
        let realtime = fixes(&points);
        let (status, path) = client
            .send(
                reqwest::Method::GET,
                &format!("/api/v1/incidents/{incident}/responders/{id}/path"),
                None,
            )
            .await?;
        anyhow::ensure!(status == 200, "path of {id}: {status} {path}");
        let non_realtime = fixes(&path["points"]);
        let rt = accuracy(&errors_at_gtps(&walk.gtp_visits, &realtime)).context("no real-time estimates")?;
        let nrt = accuracy(&errors_at_gtps(&walk.gtp_visits, &non_realtime)).context("no path")?;
        rows.push((id.to_string(), walk.name.clone(), rt, nrt));
    }
    drop(server);
    Ok(rows)
}

fn fixes(points: &Value) -> Vec<Fix> {
    let mut out: Vec<Fix> = points
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|p| {
                    Some(Fix {
                        t: p["t"].as_f64()?,
                        x: p["x"].as_f64()?,
                        y: p["y"].as_f64()?,
                        z: p["z"].as_f64()?,
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

/// Waits (up to 10 minutes) until the responder's live state has fused `seq`.
async fn wait_fused(client: &Client, incident: i64, id: &str, seq: u64) -> anyhow::Result<()> {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(600);
    loop {
        let (_, states) = client
            .send(
                reqwest::Method::GET,
                &format!("/api/v1/incidents/{incident}/positions"),
                None,
            )
            .await?;
        let fused = states
            .as_array()
            .and_then(|a| a.iter().find(|s| s["id"] == id))
            .and_then(|s| s["seq"].as_u64());
        if fused == Some(seq) {
            return Ok(());
        }
        anyhow::ensure!(
            tokio::time::Instant::now() < deadline,
            "responder {id} did not fuse seq {seq} within 10 minutes (at {fused:?})"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}
