//! `lantern demo`: the server on the embedded SQLite default, the simulated office building
//! loaded (its prior built once and kept in the database), one incident, and simulated
//! responders that post their NavShoe messages over real HTTP once a second, like field units
//! (store and forward: what a failed post did not deliver goes with the next one).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use lantern_server::auth::Role;
use lantern_server::config::{Config, TokenConfig};
use serde_json::{Value, json};

#[derive(clap::Args)]
pub struct Args {
    /// Folder for the database and assets (created on first run).
    #[arg(long, default_value = "data/demo")]
    data_dir: PathBuf,
    #[arg(long, default_value = "127.0.0.1:8080")]
    listen: std::net::SocketAddr,
    /// Simulated responders (alternating the short and the long walk, each its own sensor).
    #[arg(long, default_value_t = 3)]
    responders: usize,
    /// Speed-up: messages per second per responder.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Particles per responder filter.
    #[arg(long, default_value_t = 2000)]
    particles: usize,
    /// The built viewer.
    #[arg(long, default_value = "web/dist")]
    web_dir: PathBuf,
}

pub(super) fn token() -> String {
    use rand::RngExt;
    let bytes: [u8; 16] = rand::rng().random();
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.speed > 0.0 && args.speed.is_finite(),
        "--speed must be a positive number"
    );
    let (admin, commander) = (token(), token());
    let mut config = Config {
        listen: args.listen,
        database: args.data_dir.join("lantern.db"),
        data_dir: args.data_dir.join("assets"),
        web_dir: args.web_dir.clone(),
        ..Config::default()
    };
    config.filter.particles = args.particles;
    config.limits.requests_per_second = 1000;
    config.limits.burst = 1000;
    // Every simulated unit posts from this machine's address.
    config.limits.address_requests_per_second = 10_000;
    config.limits.address_burst = 10_000;
    config.tokens = vec![
        TokenConfig {
            name: "demo-admin".into(),
            role: Role::Admin,
            token: Some(admin.clone()),
            sha256: None,
            responder: None,
            incident: None,
        },
        TokenConfig {
            name: "demo-commander".into(),
            role: Role::Commander,
            token: Some(commander.clone()),
            sha256: None,
            responder: None,
            incident: None,
        },
    ];
    lantern_server::init_logging(false);
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(config.listen)
            .await
            .with_context(|| format!("binding {}", config.listen))?;
        let addr = listener.local_addr()?;
        let server = tokio::spawn(lantern_server::serve(config, listener, lantern_server::stop_signal()));
        let base = format!("http://{addr}");
        let client = Client {
            http: reqwest::Client::new(),
            base: base.clone(),
            token: admin,
        };
        let incident = setup(&client, &args).await?;
        println!("viewer: {base}/?incident={incident}&token={commander}");
        println!("commander token: {commander}");
        let walkers = start_walkers(&client, incident, &args).await?;
        for w in walkers {
            w.await?;
        }
        println!("all simulated walks done; the server keeps running (Ctrl-C to stop)");
        server.await??;
        Ok(())
    })
}

pub(super) struct Client {
    pub http: reqwest::Client,
    pub base: String,
    pub token: String,
}

impl Client {
    pub async fn send(
        &self,
        method: reqwest::Method,
        path: &str,
        body: Option<String>,
    ) -> anyhow::Result<(u16, Value)> {
        let mut request = self
            .http
            .request(method, format!("{}{path}", self.base))
            .bearer_auth(&self.token);
        if let Some(body) = body {
            request = request.header("content-type", "application/json").body(body);
        }
        let response = request.send().await?;
        let status = response.status().as_u16();
        let value = response.json::<Value>().await.unwrap_or(Value::Null);
        Ok((status, value))
    }

    /// Creates an incident (`body` without its start) that starts at `start`; returns its id.
    pub async fn create_incident(&self, mut body: Value, start: &sim::walks::StartPose) -> anyhow::Result<i64> {
        body["start"] = start_json(start);
        let (status, created) = self
            .send(reqwest::Method::POST, "/api/v1/incidents", Some(body.to_string()))
            .await?;
        anyhow::ensure!(status == 201, "creating the incident: {status} {created}");
        created["id"].as_i64().context("incident id")
    }

