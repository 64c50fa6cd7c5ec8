//! Checks, figures and pictures over what the store holds: the journey alignment plot and the
//! SHORT per-group query table; the SHORT coverage, mask, duplicate and query checks arrive
//! with the SHORT validation work. It reads
//! records through `curator-schema` types and never changes what ingest stored.

pub mod journey_plot;
pub mod short;
pub mod short_stats;
pub mod still;
