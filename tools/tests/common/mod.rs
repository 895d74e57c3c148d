//! What the server tests share: a real `lantern serve` on a loopback port and a fresh folder,
//! its tokens (one per role, the field token bound to responder `r1`), and JSON requests to it.
//! Used by the tests in `tools/tests/` (each uses part of it).
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

pub const ADMIN: &str = "t-admin";
pub const OPERATOR: &str = "t-operator";
pub const COMMANDER: &str = "t-commander";
pub const FIELD_R1: &str = "t-field-r1";

/// A running `lantern serve` and its data folder.
pub struct Server {
    child: Child,
    pub base: String,
    pub dir: PathBuf,
    pub http: reqwest::Client,
    /// Set when the folder is handed to a restarted server; otherwise removed on drop.
    keep_dir: bool,
}

/// Starts `lantern serve --config CONFIG`; returns the process, the rest of its standard output
/// and the base URL from its first line.
pub fn spawn(config: &Path) -> (Child, BufReader<ChildStdout>, String) {
    spawn_with(config, &[])
}

/// As [`spawn`], with more environment variables (`LANTERN_*` overrides).
pub fn spawn_with(config: &Path, env: &[(&str, &str)]) -> (Child, BufReader<ChildStdout>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_lantern"))
        .args(["serve", "--config"])
        .arg(config)
        .env("RUST_LOG", "warn")
        .envs(env.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start lantern serve");
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
    let mut line = String::new();
    stdout.read_line(&mut line).expect("read the address line");
    let base = line
        .trim()
        .strip_prefix("lantern listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string();
    (child, stdout, base)
}

fn config_text(dir: &Path, extra: &str) -> String {
    format!(
        r#"
listen = "127.0.0.1:0"
database = "{db}"
data_dir = "{assets}"
web_dir = "{web}"
{extra}

[[tokens]]
name = "admin"
role = "admin"
token = "{ADMIN}"

[[tokens]]
name = "operator"
role = "operator"
token = "{OPERATOR}"

[[tokens]]
name = "commander"
role = "commander"
sha256 = "{commander_sha}"

[[tokens]]
name = "field-r1"
role = "field"
token = "{FIELD_R1}"
responder = "r1"

[filter]
particles = 64
"#,
        db = dir.join("lantern.db").display(),
        assets = dir.join("assets").display(),
        web = dir.join("web").display(),
        commander_sha = sha256_hex(COMMANDER),
    )
}

fn sha256_hex(s: &str) -> String {
    lantern_server::auth::digest(s)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl Server {
    /// Starts the binary on a fresh folder; `extra` is TOML appended to the config's top level
    /// (tables must come last in it).
    pub fn start(extra: &str) -> Server {
        let dir = tempfile::tempdir().expect("temp dir").keep();
        Server::start_in(dir, extra)
    }

    pub fn start_in(dir: PathBuf, extra: &str) -> Server {
        Server::start_in_with(dir, extra, &[])
    }

    /// As [`Server::start_in`], with `LANTERN_*` overrides in the environment.
    pub fn start_in_with(dir: PathBuf, extra: &str, env: &[(&str, &str)]) -> Server {
        let config = dir.join("server.toml");
        std::fs::write(&config, config_text(&dir, extra)).expect("config");
        let (child, _, base) = spawn_with(&config, env);
        Server {
            child,
            base,
            dir,
            http: reqwest::Client::new(),
            keep_dir: false,
        }
    }

    /// The server's process id (to send it signals).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGKILL: no drain, no flush.
    pub fn kill9(mut self) -> PathBuf {
        self.child.kill().expect("kill -9");
        self.child.wait().expect("reap");
        self.keep_dir = true;
        self.dir.clone()
    }

    pub async fn call(
        &self,
        method: reqwest::Method,
        path: &str,
        token: Option<&str>,
        body: Option<String>,
    ) -> (u16, Value) {
        let mut request = self.http.request(method, format!("{}{path}", self.base));
        if let Some(t) = token {
            request = request.bearer_auth(t);
        }
        if let Some(b) = body {
            request = request.header("content-type", "application/json").body(b);
        }
        let response = request.send().await.expect("request");
        let status = response.status().as_u16();
        let text = response.text().await.expect("body");
        (status, serde_json::from_str(&text).unwrap_or(Value::String(text)))
    }

    pub async fn get(&self, path: &str, token: &str) -> (u16, Value) {
        self.call(reqwest::Method::GET, path, Some(token), None).await
    }

    pub async fn post(&self, path: &str, token: &str, body: Value) -> (u16, Value) {
        self.call(reqwest::Method::POST, path, Some(token), Some(body.to_string()))
            .await
    }

    pub async fn text(&self, path: &str, token: &str) -> (u16, String) {
        let response = self
            .http
            .get(format!("{}{path}", self.base))
            .bearer_auth(token)
            .send()
            .await
            .expect("request");
        (response.status().as_u16(), response.text().await.expect("body"))
    }

    /// An incident (no building) with responders r1 and r2 at the origin.
    pub async fn incident(&self, georef: Option<Value>) -> i64 {
        let mut body = json!({"name": "test", "start": {"x": 0.0, "y": 0.0, "z": 0.0, "heading": 0.0, "level": 0}});
        if let Some(g) = georef {
            body["georef"] = g;
        }
        let (status, created) = self.post("/api/v1/incidents", OPERATOR, body).await;
        assert_eq!(status, 201, "{created}");
        let id = created["id"].as_i64().expect("id");
        for r in ["r1", "r2"] {
            let (status, reply) = self
                .post(
                    &format!("/api/v1/incidents/{id}/responders"),
                    OPERATOR,
                    json!({"id": r, "callsign": format!("Unit {r}"), "team": "Cyan"}),
                )
                .await;
            assert_eq!(status, 201, "{reply}");
        }
        id
    }

    /// Waits until the responder's live state has fused `seq`.
    pub async fn wait_fused(&self, incident: i64, responder: &str, seq: u64) -> Value {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let (_, states) = self
                .get(&format!("/api/v1/incidents/{incident}/positions"), COMMANDER)
                .await;
            let state = states
                .as_array()
                .and_then(|a| a.iter().find(|s| s["id"] == responder).cloned());
            if let Some(s) = state.filter(|s| s["seq"].as_u64() == Some(seq)) {
                return s;
            }
            assert!(
                Instant::now() < deadline,
                "responder {responder} never fused seq {seq}: {states}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if !self.keep_dir {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}
