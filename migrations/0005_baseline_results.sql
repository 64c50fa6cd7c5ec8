-- Scores of the reference baselines computed on a release, kept so that exports reuse them.
-- `entry` is the JSON object that exports put under `computed` in baselines.json.

CREATE TABLE baseline_results (
    release_id       INTEGER NOT NULL REFERENCES releases (release_id),
    benchmark        TEXT NOT NULL,
    -- The seed of the benchmark's seeded splits (short-by-volunteer), 0 for the others.
    split_seed       INTEGER NOT NULL,
    method           TEXT NOT NULL,
    tool_version     TEXT NOT NULL,
    entry            TEXT NOT NULL,
    computed_unix_ns INTEGER NOT NULL,
    PRIMARY KEY (release_id, benchmark, split_seed, method)
) STRICT, WITHOUT ROWID;
