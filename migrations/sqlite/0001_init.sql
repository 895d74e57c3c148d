-- Lantern server schema, version 1. Applied at start by `sqlx::migrate!`.

CREATE TABLE buildings (
    id          TEXT PRIMARY KEY,
    name        TEXT NOT NULL,
    plan        TEXT NOT NULL,          -- Lantern GeoJSON floor plan, as uploaded
    levels      TEXT NOT NULL,          -- JSON array of floorplan::Level
    georef      TEXT,                   -- JSON floorplan::GeoReference, if the plan has one
    created_at  INTEGER NOT NULL        -- unix ms
);

-- Prior maps of a building, in the prior crate's binary format.
CREATE TABLE priors (
    building    TEXT NOT NULL REFERENCES buildings(id),
    kind        TEXT NOT NULL,          -- "plan", "scan", ...
    data        BLOB NOT NULL,
    created_at  INTEGER NOT NULL,
    PRIMARY KEY (building, kind)
);

-- Files on disk that belong to a building (uploaded point clouds, Potree octrees).
CREATE TABLE assets (
    building    TEXT NOT NULL REFERENCES buildings(id),
    name        TEXT NOT NULL,
    path        TEXT NOT NULL,
    bytes       INTEGER NOT NULL,
    created_at  INTEGER NOT NULL,
    PRIMARY KEY (building, name)
);

CREATE TABLE jobs (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    kind        TEXT NOT NULL,
    state       TEXT NOT NULL,          -- queued | running | done | failed
    progress    REAL NOT NULL,
    message     TEXT NOT NULL,
    result      TEXT,                   -- JSON
    created_at  INTEGER NOT NULL,
    updated_at  INTEGER NOT NULL
);

CREATE TABLE incidents (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    name        TEXT NOT NULL,
    building    TEXT REFERENCES buildings(id),
    start       TEXT NOT NULL,          -- JSON footslam::StartPose: the default entry
    georef      TEXT,                   -- JSON floorplan::GeoReference (else the building's)
    created_at  INTEGER NOT NULL
);

CREATE TABLE responders (
    incident    INTEGER NOT NULL REFERENCES incidents(id),
    id          TEXT NOT NULL,
    callsign    TEXT NOT NULL,
    team        TEXT NOT NULL,
    grade       TEXT NOT NULL,
    start       TEXT NOT NULL,          -- JSON footslam::StartPose
    created_at  INTEGER NOT NULL,
    PRIMARY KEY (incident, id)
);

-- Every acknowledged NavShoe message. The primary key makes ingest idempotent by seq.
CREATE TABLE messages (
    incident    INTEGER NOT NULL,
    responder   TEXT NOT NULL,
    seq         INTEGER NOT NULL,
    t           REAL NOT NULL,
    x           REAL NOT NULL,
    y           REAL NOT NULL,
    z           REAL NOT NULL,
    heading     REAL NOT NULL,
    stairs      TEXT NOT NULL,
    received_at INTEGER NOT NULL,       -- unix ms, server clock
    PRIMARY KEY (incident, responder, seq)
) WITHOUT ROWID;

-- The fused real-time estimate after each fused message.
CREATE TABLE estimates (
    incident    INTEGER NOT NULL,
    responder   TEXT NOT NULL,
    seq         INTEGER NOT NULL,
    at          INTEGER NOT NULL,       -- received_at of the message
    t           REAL NOT NULL,
    x           REAL NOT NULL,
    y           REAL NOT NULL,
    z           REAL NOT NULL,
    level       INTEGER NOT NULL,
    heading     REAL NOT NULL,
    radius95    REAL NOT NULL,
    converged   INTEGER NOT NULL,
    PRIMARY KEY (incident, responder, seq)
) WITHOUT ROWID;

CREATE INDEX estimates_by_time ON estimates (incident, at);
