-- Several point clouds per building (an aerial envelope, indoor scans, stereo sequences), each
-- with its source, how its file is read, its geo-reference and its own transform. The octree and
-- the reconstruction use them merged in the building frame (server/src/pointcloud.rs).

CREATE TABLE pointclouds (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    building    TEXT NOT NULL REFERENCES buildings(id),
    source      TEXT NOT NULL,          -- what took it: aerial | indoor | stereo | scan | other
    format      TEXT NOT NULL,          -- las | laz | ply | e57 | xyz
    scale       REAL NOT NULL,          -- metres per file unit
    up          TEXT NOT NULL,          -- the file's up axis: x, y, z, -x, -y, -z
    georef      TEXT,                   -- JSON floorplan::GeoReference of the cloud's frame; NULL: the building's
    transform   TEXT NOT NULL,          -- JSON 3x4 rows [R | t]: the file (metres, z up) -> the cloud's frame
    path        TEXT NOT NULL,
    bytes       INTEGER NOT NULL,
    points      INTEGER,                -- counted when the file was read whole
    state       TEXT NOT NULL,          -- checking | ready
    is_default  INTEGER NOT NULL,       -- the one `PUT .../pointcloud` replaces
    created_at  INTEGER NOT NULL,       -- unix ms
    updated_at  INTEGER NOT NULL
);

CREATE INDEX pointclouds_by_building ON pointclouds (building, id);

-- Where a building's plan came from: `upload` (a plan posted) or `pointclouds` (reconstructed
-- from its merged clouds, and reconstructed again when they change).
ALTER TABLE buildings ADD COLUMN plan_from TEXT NOT NULL DEFAULT 'upload';

UPDATE buildings SET plan_from = 'pointclouds'
WHERE id IN (SELECT building FROM priors WHERE kind = 'scan');

-- The single upload of before becomes the building's default cloud. Its reading was not stored:
-- metres, z up, the format from the file's extension.
INSERT INTO pointclouds (building, source, format, scale, up, georef, transform, path, bytes, points,
                         state, is_default, created_at, updated_at)
SELECT building, 'scan', lower(replace(path, rtrim(path, replace(path, '.', '')), '')), 1.0, 'z', NULL,
       '[[1,0,0,0],[0,1,0,0],[0,0,1,0]]', path, bytes, NULL, 'ready', 1, created_at, created_at
FROM assets WHERE name = 'upload';
