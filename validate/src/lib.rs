//! Checks and pictures over what the store holds: today the journey alignment plot; the SHORT
//! coverage, mask, duplicate and query checks arrive with the SHORT validation work. It reads
//! records through `curator-schema` types and never changes what ingest stored.

pub mod journey_plot;
