//! The HTTP layer's defences, in front of every route: the rate limit per client address that
//! runs before authentication (`crate::address_limits`), the media type of bodies (415) and the
//! security headers of every response. CORS is `crate::cors`.

use std::sync::Arc;
use std::time::Instant;

use crate::error::ApiError;
use crate::live::Peer;
use crate::state::AppState;
use axum::extract::{ConnectInfo, Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// The viewer's policy: its own scripts only; the point-cloud library starts its decoders as
/// workers from blob URLs; styles set inline by the viewer; no framing by other sites.
pub const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; script-src 'self'; worker-src 'self' blob: data:; \
     style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; \
     base-uri 'self'; form-action 'self'; frame-ancestors 'none'";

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
    let raw_upload = path.ends_with("/pointcloud") || path.ends_with("/pointclouds") || path.contains("/pointclouds/");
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
}
