//! Store and forward: every message joins the backlog; the backlog goes to the server as one
//! POST whenever the link allows, and stays queued (with back-off) when it does not.

use crate::backlog::Backlog;
use crate::backoff::Backoff;
use navshoe_message::NavShoeMessage;
use std::time::{Duration, Instant};

/// Where the messages of one responder go.
#[derive(Clone, Debug)]
pub struct Endpoint {
    /// `http://host:port` of the server.
    pub base_url: String,
    pub incident: String,
    pub responder: String,
    /// A token with the `field` role.
    pub token: String,
    /// PEM certificates to trust for an `https://` server (its own CA, or its certificate
    /// pinned); `None`: the web's public roots.
    pub ca: Option<std::path::PathBuf>,
}

impl Endpoint {
    pub fn messages_url(&self) -> String {
        format!(
            "{}/api/v1/incidents/{}/responders/{}/messages",
            self.base_url.trim_end_matches('/'),
            self.incident,
            self.responder
        )
    }
}

/// A failure that retrying cannot fix.
#[derive(Debug, thiserror::Error)]
pub enum UploadError {
    #[error("the server refused the messages with HTTP {status} at {url}: {body}")]
    Rejected { status: u16, url: String, body: String },
    #[error("{pending} messages still undelivered when the deadline passed (last failure: {last_failure})")]
    Deadline { pending: usize, last_failure: String },
    #[error("CA file {path}: {problem}")]
    Ca { path: String, problem: String },
}

/// What the link did, for the operator's summary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub posts: u64,
    pub failures: u64,
    /// Messages the server accepted (fused, or merged into a fused step of a catch-up).
    pub delivered: u64,
    /// Of the delivered, those merged into the next fused step.
    pub merged: u64,
    pub duplicates: u64,
    /// Messages the server stored but will not fuse: seq, reason code, the server's words
    /// (the first [`KEPT_REJECTIONS`]; `rejected_total` counts them all).
    pub rejected: Vec<Rejection>,
    pub rejected_total: u64,
    pub largest_batch: usize,
    pub last_failure: String,
}

/// A message the server will not fuse, as its reply named it.
#[derive(Clone, Debug, PartialEq)]
pub struct Rejection {
    pub seq: u64,
    pub reason: String,
    pub message: String,
}

/// Rejections kept for the summary.
pub const KEPT_REJECTIONS: usize = 100;

pub struct Uploader {
    agent: ureq::Agent,
    url: String,
    authorization: String,
    backlog: Backlog,
    backoff: Backoff,
    stats: Stats,
}

/// Messages kept while the link is down: a day at one per second.
const BACKLOG_CAPACITY: usize = 86_400;

impl Uploader {
    /// `timeout` bounds each POST; `backoff` spaces the retries. Fails only on an unreadable CA.
    pub fn new(endpoint: &Endpoint, timeout: Duration, backoff: Backoff) -> Result<Self, UploadError> {
        let agent = ureq::Agent::config_builder()
            .timeout_global(Some(timeout))
            .http_status_as_error(false)
            .tls_config(tls_config(endpoint.ca.as_deref())?)
            .build()
            .into();
        Ok(Uploader {
            agent,
            url: endpoint.messages_url(),
            authorization: format!("Bearer {}", endpoint.token),
            backlog: Backlog::new(BACKLOG_CAPACITY),
            backoff,
            stats: Stats::default(),
        })
    }

    /// Queues a message and, if the back-off allows, sends the whole backlog.
    pub fn offer(&mut self, message: NavShoeMessage, now: Instant) -> Result<(), UploadError> {
        self.backlog.push(message);
        self.try_send(now).map(|_| ())
    }

    /// One attempt, if anything waits and the back-off allows; true when the server took it.
    pub fn try_send(&mut self, now: Instant) -> Result<bool, UploadError> {
        if self.backlog.is_empty() || !self.backoff.ready(now) {
            return Ok(false);
        }
        let batch = self.backlog.len();
        self.stats.posts += 1;
        self.stats.largest_batch = self.stats.largest_batch.max(batch);
        match self.post(self.backlog.body()) {
            Ok((status, body)) if (200..300).contains(&status) => {
                self.accepted(batch, &body);
                self.backoff.succeeded();
                Ok(true)
            }
            Ok((status, body)) if !retryable(status) => Err(UploadError::Rejected {
                status,
                url: self.url.clone(),
                body,
            }),
            Ok((status, body)) => {
                self.failed(now, format!("HTTP {status}: {body}"));
                Ok(false)
            }
            Err(e) => {
                self.failed(now, e.to_string());
                Ok(false)
            }
        }
    }

