//! `curator list assets` and `curator stats short`: the stored records and the SHORT query
//! figures, as tables or JSON.

use std::io::{self, Write};
use std::ops::ControlFlow;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_schema::Store;

pub async fn list_assets(store: &Store, json: bool) -> Result<()> {
    let stdout = io::stdout();
    let mut out = io::BufWriter::new(stdout.lock());
    let mut result = Ok(());
    if !json {
        result = writeln!(
            out,
            "{:>6}  {:<11}  {:<7}  {:<10}  {:<9}  {:<64}  path",
            "id", "role", "product", "cell/group", "size", "sha256"
        );
    }
    if result.is_ok() {
        curator_ops::records::each_asset(store, |record| {
            result = if json {
                serde_json::to_writer(&mut out, record)
                    .map_err(io::Error::from)
                    .and_then(|()| out.write_all(b"\n"))
            } else {
                let cell = match (record.elevation_cm, record.rotation_deg, &record.group) {
                    (Some(e), Some(r), _) => format!("{e}cm/{r}°"),
                    (_, _, Some(group)) => group.to_string(),
                    _ => "-".into(),
                };
                let size = match (record.metadata.width, record.metadata.height) {
                    (Some(w), Some(h)) => format!("{w}×{h}"),
                    _ => "-".into(),
                };
                writeln!(
                    out,
                    "{:>6}  {:<11}  {:<7}  {:<10}  {:<9}  {}  {}",
                    record.asset_id,
                    record.role.as_str(),
                    record.product_id,
                    cell,
                    size,
                    record.sha256,
                    record.path
                )
            };
            if result.is_err() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .await?;
    }
    let result = result.and_then(|()| out.flush());
    match result {
        Err(error) if error.kind() != io::ErrorKind::BrokenPipe => {
            Err(error).context("writing the listing")
        }
        _ => Ok(()),
    }
}

pub async fn stats_short(store: &Store, json: bool) -> Result<ExitCode> {
    let stats = curator_ops::records::short_query_stats(store).await?;
    if json {
        println!("{}", serde_json::to_string(&stats)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{:<6}  {:>9}  {:>8}  {:>8}  {:>9}   (per product, over {} products)",
        "group", "images", "min", "max", "mean", stats.products
    );
    let names = curator_schema::QueryGroup::ALL.map(|g| g.name());
    for group in names.iter().chain(&["all"]) {
        let g = &stats.groups[*group];
        println!(
            "{group:<6}  {:>9}  {:>8}  {:>8}  {:>9.2}",
            g.images, g.per_product_min, g.per_product_max, g.per_product_mean
        );
    }
    if stats.videos_pending_frames > 0 {
        println!(
            "note: {} query videos have their frames pending, so their VF images are not counted",
            stats.videos_pending_frames
        );
    }
    Ok(ExitCode::SUCCESS)
}
