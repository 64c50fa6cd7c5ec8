-- RSM journeys: the corridors catalogue, journeys with their frames and wheel samples, the
-- alignment of frames to metres and the findings of the journey checks; and the frames of
-- SHORT query videos.

CREATE TABLE corridors (
    corridor TEXT PRIMARY KEY,
    length_m REAL NOT NULL CHECK (length_m > 0)
) STRICT;

CREATE TABLE journeys (
    journey_id          INTEGER PRIMARY KEY,
    -- Digest of the journey's manifest, video (or frames.csv and frames) and wheel log blobs:
    -- the same journey ingested twice is one row.
    content_key         TEXT NOT NULL UNIQUE CHECK (length(content_key) = 64),
    corridor            TEXT NOT NULL,
    pass                INTEGER NOT NULL CHECK (pass >= 1),
    device              TEXT NOT NULL,
    volunteer           TEXT NOT NULL,
    consent             TEXT,
    notes               TEXT,
    source_path         TEXT NOT NULL,
    manifest_sha256     TEXT NOT NULL REFERENCES blobs (sha256),
    video_sha256        TEXT REFERENCES blobs (sha256),
    wheel_sha256        TEXT NOT NULL REFERENCES blobs (sha256),
    -- The video's first frame on the phone clock, and the rule that gave it.
    video_start_unix_ns INTEGER NOT NULL,
    start_rule          TEXT NOT NULL,
    start_uncertainty_s REAL NOT NULL,
    clock_offset_s      REAL,
    sync_events         TEXT NOT NULL DEFAULT '[]',
    frame_count         INTEGER NOT NULL CHECK (frame_count >= 0),
    ingested_unix_ns    INTEGER NOT NULL
) STRICT;

CREATE INDEX journeys_by_corridor ON journeys (corridor, pass);

CREATE TABLE journey_frames (
    journey_id    INTEGER NOT NULL REFERENCES journeys (journey_id) ON DELETE CASCADE,
    frame_index   INTEGER NOT NULL CHECK (frame_index >= 0),
    pts_s         REAL NOT NULL,
    sha256        TEXT NOT NULL REFERENCES blobs (sha256),
    motion_energy REAL,
    PRIMARY KEY (journey_id, frame_index)
) STRICT, WITHOUT ROWID;

CREATE TABLE wheel_samples (
    journey_id INTEGER NOT NULL REFERENCES journeys (journey_id) ON DELETE CASCADE,
    line       INTEGER NOT NULL,
    t_unix_ns  INTEGER NOT NULL,
    ticks      INTEGER,
    distance_m REAL NOT NULL,
    PRIMARY KEY (journey_id, line)
) STRICT, WITHOUT ROWID;

CREATE TABLE wheel_metadata (
    journey_id INTEGER NOT NULL REFERENCES journeys (journey_id) ON DELETE CASCADE,
    position   INTEGER NOT NULL,
    key        TEXT NOT NULL,
    value      TEXT NOT NULL,
    PRIMARY KEY (journey_id, position)
) STRICT, WITHOUT ROWID;

-- The latest alignment of a journey; re-aligning replaces it.
CREATE TABLE alignments (
    journey_id       INTEGER PRIMARY KEY REFERENCES journeys (journey_id) ON DELETE CASCADE,
    offset_s         REAL NOT NULL,
    offset_source    TEXT NOT NULL CHECK (offset_source IN ('sync', 'given', 'estimated')),
    drift_ppm        REAL NOT NULL,
    confidence       REAL NOT NULL,
    scale            REAL NOT NULL,
    residuals_s      TEXT NOT NULL DEFAULT '[]',
    aligned_unix_ns  INTEGER NOT NULL
) STRICT;

CREATE TABLE frame_positions (
    journey_id     INTEGER NOT NULL REFERENCES alignments (journey_id) ON DELETE CASCADE,
    frame_index    INTEGER NOT NULL,
    t_wheel_unix_s REAL NOT NULL,
    position_m     REAL,
    uncertainty_m  REAL,
    status         TEXT NOT NULL,
    PRIMARY KEY (journey_id, frame_index)
) STRICT, WITHOUT ROWID;

CREATE TABLE journey_findings (
    journey_id  INTEGER NOT NULL REFERENCES alignments (journey_id) ON DELETE CASCADE,
    position    INTEGER NOT NULL,
    code        TEXT NOT NULL,
    severity    TEXT NOT NULL CHECK (severity IN ('error', 'warning', 'info')),
    message     TEXT NOT NULL,
    first_frame INTEGER,
    last_frame  INTEGER,
    PRIMARY KEY (journey_id, position)
) STRICT, WITHOUT ROWID;

-- Frames of a SHORT query video: the VF queries, each keeping its video and index.
CREATE TABLE video_frames (
    asset_id    INTEGER NOT NULL REFERENCES assets (asset_id) ON DELETE CASCADE,
    frame_index INTEGER NOT NULL CHECK (frame_index >= 0),
    pts_s       REAL NOT NULL,
    sha256      TEXT NOT NULL REFERENCES blobs (sha256),
    PRIMARY KEY (asset_id, frame_index)
) STRICT, WITHOUT ROWID;
