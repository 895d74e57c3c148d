-- A job's holder and expiry: the server running it renews it with its incident leases, so that on
-- a shared database a job whose server died is failed by another server (naming the holder)
-- instead of staying `running`. On SQLite (one server) they are written alike; a start fails
-- every job left queued or running.
ALTER TABLE jobs ADD COLUMN holder TEXT;
ALTER TABLE jobs ADD COLUMN expires_at INTEGER;
