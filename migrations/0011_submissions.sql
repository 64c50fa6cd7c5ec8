-- What became of each file of a contribution sent to the service, as its answer said: stored
-- (accepted), a duplicate of a stored file, rejected with the reason, or ignored. Rejected and
-- duplicate files become no record, so this is the only place a reviewer (and the volunteer)
-- can see them. A submission belongs to the contributions its stored files joined.
CREATE TABLE submissions (
    submission_id    INTEGER PRIMARY KEY,
    submitter        TEXT NOT NULL,
    kind             TEXT NOT NULL CHECK (kind IN ('journey', 'queries', 'model_views')),
    created_unix_ns  INTEGER NOT NULL
) STRICT;

CREATE INDEX submissions_by_submitter ON submissions (submitter);

CREATE TABLE submission_contributions (
    submission_id    INTEGER NOT NULL REFERENCES submissions (submission_id),
    contribution_id  INTEGER NOT NULL REFERENCES contributions (contribution_id),
    PRIMARY KEY (submission_id, contribution_id)
) STRICT;

CREATE INDEX submission_contributions_by_contribution
    ON submission_contributions (contribution_id);

CREATE TABLE submission_files (
    submission_id    INTEGER NOT NULL REFERENCES submissions (submission_id),
    path             TEXT NOT NULL,
    sha256           TEXT NOT NULL CHECK (length(sha256) = 64),
    verdict          TEXT NOT NULL
                     CHECK (verdict IN ('accepted', 'duplicate', 'rejected', 'ignored')),
    reason           TEXT
) STRICT;

CREATE INDEX submission_files_by_submission ON submission_files (submission_id);
