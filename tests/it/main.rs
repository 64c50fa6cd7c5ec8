//! End-to-end tests of the `curator` binary, one test binary with a module per capability.

mod check;
mod consent;
mod demo;
mod evaluate;
mod heic;
mod ingest;
mod inspect;
mod journey;
mod protocols;
mod release;
mod renditions;
mod server;
mod service;
mod soak;
mod stats;
mod submit;
mod support;
mod token;
mod validate;
