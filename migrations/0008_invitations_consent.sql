-- Invitations, consent forms and consent records, and withdrawals of consent.
--
-- A consent form is a versioned document of one dataset, kept whole (its Markdown) with its
-- SHA-256; a form never changes once added, a new version is added instead. The newest form
-- of a dataset is the one the join page shows.
CREATE TABLE consent_forms (
    form_id         INTEGER PRIMARY KEY,
    dataset         TEXT NOT NULL CHECK (dataset IN ('rsm', 'short')),
    version         TEXT NOT NULL UNIQUE CHECK (length(version) BETWEEN 1 AND 64),
    sha256          TEXT NOT NULL CHECK (length(sha256) = 64),
    body            TEXT NOT NULL,
    added_by        TEXT NOT NULL,
    added_unix_ns   INTEGER NOT NULL
) STRICT;

CREATE INDEX consent_forms_by_dataset ON consent_forms (dataset, form_id);

CREATE TRIGGER consent_forms_immutable BEFORE UPDATE ON consent_forms
BEGIN SELECT RAISE(ABORT, 'consent forms are immutable: add a new version'); END;
CREATE TRIGGER consent_forms_permanent BEFORE DELETE ON consent_forms
BEGIN SELECT RAISE(ABORT, 'consent forms are immutable: add a new version'); END;

-- An invitation to join one dataset: the link's code is random and only its SHA-256 is kept.
-- It can be used `max_uses` times before `expires_unix_ns`, unless revoked.
CREATE TABLE invitations (
    invitation_id   INTEGER PRIMARY KEY,
    code_sha256     TEXT NOT NULL UNIQUE CHECK (length(code_sha256) = 64),
    dataset         TEXT NOT NULL CHECK (dataset IN ('rsm', 'short')),
    max_uses        INTEGER NOT NULL CHECK (max_uses >= 1),
    uses            INTEGER NOT NULL DEFAULT 0 CHECK (uses >= 0 AND uses <= max_uses),
    created_by      TEXT NOT NULL,
    created_unix_ns INTEGER NOT NULL,
    expires_unix_ns INTEGER NOT NULL,
    revoked_unix_ns INTEGER
) STRICT;

-- What a volunteer told the join page, beside what `volunteer.toml` declares.
ALTER TABLE volunteers ADD COLUMN email TEXT;
ALTER TABLE volunteers ADD COLUMN condition TEXT CHECK (condition IN ('sighted', 'blindfolded'));
ALTER TABLE volunteers ADD COLUMN dataset TEXT CHECK (dataset IN ('rsm', 'short'));
ALTER TABLE volunteers ADD COLUMN invitation_id INTEGER REFERENCES invitations (invitation_id);

-- Every consent given: who (the pseudonym), to which form version (with the form's SHA-256
-- when the store holds the form), when, and through which channel: an invitation, or a
-- declaration in `volunteer.toml` or a journey's `journey.toml`. Records are only added.
CREATE TABLE consent_records (
    consent_id       INTEGER PRIMARY KEY,
    volunteer        TEXT NOT NULL,
    form_version     TEXT NOT NULL,
    form_sha256      TEXT CHECK (form_sha256 IS NULL OR length(form_sha256) = 64),
    channel          TEXT NOT NULL CHECK (channel IN ('invitation', 'declared')),
    invitation_id    INTEGER REFERENCES invitations (invitation_id),
    -- For a declaration: `volunteer.toml`, or `journey.toml` with its journey.
    declared_in      TEXT CHECK (declared_in IN ('volunteer.toml', 'journey.toml')),
    journey_id       INTEGER REFERENCES journeys (journey_id),
    recorded_unix_ns INTEGER NOT NULL,
    CHECK ((channel = 'invitation') = (invitation_id IS NOT NULL)),
    CHECK ((channel = 'declared') = (declared_in IS NOT NULL))
) STRICT;

CREATE INDEX consent_records_by_volunteer ON consent_records (volunteer, consent_id);

CREATE TRIGGER consent_records_immutable BEFORE UPDATE ON consent_records
BEGIN SELECT RAISE(ABORT, 'consent records are never changed'); END;
CREATE TRIGGER consent_records_permanent BEFORE DELETE ON consent_records
BEGIN SELECT RAISE(ABORT, 'consent records are never deleted'); END;

-- A withdrawal of consent: from then on no new release holds that volunteer's records, and
-- exports of earlier releases leave them out. Nothing is deleted.
CREATE TABLE withdrawals (
    volunteer         TEXT PRIMARY KEY,
    withdrawn_unix_ns INTEGER NOT NULL,
    -- The volunteer themself (`/me`) or the maintainer acting on their request.
    recorded_by       TEXT NOT NULL,
    reason            TEXT
) STRICT;

CREATE TRIGGER withdrawals_permanent BEFORE DELETE ON withdrawals
BEGIN SELECT RAISE(ABORT, 'a withdrawal of consent is never undone'); END;
CREATE TRIGGER withdrawals_immutable BEFORE UPDATE ON withdrawals
BEGIN SELECT RAISE(ABORT, 'a withdrawal of consent is never changed'); END;

-- The declarations stored before consent was data become consent records of channel
-- `declared`, dated when their records were first stored.
INSERT INTO consent_records (volunteer, form_version, channel, declared_in, recorded_unix_ns)
    SELECT v.volunteer, trim(v.consent), 'declared', 'volunteer.toml',
           COALESCE((SELECT MIN(a.ingested_unix_ns) FROM assets a
                     WHERE a.volunteer = v.volunteer), 0)
    FROM volunteers v
    WHERE v.consent IS NOT NULL AND trim(v.consent) <> ''
    ORDER BY v.volunteer;
INSERT INTO consent_records (volunteer, form_version, channel, declared_in, journey_id,
                             recorded_unix_ns)
    SELECT j.volunteer, trim(j.consent), 'declared', 'journey.toml', j.journey_id,
           j.ingested_unix_ns
    FROM journeys j
    WHERE j.consent IS NOT NULL AND trim(j.consent) <> ''
    ORDER BY j.journey_id;
