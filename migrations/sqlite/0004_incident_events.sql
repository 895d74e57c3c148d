-- Events of an incident that a commander must see and acknowledge: a no-motion alarm (a unit
-- that still reports but has not moved for the configured time: the classic man-down).

CREATE TABLE incident_events (
    id              INTEGER PRIMARY KEY AUTOINCREMENT,
    incident        INTEGER NOT NULL REFERENCES incidents(id),
    responder       TEXT NOT NULL,
    kind            TEXT NOT NULL,          -- "no_motion"
    at              INTEGER NOT NULL,       -- unix ms, server clock, when raised
    still_s         REAL NOT NULL,          -- seconds without motion when raised
    x               REAL NOT NULL,
    y               REAL NOT NULL,
    z               REAL NOT NULL,
    level           INTEGER NOT NULL,
    raised_by       TEXT NOT NULL,          -- token name
    acknowledged_at INTEGER,                -- unix ms, server clock
    acknowledged_by TEXT
);

CREATE INDEX incident_events_by_incident ON incident_events (incident, id);
