//! Server configuration: TOML defaults (`config/server.toml`) with `LANTERN_*` environment
//! overrides (`LANTERN_LISTEN=0.0.0.0:8080`, `LANTERN_FILTER__PARTICLES=500`; a double
//! underscore separates nested keys).

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use figment::Figment;
use figment::providers::{Env, Format, Serialized, Toml};
use serde::{Deserialize, Serialize};
use sha2::Digest;

use crate::role::Role;
pub use crate::tls::Tls;

/// The filter configuration built in (config/filter.toml): defaults and the profiles per sensor
/// grade and prior kind, for the trackers, `lantern track` and `lantern eval`.
pub const FILTER_TOML: &str = include_str!("../../config/filter.toml");

/// The built-in filter configuration, parsed.
pub fn builtin_filter_file() -> anyhow::Result<footslam::FilterFile> {
    toml::from_str(FILTER_TOML).map_err(|e| anyhow::anyhow!("parsing the built-in config/filter.toml: {e}"))
}

/// Everything the service reads at start.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Address to listen on; port 0 picks a free port (printed at start).
    pub listen: SocketAddr,
    /// The database: a SQLite file (created with its folder on first start), or a PostgreSQL
    /// server, `postgres://user@host/db` (shared by several servers: `[cluster]`).
    pub database: PathBuf,
    /// Folder for uploaded point clouds and their derived assets.
    pub data_dir: PathBuf,
    /// The built viewer, served at `/`.
    pub web_dir: PathBuf,
    /// Log lines as JSON objects instead of text.
    pub json_logs: bool,
    pub tokens: Vec<TokenConfig>,
    pub limits: Limits,
    /// The filter: config/filter.toml's `[filter]` (built in), with these keys overriding it.
    pub filter: footslam::FilterConfig,
    pub trackers: Trackers,
    pub live: Live,
    pub alarms: Alarms,
    pub cluster: Cluster,
    pub tak: Option<Tak>,
    /// Rerun viewer that operators can stream a responder's filter to (builds with the `rerun`
    /// feature), e.g. `rerun+http://127.0.0.1:9876/proxy`.
    pub rerun_address: Option<String>,
    /// Origins whose pages may call the API from a browser (CORS), e.g. `https://ops.example`;
    /// empty: CORS off.
    pub cors_origins: Vec<String>,
    /// HTTPS with this certificate and key; without it plain HTTP, for a trusted network only.
    pub tls: Option<Tls>,
}

/// One API token. Give `token` (plain) or `sha256` (hex digest of the token, so the config
/// carries no secret). A `field` token may be bound to one responder (and incident).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TokenConfig {
    pub name: String,
    pub role: Role,
    #[serde(default)]
    pub token: Option<String>,
    #[serde(default)]
    pub sha256: Option<String>,
    #[serde(default)]
    pub responder: Option<String>,
    #[serde(default)]
    pub incident: Option<i64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Largest JSON body (message batches, floor plans), bytes. Point-cloud uploads are streamed
    /// to disk and not limited.
    pub body_bytes: usize,
    /// Largest number of messages in one batch.
    pub batch_messages: usize,
    /// Largest seq step from a responder's last accepted message; a message further ahead is
    /// refused (`seq_jump`), so a corrupted counter cannot freeze the responder.
    pub seq_jump: u64,
    /// Largest |x|, |y|, |z| of a message, metres.
    pub message_extent_m: f64,
    /// Requests per second per token (sustained) and burst.
    pub requests_per_second: u32,
    pub burst: u32,
    /// Requests per second per client address (sustained) and burst, before authentication.
    pub address_requests_per_second: u32,
    pub address_burst: u32,
    /// Refused credentials per second per client address and burst; past them the address is
    /// answered 429 for 10 s without its token being looked at.
    pub failed_auth_per_second: u32,
    pub failed_auth_burst: u32,
    /// A floor plan's largest side (bounding box of every feature), metres.
    pub plan_extent_m: f64,
    /// A floor plan's bounding-box area summed over its levels, square metres (what the prior
    /// build's memory and time grow with).
    pub plan_area_m2: f64,
    pub plan_levels: usize,
    pub plan_features: usize,
    /// Points of all the plan's polygons and lines together.
    pub plan_vertices: usize,
    /// Largest point-cloud upload, bytes.
    pub pointcloud_bytes: u64,
    /// Most points a point-cloud job reads (its memory grows with them).
    pub pointcloud_points: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Trackers {
    /// Commands waiting for one tracker; a full queue holds back the poster (back-pressure).
    pub queue: usize,
    /// Filter updates that run at the same time, first come first served; 0: one per core.
    pub workers: usize,
    /// Most messages of one post handed to the filter: a longer catch-up is fused as this many
    /// steps, the messages in between merged into them; 0: no bound.
    pub catch_up: usize,
    /// FeetSLAM: a responder's tracker starts from the building prior combined with what the
    /// other responders of the incident have walked so far.
    pub map_sharing: bool,
    /// Weight of each other responder's learned map when `map_sharing` is on.
    pub map_sharing_weight: f32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Live {
    /// Updates buffered per incident; a client further behind gets a fresh snapshot.
    pub channel: usize,
    /// Points of trail in each responder state.
    pub trail: usize,
    /// A client that does not take a frame within this time is disconnected, milliseconds.
    pub send_timeout_ms: u64,
}

/// The alarms the server raises by itself, whether or not a viewer is open (`crate::alarms`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Alarms {
    /// A unit that still reports but has stayed within a metre on one floor for this long,
    /// seconds, raises the no-motion (man-down) alarm; 0: never.
    pub no_motion_s: f64,
}

