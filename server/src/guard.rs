//! The HTTP layer's defences, in front of every route: a rate limit per client address that runs
//! before authentication (and a stricter one for failed authentications, so guessing tokens or
//! flooding with bad ones costs the server almost nothing), the media type of bodies (415), the
//! security headers of every response, and CORS (off unless origins are configured).

use std::collections::HashMap;
use std::net::IpAddr;
use std::num::NonZeroU32;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::{ConnectInfo, Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use governor::clock::{Clock, DefaultClock};
use governor::{DefaultKeyedRateLimiter, Quota, RateLimiter};

use crate::config::Limits;
use crate::error::ApiError;
use crate::live::Peer;
use crate::state::AppState;

/// The viewer's policy: its own scripts only; the point-cloud library starts its decoders as
/// workers from blob URLs; styles set inline by the viewer; no framing by other sites.
pub const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; script-src 'self'; worker-src 'self' blob: data:; \
     style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; \
     base-uri 'self'; form-action 'self'; frame-ancestors 'none'";

/// Addresses remembered at most; beyond it the ones no longer blocked are forgotten.
const MAX_BLOCKED: usize = 65_536;

/// Per-address limits, checked before a token is looked at.
pub struct AddressLimits {
    requests: DefaultKeyedRateLimiter<IpAddr>,
    failures: DefaultKeyedRateLimiter<IpAddr>,
    /// Addresses that spent their failed-authentication budget, until when.
    blocked: Mutex<HashMap<IpAddr, Instant>>,
}

impl AddressLimits {
    pub fn new(limits: &Limits) -> AddressLimits {
        let quota = |per_second: u32, burst: u32| {
            Quota::per_second(NonZeroU32::new(per_second).unwrap_or(NonZeroU32::MIN))
                .allow_burst(NonZeroU32::new(burst).unwrap_or(NonZeroU32::MIN))
        };
        AddressLimits {
            requests: RateLimiter::keyed(quota(limits.address_requests_per_second, limits.address_burst)),
            failures: RateLimiter::keyed(quota(limits.failed_auth_per_second, limits.failed_auth_burst)),
            blocked: Mutex::default(),
        }
    }

    /// `Err(seconds to wait)` when the address may not be served now.
    fn admit(&self, ip: IpAddr, now: Instant) -> Result<(), u64> {
        if let Some(until) = self.blocked.lock().expect("blocked lock").get(&ip)
            && *until > now
        {
            return Err((*until - now).as_secs().max(1));
        }
        self.requests
            .check_key(&ip)
            .map_err(|not_until| not_until.wait_time_from(DefaultClock::default().now()).as_secs().max(1))
    }

    /// A request from `ip` was refused for its credentials.
    fn failed(&self, ip: IpAddr, now: Instant) {
        if self.failures.check_key(&ip).is_ok() {
            return;
        }
        let mut blocked = self.blocked.lock().expect("blocked lock");
        if blocked.len() >= MAX_BLOCKED {
            blocked.retain(|_, until| *until > now);
        }
        // Blocked until the failure budget has refilled a little.
        blocked.insert(ip, now + Duration::from_secs(10));
    }
}

/// The rate limits per client address, before any other work.
pub async fn limit_addresses(State(app): State<Arc<AppState>>, request: Request, next: Next) -> Response {
    let ip = request.extensions().get::<ConnectInfo<Peer>>().map(|c| c.0.addr.ip());
    let Some(ip) = ip else { return next.run(request).await };
    let now = Instant::now();
    if let Err(wait) = app.address_limits.admit(ip, now) {
        metrics::counter!("lantern_rate_limited_total").increment(1);
        let mut response = ApiError::rate_limited(format!(
            "too many requests from {ip} (limits.address_requests_per_second, limits.failed_auth_per_second): retry in {wait} s"
        ))
        .into_response();
        if let Ok(v) = HeaderValue::from_str(&wait.to_string()) {
            response.headers_mut().insert(header::RETRY_AFTER, v);
        }
        return response;
    }
    let response = next.run(request).await;
    if response.status() == StatusCode::UNAUTHORIZED {
        app.address_limits.failed(ip, now);
    }
    response
}

/// Bodies of API requests must say they are JSON; the point-cloud upload takes any bytes.
pub async fn require_json(request: Request, next: Next) -> Response {
    let method = request.method();
    // A request has a body only with a non-zero Content-Length or a Transfer-Encoding (RFC 9112,
    // 6.3): a bodiless POST (asking for a recording, acknowledging an alarm) needs no media type.
    let headers = request.headers();
    let has_body = matches!(*method, Method::POST | Method::PUT | Method::PATCH)
        && (headers.contains_key(header::TRANSFER_ENCODING)
            || headers
                .get(header::CONTENT_LENGTH)
                .is_some_and(|l| l.as_bytes() != b"0"));
    let path = request.uri().path();
    let raw_upload = path.ends_with("/pointcloud");
    if !has_body || raw_upload || !path.starts_with("/api/") {
        return next.run(request).await;
    }
    let content_type = request
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if !is_json(content_type) {
        let got = if content_type.is_empty() {
            "none".to_string()
        } else {
            format!("`{content_type}`")
        };
        return ApiError::unsupported_media_type(format!(
            "Content-Type {got}: this endpoint takes `application/json` (floor plans also `application/geo+json`)"
        ))
        .into_response();
    }
    next.run(request).await
}

/// `application/json`, `application/geo+json`, any `application/*+json`, with parameters.
fn is_json(content_type: &str) -> bool {
    let essence = content_type.split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    essence == "application/json" || (essence.starts_with("application/") && essence.ends_with("+json"))
}

/// The security headers every response carries.
pub async fn security_headers(request: Request, next: Next) -> Response {
    let mut response = next.run(request).await;
    let headers = response.headers_mut();
    headers.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    headers.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    headers.insert(header::REFERRER_POLICY, HeaderValue::from_static("no-referrer"));
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CONTENT_SECURITY_POLICY),
    );
    response
}

