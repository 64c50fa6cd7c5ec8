//! Reading what contributors send: stills, masks and videos; their hashes and metadata; the
//! SPEC §4 layout rules; and ingest into the store.
//!
//! This crate reads files and decides what they are; every SQL statement and the blob layout
//! belong to `curator-schema`. It knows nothing of command lines, terminals or HTTP: progress is
//! reported through the [`Progress`] trait.

pub mod align;
pub mod corridors;
pub mod inspect;
pub mod journey;
pub mod layout;
pub mod metadata;
mod pipeline;
pub mod renditions;
pub mod video;
pub mod wheel;

pub use inspect::{InspectOptions, InspectReport, VideoReport, inspect_file, inspect_files};
pub use pipeline::{
    CatalogueSummary, IngestError, IngestOptions, IngestSummary, NoProgress, Progress, Rejection,
    TreeKind, ingest_products, ingest_tree, out_of_space,
};