    /// Keeps trying until the backlog is empty or `deadline` passes (sleeping between tries).
    pub fn drain(&mut self, deadline: Instant) -> Result<(), UploadError> {
        loop {
            let now = Instant::now();
            self.try_send(now)?;
            if self.backlog.is_empty() {
                return Ok(());
            }
            let next = self.backoff.next_attempt().unwrap_or(now);
            if next > deadline {
                return Err(UploadError::Deadline {
                    pending: self.backlog.len(),
                    last_failure: self.stats.last_failure.clone(),
                });
            }
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
    }

    pub fn pending(&self) -> usize {
        self.backlog.len()
    }

    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Messages the full backlog had to discard (oldest first).
    pub fn dropped(&self) -> u64 {
        self.backlog.dropped()
    }

    fn post(&self, body: String) -> Result<(u16, String), ureq::Error> {
        let mut response = self
            .agent
            .post(&self.url)
            .header("Authorization", &self.authorization)
            .header("Content-Type", "application/json")
            .send(body)?;
        let status = response.status().as_u16();
        let text = response.body_mut().read_to_string().unwrap_or_default();
        Ok((status, text))
    }

    /// The server answers `{"accepted", "merged", "duplicates", "rejected", "last_seq"}` for every
    /// message of the post: the whole batch is settled (a rejected message would be rejected
    /// again), so it leaves the backlog.
    fn accepted(&mut self, batch: usize, body: &str) {
        let answer: serde_json::Value = serde_json::from_str(body).unwrap_or_default();
        self.backlog.acknowledge_first(batch);
        self.stats.delivered += answer["accepted"].as_u64().unwrap_or(batch as u64);
        self.stats.merged += answer["merged"].as_u64().unwrap_or(0);
        self.stats.duplicates += answer["duplicates"].as_u64().unwrap_or(0);
        for r in answer["rejected"].as_array().into_iter().flatten() {
            self.stats.rejected_total += 1;
            if self.stats.rejected.len() < KEPT_REJECTIONS {
                self.stats.rejected.push(Rejection {
                    seq: r["seq"].as_u64().unwrap_or(0),
                    reason: r["reason"].as_str().unwrap_or("").to_string(),
                    message: r["message"].as_str().unwrap_or("").to_string(),
                });
            }
        }
    }

    fn failed(&mut self, now: Instant, why: String) {
        self.stats.failures += 1;
        self.stats.last_failure = why;
        self.backoff.failed(now);
    }
}

/// rustls with the ring provider, trusting the certificates of `ca` (PEM) or the web's roots.
fn tls_config(ca: Option<&std::path::Path>) -> Result<ureq::tls::TlsConfig, UploadError> {
    use ureq::tls::{Certificate, PemItem, RootCerts, TlsConfig};
    // ring (no aws-lc build); it lacks the post-quantum key exchange that deprecates it.
    #[allow(deprecated)]
    let provider = std::sync::Arc::new(rustls::crypto::ring::default_provider());
    let roots = match ca {
        None => RootCerts::WebPki,
        Some(path) => {
            let failed = |problem: String| UploadError::Ca {
                path: path.display().to_string(),
                problem,
            };
            let pem = std::fs::read(path).map_err(|e| failed(e.to_string()))?;
            let mut certs: Vec<Certificate<'static>> = Vec::new();
            for item in ureq::tls::parse_pem(&pem) {
                if let PemItem::Certificate(c) = item.map_err(|e| failed(e.to_string()))? {
                    certs.push(c);
                }
            }
            if certs.is_empty() {
                return Err(failed("no PEM certificate in it".into()));
            }
            RootCerts::new_with_certs(&certs)
        }
    };
    Ok(TlsConfig::builder()
        .root_certs(roots)
        .unversioned_rustls_crypto_provider(provider)
        .build())
}

/// Server trouble and throttling pass; a bad token or a bad message does not.
fn retryable(status: u16) -> bool {
    status >= 500 || status == 408 || status == 429
}
