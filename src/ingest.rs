//! `curator ingest`: products, model views, queries, corridors and journeys, with their
//! summaries and exit status.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_ingest::{IngestOptions, IngestSummary, TreeKind};
use curator_schema::Store;

use crate::flags::store::IngestCommand;
use crate::output::exit_for;
use crate::{journeys, progress};

pub async fn ingest(store: &Store, command: IngestCommand, jobs: usize) -> Result<ExitCode> {
    let (kind, dir, json) = match command {
        IngestCommand::Products { file, json } => {
            let summary = curator_ingest::ingest_products(store, &file)
                .await
                .context("ingesting the product catalogue")?;
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                println!(
                    "products: {} added, {} updated, {} unchanged, {} rejected",
                    summary.added,
                    summary.updated,
                    summary.unchanged,
                    summary.rejected.len()
                );
                for rejection in &summary.rejected {
                    eprintln!(
                        "rejected {}:{}: {}",
                        rejection.path,
                        rejection.line.unwrap_or(0),
                        rejection.reason
                    );
                }
            }
            return Ok(exit_for(summary.rejected.is_empty()));
        }
        IngestCommand::Corridors { file } => {
            return journeys::ingest_corridors(store, &file).await;
        }
        IngestCommand::Journey { dirs, json } => {
            return journeys::ingest_journeys(store, &dirs, json).await;
        }
        IngestCommand::Models { dir, json } => (TreeKind::Models, dir, json),
        IngestCommand::Queries { dir, json } => (TreeKind::Queries, dir, json),
    };
    let summary = ingest_tree(store, kind, &dir, jobs).await?;
    if json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print_summary(&summary, kind);
    }
    Ok(exit_for(summary.rejected.is_empty()))
}

/// Ingests one tree with a progress bar on a terminal.
pub async fn ingest_tree(
    store: &Store,
    kind: TreeKind,
    dir: &Path,
    jobs: usize,
) -> Result<IngestSummary> {
    let options = IngestOptions {
        jobs,
        ..IngestOptions::default()
    };
    let bar = progress::Bar::new(match kind {
        TreeKind::Models => "model views",
        TreeKind::Queries => "queries",
    });
    curator_ingest::ingest_tree(store, kind, dir, &options, &bar)
        .await
        .with_context(|| format!("ingesting {}", dir.display()))
}

fn print_summary(summary: &IngestSummary, kind: TreeKind) {
    let what = match kind {
        TreeKind::Models => "model views and masks",
        TreeKind::Queries => "queries",
    };
    println!(
        "{what}: {} added, {} already stored, {} rejected ({} new blobs, {:.1} MB written)",
        summary.added,
        summary.duplicates,
        summary.rejected.len(),
        summary.blobs_written,
        summary.bytes_written as f64 / 1e6
    );
    if !summary.ignored.is_empty() {
        println!(
            "ignored {} files that are not contributions (hidden files, Thumbs.db)",
            summary.ignored.len()
        );
    }
    if summary.video_frames > 0 {
        println!(
            "extracted {} frames from query videos (the VF queries)",
            summary.video_frames
        );
    }
    for pending in &summary.videos_pending {
        eprintln!("frames pending for {}: {}", pending.path, pending.reason);
    }
    for rejection in &summary.rejected {
        eprintln!("rejected {}: {}", rejection.path, rejection.reason);
    }
}