impl Default for Alarms {
    fn default() -> Self {
        Alarms { no_motion_s: 30.0 }
    }
}

/// Several servers on one PostgreSQL database (ignored on SQLite): each incident is tracked by
/// the server that holds its lease.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Cluster {
    /// This server's name in the leases; default: host name, process id and a random suffix.
    pub server_id: Option<String>,
    /// How long a lease lasts unless renewed, milliseconds: a dead holder's incidents are taken
    /// over after at most this (plus `renew_ms`).
    pub lease_ms: u64,
    /// How often the leases are renewed and free ones taken, milliseconds.
    pub renew_ms: u64,
    /// How often messages stored by other servers (and, for incidents tracked elsewhere, their
    /// estimates) are read, milliseconds.
    pub poll_ms: u64,
}

impl Default for Cluster {
    fn default() -> Self {
        Cluster {
            server_id: None,
            lease_ms: 5_000,
            renew_ms: 1_000,
            poll_ms: 250,
        }
    }
}

/// Cursor on Target push to a TAK server.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tak {
    /// e.g. `127.0.0.1:8087` (TCP) or `239.2.3.1:6969` (UDP).
    pub address: SocketAddr,
    pub protocol: TakProtocol,
    /// Seconds between pushes of every responder's position.
    #[serde(default = "default_tak_interval")]
    pub interval_s: f64,
    /// Seconds a report stays valid (`stale` - `time`).
    #[serde(default = "default_tak_stale")]
    pub stale_s: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TakProtocol {
    Tcp,
    Udp,
}

fn default_tak_interval() -> f64 {
    2.0
}

fn default_tak_stale() -> f64 {
    30.0
}

impl Default for Config {
    fn default() -> Self {
        Config {
            listen: "127.0.0.1:8080".parse().expect("literal address"),
            database: PathBuf::from("data/lantern.db"),
            data_dir: PathBuf::from("data/assets"),
            web_dir: PathBuf::from("web/dist"),
            json_logs: false,
            tokens: Vec::new(),
            limits: Limits::default(),
            // One source of filter defaults for the tools and the server: `[filter]` of the
            // built-in config/filter.toml; the server's own `[filter]` only overrides it.
            filter: builtin_filter_file()
                .expect("the built-in config/filter.toml parses (tested)")
                .filter,
            trackers: Trackers::default(),
            live: Live::default(),
            alarms: Alarms::default(),
            cluster: Cluster::default(),
            tak: None,
            rerun_address: None,
            cors_origins: Vec::new(),
            tls: None,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            body_bytes: 16 << 20,
            batch_messages: 10_000,
            seq_jump: 1_000_000,
            message_extent_m: 100_000.0,
            requests_per_second: 50,
            burst: 200,
            address_requests_per_second: 200,
            address_burst: 400,
            failed_auth_per_second: 1,
            failed_auth_burst: 20,
            plan_extent_m: 1_000.0,
            plan_area_m2: 2_000_000.0,
            plan_levels: 100,
            plan_features: 50_000,
            plan_vertices: 1_000_000,
            pointcloud_bytes: 4 << 30,
            pointcloud_points: 8_000_000,
        }
    }
}

impl Default for Trackers {
    fn default() -> Self {
        Trackers {
            queue: 1024,
            workers: 0,
            catch_up: 600,
            map_sharing: false,
            map_sharing_weight: 1.0,
        }
    }
}

impl Default for Live {
    fn default() -> Self {
        Live {
            channel: 256,
            trail: 60,
            send_timeout_ms: 5_000,
        }
    }
}

/// The top-level keys that `LANTERN_*` variables may set. Other `LANTERN_*` names (a shell's
/// `LANTERN_BIN`, say) belong to other tools and are left alone rather than refused.
const CONFIG_KEYS: [&str; 15] = [
    "listen",
    "database",
    "data_dir",
    "web_dir",
    "json_logs",
    "tokens",
    "limits",
    "filter",
    "trackers",
    "live",
    "alarms",
    "cluster",
    "tak",
    "cors_origins",
    "tls",
];

fn is_config_key(key: &str) -> bool {
    // Nested keys arrive as `filter.particles` (or `filter__particles` before splitting).
    let top = key.split('.').next().unwrap_or(key);
    let top = top.split("__").next().unwrap_or(top);
    CONFIG_KEYS.iter().any(|k| k.eq_ignore_ascii_case(top))
}

