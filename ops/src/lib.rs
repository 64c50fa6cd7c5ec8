//! The use cases that the `curator` command line and the curation service share: each one
//! function with a typed request and a typed outcome, built from the pipeline crates
//! (`schema`, `ingest`, `validate`, `export`, `evaluate`). This is the only crate that depends
//! on both `export` and `evaluate`.
//!
//! It must not know HTTP, clap or terminals: the adapters parse their input, call a use case
//! here and render its outcome. Every domain decision (what a submission stores, how a stored
//! journey is aligned, what an export holds) is made here or below, never in an adapter.

pub mod baseline;
pub mod check;
pub mod consent;
pub mod contribute;
pub mod curation;
pub mod download;
pub mod evaluate;
pub mod evidence;
pub mod export;
pub mod invitations;
pub mod journey;
pub mod people;
pub mod queue;
pub mod records;
pub mod release;
pub mod releases;
pub mod review;
pub mod rsm_stats;
mod scores;
pub mod settings;
pub mod submission;
pub mod thumbnails;
pub mod uploads;
pub mod wire;
