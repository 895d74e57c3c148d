//! Bearer tokens -> roles. Tokens come from the config and are kept only as SHA-256 digests;
//! each token has its own rate limit (a flood from one token gets 429, the others go on).

use std::collections::HashMap;
use std::num::NonZeroU32;
use std::sync::Arc;

use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use governor::{DefaultKeyedRateLimiter, Quota, RateLimiter};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::config::{Limits, TokenConfig};
use crate::error::ApiError;
use crate::state::AppState;

/// What a token may do; each role includes the ones before it, except that `field` units
/// only post messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    Field,
    Commander,
    Operator,
    Admin,
}

/// The authenticated caller of one request.
#[derive(Clone, Debug)]
pub struct Caller {
    pub name: String,
    pub role: Role,
    /// A field token bound to one responder (and optionally one incident).
    pub responder: Option<String>,
    pub incident: Option<i64>,
}

impl Caller {
    /// Reads positions and live streams (commander, operator, admin).
    pub fn require_reader(&self) -> Result<(), ApiError> {
        self.require(Role::Commander)
    }

    /// Changes buildings, incidents and responders.
    pub fn require_operator(&self) -> Result<(), ApiError> {
        self.require(Role::Operator)
    }

    /// Posts messages for `incident`/`responder`: a field token bound elsewhere is refused.
    pub fn require_poster(&self, incident: i64, responder: &str) -> Result<(), ApiError> {
        match self.role {
            Role::Admin => Ok(()),
            Role::Field => {
                let own_responder = self.responder.as_deref().is_none_or(|r| r == responder);
                let own_incident = self.incident.is_none_or(|i| i == incident);
                if own_responder && own_incident {
                    Ok(())
                } else {
                    Err(ApiError::forbidden(format!(
                        "token `{}` may post only for its own responder, not incident {incident} responder `{responder}`",
                        self.name
                    )))
                }
            }
            _ => Err(ApiError::forbidden(format!(
                "token `{}` has role {:?}; posting messages needs role field or admin",
                self.name, self.role
            ))),
        }
    }

    fn require(&self, least: Role) -> Result<(), ApiError> {
        if self.role >= least {
            Ok(())
        } else {
            Err(ApiError::forbidden(format!(
                "token `{}` has role {:?}; this needs role {:?} or higher",
                self.name, self.role, least
            )))
        }
    }
}

/// The configured tokens by digest, and one rate limiter keyed by token name.
pub struct Tokens {
    by_digest: HashMap<[u8; 32], Caller>,
    limiter: DefaultKeyedRateLimiter<String>,
}

impl Tokens {
    pub fn new(tokens: &[TokenConfig], limits: &Limits) -> anyhow::Result<Tokens> {
        let mut by_digest = HashMap::new();
        for (i, t) in tokens.iter().enumerate() {
            let digest = match (&t.token, &t.sha256) {
                (Some(plain), _) => digest(plain),
                (None, Some(hex)) => {
                    parse_hex_digest(hex).ok_or_else(|| anyhow::anyhow!("tokens[{i}].sha256 is not 64 hex digits"))?
                }
                (None, None) => anyhow::bail!("tokens[{i}] has neither `token` nor `sha256`"),
            };
            let caller = Caller {
                name: t.name.clone(),
                role: t.role,
                responder: t.responder.clone(),
                incident: t.incident,
            };
            by_digest.insert(digest, caller);
        }
        let per_second = NonZeroU32::new(limits.requests_per_second).unwrap_or(NonZeroU32::MIN);
        let burst = NonZeroU32::new(limits.burst.max(1)).unwrap_or(NonZeroU32::MIN);
        let limiter = RateLimiter::keyed(Quota::per_second(per_second).allow_burst(burst));
        Ok(Tokens { by_digest, limiter })
    }

    /// The caller of a presented token, after its rate limit.
    pub fn authenticate(&self, presented: &str) -> Result<Caller, ApiError> {
        let caller = self
            .by_digest
            .get(&digest(presented))
            .ok_or_else(|| ApiError::unauthorized("the bearer token is not known".into()))?;
        if self.limiter.check_key(&caller.name).is_err() {
            metrics::counter!("lantern_rate_limited_total").increment(1);
            return Err(ApiError::rate_limited(format!(
                "token `{}` exceeded its request rate",
                caller.name
            )));
        }
        Ok(caller.clone())
    }
}

/// SHA-256 of a token, as stored.
pub fn digest(token: &str) -> [u8; 32] {
    Sha256::digest(token.as_bytes()).into()
}

fn parse_hex_digest(hex: &str) -> Option<[u8; 32]> {
    let hex = hex.trim();
    if hex.len() != 64 {
        return None;
    }
    let mut out = [0u8; 32];
    for (i, byte) in out.iter_mut().enumerate() {
        *byte = u8::from_str_radix(hex.get(2 * i..2 * i + 2)?, 16).ok()?;
    }
    Some(out)
}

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
