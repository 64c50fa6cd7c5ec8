//! `curator submit`: send a contribution to the curation service over HTTP.
//!
//! The files are walked and hashed locally (each read once for its hash), the service is asked
//! which contents it lacks, only those are uploaded (tus 1.0, resuming an unfinished upload
//! from the offset the server reports), and then the contribution is created from the paths
//! and hashes. The service decides every file's verdict; this command prints them.
//!
//! A run never loops on a dead server: a failed connection is retried a couple of times with
//! short pauses and is then fatal. The service keeps what it acknowledged, so the next run
//! resumes where this one stopped.

use std::process::ExitCode;

use anyhow::{Context, Result, bail};

use crate::flags::submit::SubmitCommand;

mod client;
mod report;
mod upload;
mod walk;

use client::Client;

/// The environment variable holding the caller's access token.
const TOKEN_VARIABLE: &str = "CURATOR_TOKEN";

/// Runs `curator submit`.
pub async fn run(command: SubmitCommand, jobs: usize) -> Result<ExitCode> {
    let (kind, root, options) = match command {
        SubmitCommand::Journey { dir, options } => ("journey", dir, options),
        SubmitCommand::Queries { root, options } => ("queries", root, options),
        SubmitCommand::Models { root, options } => ("model_views", root, options),
    };
    let token = std::env::var(TOKEN_VARIABLE)
        .ok()
        .filter(|t| !t.trim().is_empty())
        .with_context(|| {
            format!(
                "{TOKEN_VARIABLE} is not set: set it to your access token for the service \
                 (a maintainer makes one with `curator token create`)"
            )
        })?;
    let client = Client::new(&options.server, token.trim().to_string())?;
    // The token is checked before any file is read: a bad token or a role that may not
    // submit this kind stops here, not after the uploads.
    let (name, role) = client.whoami().await?;
    if kind == "model_views" && role != "maintainer" {
        bail!(
            "the token {name:?} is a {role}'s; model views are studio work that only a maintainer submits"
        );
    }

    let files = tokio::task::block_in_place(|| walk::walk(&root))?;
    if files.is_empty() {
        bail!("{} holds no files to submit", root.display());
    }
    let files = tokio::task::block_in_place(|| walk::hash_files(files, jobs))?;
    let total_bytes: u64 = files.iter().map(|f| f.bytes).sum();
    tracing::info!(
        "{} files, {:.1} MB, from {}",
        files.len(),
        total_bytes as f64 / 1e6,
        root.display()
    );

    let report = upload::upload_missing(&client, &files, options.chunk_size).await?;
    let answer = client.create_contribution(kind, &files).await?;
    report::print_answer(answer, &report, files.len(), total_bytes, options.json)
}
