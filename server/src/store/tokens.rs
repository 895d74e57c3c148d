//! The `tokens` table: API tokens an admin created, as SHA-256 digests (never the token).

use super::{Store, now_ms, row_struct, with_db};

row_struct! {
    /// A stored token, without its digest.
    #[derive(Clone, Debug)]
    pub struct TokenRow {
        pub id: i64,
        pub name: String,
        pub role: String,
        pub responder: Option<String>,
        pub incident: Option<i64>,
        pub created_at: i64,
        pub revoked_at: Option<i64>,
    }
}

row_struct! {
    /// A token that is not revoked, with its digest, for authentication.
    #[derive(Clone, Debug)]
    pub struct LiveToken {
        pub id: i64,
        pub name: String,
        pub role: String,
        pub sha256: Vec<u8>,
        pub responder: Option<String>,
        pub incident: Option<i64>,
    }
}

/// A new token's fields.
pub struct NewToken<'a> {
    pub name: &'a str,
    pub role: &'a str,
    pub sha256: &'a [u8; 32],
    pub responder: Option<&'a str>,
    pub incident: Option<i64>,
}

impl Store {
    /// Stores a token's digest; returns its row id (a unique violation: the name is taken).
    pub async fn insert_token(&self, t: &NewToken<'_>) -> sqlx::Result<i64> {
        let sql = "INSERT INTO tokens (name, role, sha256, responder, incident, created_at) \
                   VALUES ($1, $2, $3, $4, $5, $6) RETURNING id";
        with_db!(self, pool => {
            sqlx::query_scalar(sql)
                .bind(t.name)
                .bind(t.role)
                .bind(t.sha256.as_slice())
                .bind(t.responder)
                .bind(t.incident)
                .bind(now_ms())
                .fetch_one(pool)
                .await
        })
    }

    pub async fn tokens(&self) -> sqlx::Result<Vec<TokenRow>> {
        let sql = "SELECT id, name, role, responder, incident, created_at, revoked_at FROM tokens ORDER BY id";
        with_db!(self, pool => sqlx::query_as(sql).fetch_all(pool).await)
    }

    pub async fn live_tokens(&self) -> sqlx::Result<Vec<LiveToken>> {
        let sql = "SELECT id, name, role, sha256, responder, incident FROM tokens WHERE revoked_at IS NULL";
        with_db!(self, pool => sqlx::query_as(sql).fetch_all(pool).await)
    }

    /// Stored tokens, revoked ones included.
    pub async fn token_count(&self) -> sqlx::Result<i64> {
        with_db!(self, pool => sqlx::query_scalar("SELECT COUNT(*) FROM tokens").fetch_one(pool).await)
    }

    /// Revokes a token (a second time keeps the first time); its name and revocation time, or
    /// `None` if there is no such token.
    pub async fn revoke_token(&self, id: i64) -> sqlx::Result<Option<(String, i64)>> {
        let sql = "UPDATE tokens SET revoked_at = COALESCE(revoked_at, $1) WHERE id = $2 RETURNING name, revoked_at";
        with_db!(self, pool => sqlx::query_as(sql).bind(now_ms()).bind(id).fetch_optional(pool).await)
    }
}
