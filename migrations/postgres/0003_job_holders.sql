-- A job's holder and expiry (the database's clock, milliseconds): the server running it renews
-- it with its incident leases; a job whose holder stopped renewing is failed by another server,
-- naming the holder, instead of staying `running` for ever.
ALTER TABLE jobs ADD COLUMN holder TEXT, ADD COLUMN expires_at BIGINT;
CREATE INDEX jobs_unfinished ON jobs (state, expires_at) WHERE state IN ('queued', 'running');
