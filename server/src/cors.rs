//! CORS for the configured origins only (`cors_origins`); none configured: no CORS headers at
//! all, so browsers keep other sites' pages from reading the API.

use axum::http::{HeaderValue, Method, header};

/// The layer for `origins`, `None` for none; a bad origin is named.
pub fn layer(origins: &[String]) -> anyhow::Result<Option<tower_http::cors::CorsLayer>> {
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
