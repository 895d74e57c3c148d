-- Version 3: `seq` stored in order over its whole range, and why a stored message was not fused.
--
-- seq is a u64; SQLite integers are i64. Until now it was stored as the same bits, so
-- 2^64 - 1 became -1 and sorted first. From now on it is stored with its top bit flipped
-- (`lantern::seq::to_sql`): stored = seq - 2^63, which keeps SQL order equal to seq order.
-- Rows >= 0 (seq < 2^63) move down by 2^63; rows < 0 (seq >= 2^63, stored as bits) move up.
--
-- `skipped` (new): NULL for a message handed to the filter; otherwise why it was stored but not
-- fused (`late`, `seq_jump`, `time_backwards`, `jump`, `catch_up`, ...). A restart replays exactly
-- the rows whose `skipped` is NULL, in seq order: the order they were fused in.

CREATE TABLE messages_v3 (
    incident    INTEGER NOT NULL,
    responder   TEXT NOT NULL,
    seq         INTEGER NOT NULL,       -- lantern::seq::to_sql(seq)
    t           REAL NOT NULL,
    x           REAL NOT NULL,
    y           REAL NOT NULL,
    z           REAL NOT NULL,
    heading     REAL NOT NULL,
    stairs      TEXT NOT NULL,
    received_at INTEGER NOT NULL,       -- unix ms, server clock
    skipped     TEXT,                   -- NULL: fused; else the reason it was not
    PRIMARY KEY (incident, responder, seq)
) WITHOUT ROWID;

-- Before this version a message older than the last fused one (late, or refused by the filter)
-- was found at replay by having no estimate: that is what marks it here.
INSERT INTO messages_v3
SELECT m.incident, m.responder,
       CASE WHEN m.seq >= 0 THEN m.seq - 9223372036854775807 - 1 ELSE m.seq + 9223372036854775807 + 1 END,
       m.t, m.x, m.y, m.z, m.heading, m.stairs, m.received_at,
       CASE WHEN NOT EXISTS (SELECT 1 FROM estimates e
                             WHERE e.incident = m.incident AND e.responder = m.responder AND e.seq = m.seq)
                 AND m.seq < (SELECT MAX(e.seq) FROM estimates e
                              WHERE e.incident = m.incident AND e.responder = m.responder)
            THEN 'late' END
FROM messages m;

DROP TABLE messages;
ALTER TABLE messages_v3 RENAME TO messages;

CREATE TABLE estimates_v3 (
    incident    INTEGER NOT NULL,
    responder   TEXT NOT NULL,
    seq         INTEGER NOT NULL,       -- lantern::seq::to_sql(seq)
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

INSERT INTO estimates_v3
SELECT incident, responder,
       CASE WHEN seq >= 0 THEN seq - 9223372036854775807 - 1 ELSE seq + 9223372036854775807 + 1 END,
       at, t, x, y, z, level, heading, radius95, converged
FROM estimates;

DROP INDEX estimates_by_time;
DROP TABLE estimates;
ALTER TABLE estimates_v3 RENAME TO estimates;
CREATE INDEX estimates_by_time ON estimates (incident, at);
