-- Access tokens of the curation service: only a token's SHA-256 is kept, never the token.
CREATE TABLE tokens (
    token_id        INTEGER PRIMARY KEY,
    name            TEXT NOT NULL UNIQUE,
    role            TEXT NOT NULL CHECK (role IN ('volunteer', 'maintainer')),
    token_sha256    TEXT NOT NULL UNIQUE CHECK (length(token_sha256) = 64),
    created_unix_ns INTEGER NOT NULL,
    revoked_unix_ns INTEGER
) STRICT;