impl Config {
    /// Defaults, then the TOML file (if given), then `LANTERN_*` variables.
    pub fn load(file: Option<&Path>) -> anyhow::Result<Config> {
        let mut figment = Figment::from(Serialized::defaults(Config::default()));
        if let Some(file) = file {
            anyhow::ensure!(file.exists(), "config file {} does not exist", file.display());
            figment = figment.merge(Toml::file(file));
        }
        let config: Config = figment
            .merge(
                Env::prefixed("LANTERN_")
                    .split("__")
                    .filter(|key| is_config_key(key.as_str())),
            )
            .extract()
            .map_err(|e| anyhow::anyhow!("config: {e}"))?;
        config.check()?;
        Ok(config)
    }

    /// Refuses configurations that would misbehave later.
    pub fn check(&self) -> anyhow::Result<()> {
        for (i, t) in self.tokens.iter().enumerate() {
            anyhow::ensure!(
                t.token.is_some() != t.sha256.is_some(),
                "tokens[{i}] ({}): give exactly one of `token` and `sha256`",
                t.name
            );
            if let Some(example) = example_token(t) {
                anyhow::bail!(
                    "tokens[{i}] ({}) is `{example}...`, an example token of config/server.toml, which anyone can read: \
                     make a real one with `openssl rand -hex 32`, keep it out of the file with \
                     `sha256 = \"<printf %s \"$TOKEN\" | sha256sum>\"`, or remove every [[tokens]] entry \
                     and the first start creates an admin token and prints it once",
                    t.name
                );
            }
        }
        anyhow::ensure!(self.trackers.queue > 0, "trackers.queue must be > 0");
        anyhow::ensure!(self.live.channel > 0, "live.channel must be > 0");
        anyhow::ensure!(
            (0.0..=86_400.0).contains(&self.alarms.no_motion_s),
            "alarms.no_motion_s must be in [0, 86400] seconds (0: no no-motion alarm)"
        );
        anyhow::ensure!(
            self.cluster.renew_ms > 0 && self.cluster.renew_ms < self.cluster.lease_ms,
            "cluster.renew_ms must be > 0 and below cluster.lease_ms (a lease must be renewed before it expires)"
        );
        let problems = self.filter.problems();
        anyhow::ensure!(problems.is_empty(), "filter: {}", problems.join("; "));
        crate::cors::layer(&self.cors_origins)?;
        if let Some(tls) = &self.tls {
            // A missing or broken certificate is refused now, not at the first connection.
            crate::tls::Certificates::load(tls)?;
        }
        anyhow::ensure!(self.limits.seq_jump > 0, "limits.seq_jump must be > 0");
        anyhow::ensure!(
            self.limits.message_extent_m.is_finite() && self.limits.message_extent_m > 0.0,
            "limits.message_extent_m must be a positive number of metres"
        );
        anyhow::ensure!(
            self.limits.requests_per_second > 0,
            "limits.requests_per_second must be > 0"
        );
        Ok(())
    }
}

/// Tokens published as examples (in config/server.toml and its history): refused at start.
fn example_token(t: &TokenConfig) -> Option<&'static str> {
    const EXAMPLES: [&str; 3] = ["change-me-admin", "change-me-commander", "change-me-field-r1"];
    if t.token.as_deref().is_some_and(|plain| plain.starts_with("change-me")) {
        return Some("change-me");
    }
    EXAMPLES.into_iter().find(|e| match (&t.token, &t.sha256) {
        (Some(plain), _) => plain == e,
        (None, Some(hex)) => {
            let d: [u8; 32] = sha2::Sha256::digest(e.as_bytes()).into();
            hex.eq_ignore_ascii_case(&d.iter().map(|b| format!("{b:02x}")).collect::<String>())
        }
        (None, None) => false,
    })
}

#[cfg(test)]
mod env_tests {
    #[test]
    fn only_config_keys_are_taken_from_the_environment() {
        assert!(super::is_config_key("listen"));
        assert!(super::is_config_key("filter.particles"));
        assert!(super::is_config_key("FILTER__PARTICLES"));
        assert!(!super::is_config_key("bin"));
        assert!(!super::is_config_key("url"));
    }

    /// The server's filter defaults are config/filter.toml's, as the tools' are; the server's
    /// `[filter]` only overrides the keys it names.
    #[test]
    fn the_servers_filter_is_filter_toml_with_its_own_keys_on_top() {
        let tools = super::builtin_filter_file().unwrap().filter;
        assert_eq!(super::Config::default().filter, tools);
        // filter.toml's start heading sigma (0.26 rad) is not the engine's built-in 15 degrees:
        // the server must take the file's.
        assert_ne!(
            tools.start_sigma_heading,
            footslam::FilterConfig::default().start_sigma_heading
        );
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("server.toml");
        std::fs::write(&file, "[filter]\nparticles = 64\nsigma_step = 0.05\n").unwrap();
        let loaded = super::Config::load(Some(&file)).unwrap().filter;
        assert_eq!((loaded.particles, loaded.sigma_step), (64, 0.05));
        assert_eq!(
            (loaded.start_sigma_heading, loaded.sigma_turn, loaded.particles_max),
            (tools.start_sigma_heading, tools.sigma_turn, tools.particles_max)
        );
    }
}
