-- The first schema of a curator store: blobs and what their bytes say, the SHORT product
-- catalogue, volunteers, and the dataset records (assets) that point at blobs.

CREATE TABLE store_meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
) STRICT;

-- One row per distinct content. The metadata columns are read from the bytes themselves,
-- so they belong to the blob, not to the record that names it.
CREATE TABLE blobs (
    sha256               TEXT PRIMARY KEY CHECK (length(sha256) = 64),
    bytes                INTEGER NOT NULL CHECK (bytes >= 0),
    media_type           TEXT,
    width                INTEGER,
    height               INTEGER,
    orientation          INTEGER CHECK (orientation BETWEEN 1 AND 8),
    camera_make          TEXT,
    camera_model         TEXT,
    captured_at          TEXT,
    captured_at_offset   TEXT,
    captured_at_utc      TEXT,
    gps_latitude         REAL,
    gps_longitude        REAL,
    gps_altitude_m       REAL,
    warnings             TEXT NOT NULL DEFAULT '[]',
    first_stored_unix_ns INTEGER NOT NULL
) STRICT;

CREATE TABLE products (
    product_id    TEXT PRIMARY KEY,
    name          TEXT NOT NULL,
    first_release TEXT NOT NULL CHECK (first_release IN ('SHORT-30', 'SHORT-100'))
) STRICT;

-- A volunteer as declared in `<volunteer>/volunteer.toml` beside their queries.
CREATE TABLE volunteers (
    volunteer   TEXT PRIMARY KEY,
    consent     TEXT,
    phone_make  TEXT,
    phone_model TEXT
) STRICT;

-- A dataset record: a stored file in its role. The same bytes may be named by several records
-- (validation flags that); the same file at the same place is one record.
CREATE TABLE assets (
    asset_id         INTEGER PRIMARY KEY,
    sha256           TEXT NOT NULL REFERENCES blobs (sha256),
    role             TEXT NOT NULL
                     CHECK (role IN ('model_view', 'model_mask', 'query_still', 'query_video')),
    source_path      TEXT NOT NULL,
    product_id       TEXT NOT NULL REFERENCES products (product_id),
    elevation_index  INTEGER CHECK (elevation_index BETWEEN 1 AND 3),
    rotation_index   INTEGER CHECK (rotation_index BETWEEN 0 AND 11),
    volunteer        TEXT,
    condition        TEXT CHECK (condition IN ('sighted', 'blindfolded')),
    device_make      TEXT,
    device_model     TEXT,
    device_source    TEXT CHECK (device_source IN ('metadata', 'declared')),
    frames_state     TEXT CHECK (frames_state IN ('pending', 'extracted')),
    ingested_unix_ns INTEGER NOT NULL,
    UNIQUE (role, source_path, sha256),
    CHECK ((role IN ('model_view', 'model_mask')) = (elevation_index IS NOT NULL AND rotation_index IS NOT NULL)),
    CHECK ((role IN ('query_still', 'query_video')) = (volunteer IS NOT NULL AND condition IS NOT NULL))
) STRICT;

CREATE INDEX assets_by_product ON assets (product_id, role);
CREATE INDEX assets_by_sha256 ON assets (sha256);
