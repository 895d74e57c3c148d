//! The caller of a request, from its bearer token: the extractor every authenticated handler
//! takes (`crate::auth` knows the tokens).

use std::sync::Arc;

use axum::extract::FromRequestParts;
use axum::http::request::Parts;

use crate::auth::Caller;
use crate::error::ApiError;
use crate::state::AppState;

/// `Authorization: Bearer <token>`, or `?token=<token>` (browsers cannot set headers on a
/// websocket).
fn presented_token(parts: &Parts) -> Option<String> {
    if let Some(value) = parts.headers.get(axum::http::header::AUTHORIZATION) {
        let value = value.to_str().ok()?;
        return value.strip_prefix("Bearer ").map(|t| t.trim().to_string());
    }
    let query = parts.uri.query()?;
    query
        .split('&')
        .find_map(|pair| pair.strip_prefix("token=").map(str::to_string))
}

impl FromRequestParts<Arc<AppState>> for Caller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &Arc<AppState>) -> Result<Caller, ApiError> {
        let token = presented_token(parts).ok_or_else(|| {
            ApiError::unauthorized("missing `Authorization: Bearer <token>` header (or `token` query parameter)".into())
        })?;
        state.tokens.authenticate(&token)
    }
}
