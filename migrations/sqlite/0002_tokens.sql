-- API tokens created through the admin endpoints (`/api/v1/tokens`), version 2.
-- Only the SHA-256 of a token is stored; the token itself is shown once, when it is created.
-- Tokens in the config file are not stored here; they keep working beside these.

CREATE TABLE tokens (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    name        TEXT NOT NULL UNIQUE,   -- also the rate limiter's key
    role        TEXT NOT NULL,          -- field | commander | operator | admin
    sha256      BLOB NOT NULL UNIQUE,   -- 32 bytes
    responder   TEXT,                   -- a field token may post only for this responder
    incident    INTEGER,                -- field: posts only here; commander: reads only this incident
    created_at  INTEGER NOT NULL,       -- unix ms
    revoked_at  INTEGER                 -- unix ms; a revoked token is refused (401)
);
