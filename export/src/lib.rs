//! Releases, benchmark splits, manifests and baseline scores. It reads records through
//! `curator-schema` and writes export folders; it never changes ingested records.

pub mod benchmarks;
pub mod card;
pub mod croissant;
pub mod description;
pub mod diff;
pub mod manifest;
pub mod parallel;
pub mod prepare;
pub mod privacy;
pub mod published;
pub mod release;
pub mod sums;
pub mod verify;
pub mod write;

pub use description::{
    Column, ColumnType, Dataset, ExportDescription, ExportFile, ExportRendition, SplitTable,
};
