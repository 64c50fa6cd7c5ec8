-- Settings a store keeps for every command and the service that work on it, so that they
-- agree without repeating flags: one row per setting, its value a JSON document read by the
-- crate that owns the setting (the SHORT checks' view sizes, mask levels, thresholds).
CREATE TABLE settings (
    name             TEXT PRIMARY KEY CHECK (length(name) BETWEEN 1 AND 64),
    value_json       TEXT NOT NULL CHECK (json_valid(value_json)),
    changed_unix_ns  INTEGER NOT NULL
) STRICT;
