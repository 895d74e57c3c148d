//! Bearer tokens -> roles. Tokens come from the config and from the `tokens` table (created by
//! an admin, `crate::tokens`); both are kept only as SHA-256 digests. (The request extractor
//! that authenticates a request is `crate::caller`.) Each token has its own rate
//! limit (a flood from one token gets 429, the others go on). When neither holds an admin token
//! at the first start, one is generated, stored hashed and printed once.

use std::collections::HashMap;
use std::num::NonZeroU32;
use std::sync::RwLock;

use governor::{DefaultKeyedRateLimiter, Quota, RateLimiter};
use sha2::{Digest, Sha256};

use crate::config::{Limits, TokenConfig};
use crate::error::ApiError;
pub use crate::role::Role;
use crate::store::Store;
use crate::store::tokens::NewToken;

/// The authenticated caller of one request.
#[derive(Clone, Debug)]
pub struct Caller {
    pub name: String,
    pub role: Role,
    /// A field token bound to one responder (and optionally one incident).
    pub responder: Option<String>,
    /// Field: posts only in this incident; commander: reads only this incident.
    pub incident: Option<i64>,
}

impl Caller {
    /// Reads buildings, jobs and the list of incidents (commander, operator, admin).
    pub fn require_reader(&self) -> Result<(), ApiError> {
        self.require(Role::Commander)
    }

    /// Reads positions, tracks and the live stream of `incident`: a commander bound to another
    /// incident is refused.
    pub fn require_reader_of(&self, incident: i64) -> Result<(), ApiError> {
        self.require(Role::Commander)?;
        match self.incident {
            Some(own) if self.role == Role::Commander && own != incident => Err(ApiError::forbidden(format!(
                "token `{}` reads only incident {own}, not incident {incident}",
                self.name
            ))),
            _ => Ok(()),
        }
    }

    /// Creates, lists and revokes tokens.
    pub fn require_admin(&self) -> Result<(), ApiError> {
        self.require(Role::Admin)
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

/// The configured and the stored tokens by digest, and one rate limiter keyed by token name.
pub struct Tokens {
    by_digest: HashMap<[u8; 32], Caller>,
    /// Live tokens of the `tokens` table, by digest, with their row id (revoked ones removed).
    stored: RwLock<HashMap<[u8; 32], (i64, Caller)>>,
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
        Ok(Tokens {
            by_digest,
            stored: RwLock::default(),
            limiter,
        })
    }

    /// The configured tokens (name, role, responder, incident), for the admin's list.
    pub fn configured(&self) -> Vec<Caller> {
        let mut all: Vec<Caller> = self.by_digest.values().cloned().collect();
        all.sort_by(|a, b| a.name.cmp(&b.name));
        all
    }

    /// Whether a config token has this name (names are unique across config and database).
    pub fn is_configured_name(&self, name: &str) -> bool {
        self.by_digest.values().any(|c| c.name == name)
    }

    /// Takes a stored token into use (at start, or just created).
    pub fn insert_stored(&self, id: i64, digest: [u8; 32], caller: Caller) {
        self.stored
            .write()
            .expect("stored tokens lock")
            .insert(digest, (id, caller));
    }

    /// Stops accepting a stored token at once.
    pub fn revoke_stored(&self, id: i64) {
        self.stored
            .write()
            .expect("stored tokens lock")
            .retain(|_, (i, _)| *i != id);
    }

    /// Loads the live tokens of the `tokens` table; at the first start, with no admin token in
    /// the config, creates one and returns it (its only appearance in clear).
    pub async fn load(&self, store: &Store) -> anyhow::Result<Option<String>> {
        for row in store.live_tokens().await? {
            let (Some(role), Ok(digest)) = (Role::parse(&row.role), <[u8; 32]>::try_from(row.sha256.as_slice())) else {
                anyhow::bail!("tokens row {}: bad role or digest", row.id);
            };
            let caller = Caller {
                name: row.name,
                role,
                responder: row.responder,
                incident: row.incident,
            };
            self.insert_stored(row.id, digest, caller);
        }
        let any_stored = store.token_count().await?;
        let config_admin = self.by_digest.values().any(|c| c.role == Role::Admin);
        if any_stored > 0 || config_admin {
            return Ok(None);
        }
        let secret = new_secret();
        let caller = Caller {
            name: "first-admin".into(),
            role: Role::Admin,
            responder: None,
            incident: None,
        };
        let id = insert_token(store, &caller, &digest(&secret)).await?;
        self.insert_stored(id, digest(&secret), caller);
        Ok(Some(secret))
    }

    /// The caller of a presented token, after its rate limit.
    pub fn authenticate(&self, presented: &str) -> Result<Caller, ApiError> {
        let digest = digest(presented);
        let stored = self.stored.read().expect("stored tokens lock");
        let caller = self
            .by_digest
            .get(&digest)
            .or_else(|| stored.get(&digest).map(|(_, c)| c))
            .ok_or_else(|| ApiError::unauthorized("the bearer token is not known (or revoked)".into()))?;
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

/// A fresh token: 32 random bytes as 64 hex digits.
pub fn new_secret() -> String {
    use rand::RngExt;
    let bytes: [u8; 32] = rand::rng().random();
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Stores a token's digest; returns its row id.
pub async fn insert_token(store: &Store, caller: &Caller, digest: &[u8; 32]) -> sqlx::Result<i64> {
    let token = NewToken {
        name: &caller.name,
        role: caller.role.as_str(),
        sha256: digest,
        responder: caller.responder.as_deref(),
        incident: caller.incident,
    };
    store.insert_token(&token).await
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
