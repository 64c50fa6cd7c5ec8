-- Sign-in sessions of the pages: the browser's cookie holds a random id, the store only its
-- SHA-256. A session belongs to the token it was opened with and ends when that token is
-- revoked, when it is signed out (revoked_unix_ns), when it has been idle too long (from
-- last_seen_unix_ns) or at its absolute expiry.
CREATE TABLE sessions (
    session_id        INTEGER PRIMARY KEY,
    session_sha256    TEXT NOT NULL UNIQUE CHECK (length(session_sha256) = 64),
    token_id          INTEGER NOT NULL REFERENCES tokens (token_id),
    created_unix_ns   INTEGER NOT NULL,
    last_seen_unix_ns INTEGER NOT NULL,
    expires_unix_ns   INTEGER NOT NULL,
    revoked_unix_ns   INTEGER
) STRICT;

CREATE INDEX sessions_by_token ON sessions (token_id);
