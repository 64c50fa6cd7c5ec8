//! `curator demo`: builds a store from the small sample shipped in the repository, so that a
//! newcomer sees every step of SHORT ingest (and its error reports) without any setup.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use curator_ingest::TreeKind;
use curator_schema::Store;

/// The sample folder of the checkout this binary was built from.
fn default_sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sample")
        .join("short")
}

pub async fn run(store_path: &Path, sample: Option<&Path>, jobs: usize) -> Result<ExitCode> {
    let sample = sample.map_or_else(default_sample, Path::to_path_buf);
    if !sample.join("products.csv").is_file() {
        bail!(
            "no sample at {}: expected products.csv, models/ and queries/ there (pass --sample DIR)",
            sample.display()
        );
    }
    println!("curator demo: SHORT sample from {}", sample.display());
    let (store, created) = Store::init(store_path)
        .await
        .with_context(|| format!("creating the store at {}", store_path.display()))?;
    println!(
        "1. {} the store at {} (curator.db and blobs/sha256/)",
        if created { "created" } else { "reopened" },
        store_path.display()
    );

    let catalogue = sample.join("products.csv");
    let products = curator_ingest::ingest_products(&store, &catalogue)
        .await
        .with_context(|| format!("ingesting {}", catalogue.display()))?;
    println!(
        "2. product catalogue: {} added, {} unchanged",
        products.added, products.unchanged
    );

    for (step, kind, folder) in [
        (3, TreeKind::Models, "models"),
        (4, TreeKind::Queries, "queries"),
    ] {
        let dir = sample.join(folder);
        let summary = crate::ingest_tree(&store, kind, &dir, jobs).await?;
        println!(
            "{step}. {folder}: {} added, {} already stored, {} rejected",
            summary.added,
            summary.duplicates,
            summary.rejected.len()
        );
        for rejection in &summary.rejected {
            let path = Path::new(&rejection.path);
            let shown = path.strip_prefix(&sample).unwrap_or(path);
            println!("   rejected {}: {}", shown.display(), rejection.reason);
        }
        if summary.video_frames > 0 {
            println!(
                "   extracted {} frames from query videos (VF queries)",
                summary.video_frames
            );
        }
        for pending in &summary.videos_pending {
            println!("   frames pending for {}: {}", pending.path, pending.reason);
        }
    }

    let mut by_role: BTreeMap<String, usize> = BTreeMap::new();
    let mut phones: BTreeMap<String, usize> = BTreeMap::new();
    let mut after = 0;
    loop {
        let page = store.list_assets(after, 1000).await?;
        let Some(last) = page.last() else { break };
        after = last.asset_id;
        for record in page {
            let key = match &record.group {
                Some(group) => format!("{} {group}", record.role.as_str()),
                None => record.role.as_str().to_string(),
            };
            *by_role.entry(key).or_default() += 1;
            if let Some(model) = &record.device_model {
                let make = record.device_make.as_deref().unwrap_or("?");
                *phones.entry(format!("{make} {model}")).or_default() += 1;
            }
        }
    }
    println!("5. the store now holds:");
    for (role, count) in &by_role {
        println!("   {count:>4}  {role}");
    }
    if !phones.is_empty() {
        println!(
            "   query phones (from EXIF, or declared by the volunteer): {}",
            phones.keys().cloned().collect::<Vec<_>>().join(", ")
        );
    }
    println!(
        "next: `curator --store {0} list assets --json`, `curator inspect sample/short/queries/*/*/*/*`",
        store_path.display()
    );
    store.close().await;
    Ok(ExitCode::SUCCESS)
}
