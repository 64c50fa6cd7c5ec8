-- Review and releases: every contribution (a journey, a volunteer's batch of queries, a
-- product's set of model views) is pending, accepted or rejected; a release freezes the
-- accepted, consented records of one dataset into an immutable manifest blob.

-- `subject` names what the contribution is of: the volunteer (queries), the product id (model
-- views) or the journey id (a journey). New records of a subject join its pending contribution;
-- once that is decided, the next records open a new one.
CREATE TABLE contributions (
    contribution_id INTEGER PRIMARY KEY,
    kind            TEXT NOT NULL CHECK (kind IN ('journey', 'queries', 'model_views')),
    subject         TEXT NOT NULL,
    state           TEXT NOT NULL DEFAULT 'pending'
                    CHECK (state IN ('pending', 'accepted', 'rejected')),
    reason          TEXT,
    decided_by      TEXT,
    decided_unix_ns INTEGER,
    created_unix_ns INTEGER NOT NULL,
    CHECK ((state = 'pending') = (decided_by IS NULL))
) STRICT;

CREATE UNIQUE INDEX contributions_one_pending ON contributions (kind, subject)
    WHERE state = 'pending';

-- Every decision, in order: a contribution may be decided again, and the history stays.
CREATE TABLE review_events (
    event_id        INTEGER PRIMARY KEY,
    contribution_id INTEGER NOT NULL REFERENCES contributions (contribution_id),
    state           TEXT NOT NULL CHECK (state IN ('accepted', 'rejected')),
    reason          TEXT,
    decided_by      TEXT NOT NULL,
    decided_unix_ns INTEGER NOT NULL
) STRICT;

ALTER TABLE assets ADD COLUMN contribution_id INTEGER REFERENCES contributions (contribution_id);
ALTER TABLE journeys ADD COLUMN contribution_id INTEGER REFERENCES contributions (contribution_id);
CREATE INDEX assets_by_contribution ON assets (contribution_id);

-- Records stored before review existed become pending contributions.
INSERT INTO contributions (kind, subject, created_unix_ns)
    SELECT 'model_views', product_id, MIN(ingested_unix_ns) FROM assets
    WHERE role IN ('model_view', 'model_mask') GROUP BY product_id;
INSERT INTO contributions (kind, subject, created_unix_ns)
    SELECT 'queries', volunteer, MIN(ingested_unix_ns) FROM assets
    WHERE role IN ('query_still', 'query_video') GROUP BY volunteer;
INSERT INTO contributions (kind, subject, created_unix_ns)
    SELECT 'journey', CAST(journey_id AS TEXT), ingested_unix_ns FROM journeys ORDER BY journey_id;
UPDATE assets SET contribution_id = (
    SELECT c.contribution_id FROM contributions c
    WHERE c.state = 'pending'
      AND c.kind = CASE WHEN assets.role IN ('model_view', 'model_mask')
                        THEN 'model_views' ELSE 'queries' END
      AND c.subject = CASE WHEN assets.role IN ('model_view', 'model_mask')
                           THEN assets.product_id ELSE assets.volunteer END);
UPDATE journeys SET contribution_id = (
    SELECT c.contribution_id FROM contributions c
    WHERE c.kind = 'journey' AND c.subject = CAST(journeys.journey_id AS TEXT));

-- Releases never change once written: the triggers refuse updates and deletes.
CREATE TABLE releases (
    release_id        INTEGER PRIMARY KEY,
    dataset           TEXT NOT NULL CHECK (dataset IN ('rsm', 'short')),
    version           TEXT NOT NULL,
    major             INTEGER NOT NULL CHECK (major >= 0),
    minor             INTEGER NOT NULL CHECK (minor >= 0),
    patch             INTEGER NOT NULL CHECK (patch >= 0),
    parent_release_id INTEGER REFERENCES releases (release_id),
    manifest_sha256   TEXT NOT NULL REFERENCES blobs (sha256),
    records           INTEGER NOT NULL CHECK (records >= 0),
    notes             TEXT NOT NULL,
    created_by        TEXT NOT NULL,
    created_unix_ns   INTEGER NOT NULL,
    UNIQUE (dataset, version),
    UNIQUE (dataset, major, minor, patch)
) STRICT;

CREATE TABLE release_contributions (
    release_id      INTEGER NOT NULL REFERENCES releases (release_id),
    contribution_id INTEGER NOT NULL REFERENCES contributions (contribution_id),
    PRIMARY KEY (release_id, contribution_id)
) STRICT, WITHOUT ROWID;

CREATE TRIGGER releases_immutable BEFORE UPDATE ON releases
BEGIN SELECT RAISE(ABORT, 'releases are immutable'); END;
CREATE TRIGGER releases_permanent BEFORE DELETE ON releases
BEGIN SELECT RAISE(ABORT, 'releases are immutable'); END;
CREATE TRIGGER release_contributions_immutable BEFORE UPDATE ON release_contributions
BEGIN SELECT RAISE(ABORT, 'releases are immutable'); END;
CREATE TRIGGER release_contributions_permanent BEFORE DELETE ON release_contributions
BEGIN SELECT RAISE(ABORT, 'releases are immutable'); END;