/// CORS for the configured origins only; none configured: no CORS headers at all, so browsers
/// keep other sites' pages from reading the API.
pub fn cors(origins: &[String]) -> anyhow::Result<Option<tower_http::cors::CorsLayer>> {
    if origins.is_empty() {
        return Ok(None);
    }
    let mut allowed = Vec::with_capacity(origins.len());
    for (i, o) in origins.iter().enumerate() {
        allowed.push(HeaderValue::from_str(o).map_err(|e| anyhow::anyhow!("cors_origins[{i}] `{o}`: {e}"))?);
    }
    Ok(Some(
        tower_http::cors::CorsLayer::new()
            .allow_origin(allowed)
            .allow_methods([Method::GET, Method::POST, Method::PUT, Method::DELETE])
            .allow_headers([header::AUTHORIZATION, header::CONTENT_TYPE]),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_media_types() {
        for ok in [
            "application/json",
            "application/json; charset=utf-8",
            "application/geo+json",
            "Application/JSON",
        ] {
            assert!(is_json(ok), "{ok}");
        }
        for bad in [
            "",
            "text/plain",
            "application/x-www-form-urlencoded",
            "multipart/form-data",
            "application/jsonx",
        ] {
            assert!(!is_json(bad), "{bad}");
        }
    }

    #[test]
    fn failed_authentications_block_the_address_after_the_burst() {
        let limits = Limits {
            failed_auth_per_second: 1,
            failed_auth_burst: 3,
            ..Limits::default()
        };
        let a = AddressLimits::new(&limits);
        let (bad, good): (IpAddr, IpAddr) = ("10.0.0.1".parse().unwrap(), "10.0.0.2".parse().unwrap());
        let now = Instant::now();
        for _ in 0..4 {
            assert!(a.admit(bad, now).is_ok());
            a.failed(bad, now);
        }
        assert!(a.admit(bad, now).is_err(), "blocked after 3 failures");
        assert!(a.admit(good, now).is_ok(), "another address is not");
        assert!(
            a.admit(bad, now + Duration::from_secs(11)).is_ok(),
            "and the block ends"
        );
    }
}
