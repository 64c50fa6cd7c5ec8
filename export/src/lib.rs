//! Releases, benchmark splits, manifests and baseline scores. It reads records through
//! `curator-schema` and writes export folders; it never changes ingested records.
//!
//! The releases and export work fills this crate; until then it holds no code, so that the
//! workspace already has the shape and the dependency direction it will keep.
