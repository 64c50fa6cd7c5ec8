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

/// `curator stats rsm`.
pub async fn stats_rsm(store: &Store, json: bool, compare_published: bool) -> Result<ExitCode> {
    use curator_ops::rsm_stats::{Spread, published, rsm_stats};
    let stats = rsm_stats(store).await?;
    let published = compare_published.then(published);
    if json {
        let mut value = serde_json::to_value(&stats)?;
        if let Some(published) = &published {
            value["published"] = serde_json::to_value(published)?;
        }
        println!("{}", serde_json::to_string(&value)?);
        return Ok(ExitCode::SUCCESS);
    }
    let spread = |s: Option<Spread>, digits: usize| {
        s.map_or_else(
            || format!("{:>22}", "-"),
            |s| {
                format!(
                    "{:>8.d$} {:>6.d$} {:>6.d$}",
                    s.mean,
                    s.min,
                    s.max,
                    d = digits
                )
            },
        )
    };
    println!(
        "{:<8} {:>6}  {:<24} {:>22}  {:>22}  {:>22}",
        "corridor",
        "passes",
        "devices",
        "length m: mean min max",
        "frames: mean min max",
        "duration s: mean min max"
    );
    for c in &stats.corridors {
        let devices: Vec<String> = c.devices.iter().map(|(d, n)| format!("{d} {n}")).collect();
        println!(
            "{:<8} {:>6}  {:<24} {}  {}  {}",
            c.corridor,
            c.passes,
            devices.join(", "),
            spread(c.length_m, 1),
            spread(c.frames, 0),
            spread(c.duration_s, 1)
        );
    }
    let devices: Vec<String> = stats
        .devices
        .iter()
        .map(|(d, n)| format!("{d} {n}"))
        .collect();
    println!(
        "all: {} journeys ({}), {:.3} km, {} frames, {:.1} s",
        stats.journeys,
        devices.join(", "),
        stats.length_total_m / 1000.0,
        stats.frames,
        stats.duration_total_s
    );
    println!("({})", stats.rule);
    if let Some(published) = published {
        println!("\npublished: {}", published.source);
        println!(
            "{:<8} {:>6}  {:>22}  {:>22}   store: {:>22}  {:>22}",
            "corridor",
            "passes",
            "length m: avg min max",
            "frames: avg min max",
            "length m: mean min max",
            "frames: mean min max"
        );
        for p in published.corridors {
            let mine = stats.corridors.iter().find(|c| c.corridor == p.corridor);
            let [l, lmin, lmax] = p.length_m;
            let [f, fmin, fmax] = p.frames;
            println!(
                "{:<8} {:>6}  {:>8.1} {:>6.1} {:>6.1}  {:>8.0} {:>6.0} {:>6.0}   store: {}  {}",
                p.corridor,
                published.passes_per_corridor,
                l,
                lmin,
                lmax,
                f,
                fmin,
                fmax,
                spread(mine.and_then(|c| c.length_m), 1),
                spread(mine.and_then(|c| c.frames), 0)
            );
        }
        println!(
            "published in all: {} journeys ({}), {:.3} km, {} frames; not available in SPEC: {}",
            published.journeys,
            published
                .journeys_per_device
                .iter()
                .map(|(d, n)| format!("{d} {n}"))
                .collect::<Vec<_>>()
                .join(", "),
            published.length_total_km,
            published.frames,
            published.not_available.join(", ")
        );
        println!("note: {}", published.note);
    }
    Ok(ExitCode::SUCCESS)
}
