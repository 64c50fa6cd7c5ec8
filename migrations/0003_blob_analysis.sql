-- What validation learnt from a blob's pixels (decodability, perceptual hash, mask statistics).
-- A blob's bytes never change, so a row stays true until the analysis itself changes: `version`
-- names the analysis that wrote it, and a newer analysis redoes only older rows.

CREATE TABLE blob_analysis (
    sha256             TEXT PRIMARY KEY REFERENCES blobs (sha256),
    version            INTEGER NOT NULL,
    kind               TEXT NOT NULL CHECK (kind IN ('picture', 'mask')),
    decoded            INTEGER NOT NULL CHECK (decoded IN (0, 1)),
    error              TEXT,
    width              INTEGER,
    height             INTEGER,
    -- 64-bit difference hash of the picture, as a signed integer, and its 16 × 16 grey
    -- thumbnail, which confirms a close hash.
    dhash              INTEGER,
    thumbnail          BLOB,
    -- Mask statistics: the distinct grey levels (JSON array), object pixels (non-zero), the
    -- object's bounding box (inclusive), and which frame edges it touches ("tblr" letters).
    mask_levels        TEXT,
    mask_object_pixels INTEGER,
    bbox_x0            INTEGER,
    bbox_y0            INTEGER,
    bbox_x1            INTEGER,
    bbox_y1            INTEGER,
    mask_edges         TEXT,
    analysed_unix_ns   INTEGER NOT NULL
) STRICT;
