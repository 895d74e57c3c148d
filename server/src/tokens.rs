//! The admin's token endpoints: create (the token is in the reply, and nowhere else ever
//! again), list (config and stored tokens, never a secret), revoke (refused from the next
//! request on). Stored tokens are kept as SHA-256 digests in the `tokens` table.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::Deserialize;
use serde_json::{Value, json};

use crate::auth::{Caller, Role, digest, insert_token, new_secret};
use crate::error::{ApiError, ApiResult};
use crate::state::AppState;
use crate::store::is_unique_violation;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NewToken {
    name: String,
    role: String,
    #[serde(default)]
    responder: Option<String>,
    #[serde(default)]
    incident: Option<i64>,
}

/// Checks a new token's fields, naming the one at fault.
fn caller_of(new: NewToken) -> ApiResult<Caller> {
    let name_ok = !new.name.is_empty()
        && new.name.len() <= 64
        && new.name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if !name_ok {
        return Err(ApiError::bad_request(format!(
            "field `name` = `{}`: use 1-64 of [A-Za-z0-9._-]",
            new.name
        )));
    }
    let role = Role::parse(&new.role).ok_or_else(|| {
        ApiError::bad_request(format!(
            "field `role` = `{}`: expected field-unit, commander, operator or admin",
            new.role
        ))
    })?;
    if new.responder.is_some() && role != Role::Field {
        return Err(ApiError::bad_request(
            "field `responder`: only a field-unit token is bound to a responder".into(),
        ));
    }
    if new.incident.is_some() && !matches!(role, Role::Field | Role::Commander) {
        return Err(ApiError::bad_request(
            "field `incident`: only field-unit and commander tokens are bound to an incident".into(),
        ));
    }
    Ok(Caller {
        name: new.name,
        role,
        responder: new.responder,
        incident: new.incident,
    })
}

#[utoipa::path(post, path = "/api/v1/tokens", tag = "tokens",
    request_body(content = String, description = "`{\"name\",\"role\":\"field-unit|commander|operator|admin\",\"responder\"?,\"incident\"?}`", content_type = "application/json"),
    responses((status = 201, description = "`{\"id\",\"name\",\"role\",\"responder\",\"incident\",\"token\"}`: the token is shown only here"),
        (status = 400, description = "a field is wrong, named"), (status = 403, description = "not an admin"), (status = 409, description = "the name is taken")))]
pub async fn create(
    State(app): State<Arc<AppState>>,
    caller: Caller,
    body: axum::body::Bytes,
) -> ApiResult<(StatusCode, Json<Value>)> {
    caller.require_admin()?;
    let new: NewToken = serde_json::from_slice(&body).map_err(|e| ApiError::bad_request(format!("token: {e}")))?;
    let token = caller_of(new)?;
    if app.tokens.is_configured_name(&token.name) {
        return Err(ApiError::conflict(format!(
            "a configured token is named `{}`",
            token.name
        )));
    }
    let secret = new_secret();
    let id = match insert_token(&app.store, &token, &digest(&secret)).await {
        Err(e) if is_unique_violation(&e) => {
            return Err(ApiError::conflict(format!(
                "a token named `{}` exists (revoked names stay taken)",
                token.name
            )));
        }
        other => other?,
    };
    app.tokens.insert_stored(id, digest(&secret), token.clone());
    tracing::info!(id, name = %token.name, role = token.role.as_str(), by = %caller.name, "token created");
    Ok((
        StatusCode::CREATED,
        Json(json!({"id": id, "name": token.name, "role": token.role.as_str(),
            "responder": token.responder, "incident": token.incident, "token": secret})),
    ))
}

#[utoipa::path(get, path = "/api/v1/tokens", tag = "tokens",
    responses((status = 200, description = "`[{\"id\",\"name\",\"role\",\"responder\",\"incident\",\"source\",\"created_at\",\"revoked_at\"}]`, no secrets"),
        (status = 403, description = "not an admin")))]
pub async fn list(State(app): State<Arc<AppState>>, caller: Caller) -> ApiResult<Json<Vec<Value>>> {
    caller.require_admin()?;
    let mut out: Vec<Value> = app
        .tokens
        .configured()
        .into_iter()
        .map(|c| {
            json!({"id": null, "name": c.name, "role": c.role.as_str(), "responder": c.responder,
                "incident": c.incident, "source": "config", "created_at": null, "revoked_at": null})
        })
        .collect();
    out.extend(app.store.tokens().await?.into_iter().map(|r| {
        json!({"id": r.id, "name": r.name, "role": r.role, "responder": r.responder, "incident": r.incident,
            "source": "database", "created_at": r.created_at, "revoked_at": r.revoked_at})
    }));
    Ok(Json(out))
}

#[utoipa::path(delete, path = "/api/v1/tokens/{id}", tag = "tokens", params(("id" = i64, Path)),
    responses((status = 200, description = "`{\"id\",\"revoked_at\"}`; revoking twice keeps the first time"),
        (status = 403, description = "not an admin"), (status = 404, description = "no such stored token")))]
pub async fn revoke(State(app): State<Arc<AppState>>, caller: Caller, Path(id): Path<i64>) -> ApiResult<Json<Value>> {
    caller.require_admin()?;
    let (name, revoked_at) = app.store.revoke_token(id).await?.ok_or_else(|| {
        ApiError::not_found(format!(
            "no stored token {id} (config tokens are revoked by editing the config)"
        ))
    })?;
    app.tokens.revoke_stored(id);
    tracing::info!(id, name = %name, by = %caller.name, "token revoked");
    Ok(Json(json!({"id": id, "revoked_at": revoked_at})))
}