    /// Adds a responder with an MTw sensor (`body` with its id, without grade and start) at `start`.
    pub async fn create_responder(
        &self,
        incident: i64,
        mut body: Value,
        start: &sim::walks::StartPose,
    ) -> anyhow::Result<()> {
        body["grade"] = json!("mtw");
        body["start"] = start_json(start);
        let (status, reply) = self
            .send(
                reqwest::Method::POST,
                &format!("/api/v1/incidents/{incident}/responders"),
                Some(body.to_string()),
            )
            .await?;
        anyhow::ensure!(status == 201, "creating responder {}: {status} {reply}", body["id"]);
        Ok(())
    }
}

/// A start pose as the API takes it.
fn start_json(s: &sim::walks::StartPose) -> Value {
    json!({"x": s.x, "y": s.y, "z": s.z, "heading": s.heading, "level": s.level})
}

/// The office building (once per data dir) and a fresh incident in it.
async fn setup(client: &Client, args: &Args) -> anyhow::Result<i64> {
    upload_office(client).await?;
    let plan = sim::building::office();
    let start = sim::walks::short_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?.start;
    let body = json!({"name": format!("Demo ({} responders)", args.responders), "building": "office"});
    client.create_incident(body, &start).await
}

/// Uploads the simulated office as building `office` (unless it is there) and waits for its prior.
pub(super) async fn upload_office(client: &Client) -> anyhow::Result<()> {
    let (status, _) = client
        .send(reqwest::Method::GET, "/api/v1/buildings/office", None)
        .await?;
    if status == 404 {
        let plan = sim::building::office().to_geojson_string();
        let (status, created) = client
            .send(reqwest::Method::POST, "/api/v1/buildings?id=office", Some(plan))
            .await?;
        anyhow::ensure!(status == 201, "uploading the office building: {status} {created}");
        let job = created["job"].as_i64().context("job id")?;
        loop {
            let (_, j) = client
                .send(reqwest::Method::GET, &format!("/api/v1/jobs/{job}"), None)
                .await?;
            match j["state"].as_str() {
                Some("done") => break,
                Some("failed") => anyhow::bail!("prior build failed: {}", j["message"]),
                _ => eprintln!(
                    "building the prior of the office: {:.0} %",
                    100.0 * j["progress"].as_f64().unwrap_or(0.0)
                ),
            }
            tokio::time::sleep(Duration::from_secs(1)).await;
        }
    }
    Ok(())
}

/// One task per responder posting its messages at `speed` per second.
async fn start_walkers(
    client: &Client,
    incident: i64,
    args: &Args,
) -> anyhow::Result<Vec<tokio::task::JoinHandle<()>>> {
    let plan = sim::building::office();
    let walks = [
        sim::walks::short_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?,
        sim::walks::long_walk(&plan).map_err(|e| anyhow::anyhow!("{e}"))?,
    ];
    let client = Arc::new(Client {
        http: client.http.clone(),
        base: client.base.clone(),
        token: client.token.clone(),
    });
    let mut tasks = Vec::new();
    for i in 0..args.responders {
        let walk = &walks[i % 2];
        let id = format!("r{}", i + 1);
        let team = if i % 2 == 0 { "Cyan" } else { "Red" };
        let body = json!({"id": id, "callsign": format!("Demo {} ({})", i + 1, walk.name), "team": team});
        client.create_responder(incident, body, &walk.start).await?;
        let messages = sim::sensor::SensorModel::of_grade(sim::sensor::Grade::Mtw, 100 + i as u64).messages(walk);
        let path = format!("/api/v1/incidents/{incident}/responders/{id}/messages");
        let period = Duration::from_secs_f64(1.0 / args.speed);
        tasks.push(tokio::spawn(field_unit(client.clone(), path, messages, period)));
    }
    Ok(tasks)
}

/// Posts one message per period; undelivered messages are resent with the next post.
async fn field_unit(client: Arc<Client>, path: String, messages: Vec<footslam::NavShoeMessage>, period: Duration) {
    let mut outbox: Vec<footslam::NavShoeMessage> = Vec::new();
    let mut tick = tokio::time::interval(period);
    for m in messages {
        tick.tick().await;
        outbox.push(m);
        let body = serde_json::to_string(&outbox).unwrap_or_default();
        match client.send(reqwest::Method::POST, &path, Some(body)).await {
            Ok((200, _)) => outbox.clear(),
            Ok((status, reply)) => eprintln!("{path}: {status} {reply} (kept {} for the next post)", outbox.len()),
            Err(e) => eprintln!("{path}: {e} (kept {} for the next post)", outbox.len()),
        }
    }
}
