//! Coverage and quality checks over a store: the SHORT 36-view grid, masks, duplicates and
//! query checks, and RSM plausibility. It reads records through `curator-schema` and reports
//! findings; it never changes what ingest stored.
//!
//! The checks arrive with the SHORT validation work; until then this crate holds no code, so
//! that the workspace already has the shape and the dependency direction it will keep.
