//! `curator demo`: builds a store from the small sample shipped in the repository, so that a
//! newcomer sees every step of SHORT ingest (and its error reports) and of RSM journey ingest
//! and alignment, without any setup.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use curator_export::Dataset;
use curator_ingest::TreeKind;
use curator_ops::export::{ExportOutcome, ExportRequest, export};
use curator_ops::release::{PendingDecision, ReleaseRequest, accept_consented};
use curator_schema::{BenchmarkId, FirstRelease, QueryGroup, Store};
use curator_validate::short::ShortConfig;

use crate::flags::journey::AlignArgs;
use crate::flags::validate::CheckOptions;

/// The SHORT benchmark the demo exports: the published protocol's first group.
const SHORT_BENCHMARK: BenchmarkId = BenchmarkId::ShortGroup {
    products: FirstRelease::Short30,
    group: QueryGroup::StSg,
};

/// The sample folder of the checkout this binary was built from.
fn default_sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sample")
}

pub async fn run(store_path: &Path, sample: Option<&Path>, jobs: usize) -> Result<ExitCode> {
    let root = sample.map_or_else(default_sample, Path::to_path_buf);
    // The sample holds one folder per dataset, named as the dataset is.
    let sample = root.join(Dataset::Short.as_str());
    let rsm = root.join(Dataset::Rsm.as_str());
    if !sample.join("products.csv").is_file() || !rsm.join("corridors.csv").is_file() {
        bail!(
            "no sample at {}: expected {}/ (products.csv, models/, queries/) and {}/ (corridors.csv, journey folders) there (pass --sample DIR)",
            root.display(),
            Dataset::Short,
            Dataset::Rsm
        );
    }
    println!("curator demo: SHORT sample from {}", sample.display());
    let (store, created) = Store::init(store_path)
        .await
        .with_context(|| format!("creating the store at {}", store_path.display()))?;
    // The sample's views are a tenth of the 986×653 rendition. The store keeps that among its
    // settings, so that `validate short`, `release create` and `serve` on it agree with the
    // demo without flags (settings a user changed on a reopened store stay).
    let in_force = curator_ops::settings::in_force(&store).await?;
    let kept = if in_force.changed_unix_ns.is_none() {
        let sample = crate::validate::config(&CheckOptions::sample(), ShortConfig::default())?;
        curator_ops::settings::keep(&store, &sample).await?;
        "sample view size 99x65 kept in its settings"
    } else {
        "its settings kept as they were"
    };
    println!(
        "1. {} the store at {} (curator.db and blobs/sha256/; {kept})",
        if created { "created" } else { "reopened" },
        store_path.display()
    );

    let reports = store_path.join("reports");
    std::fs::create_dir_all(&reports).with_context(|| format!("creating {}", reports.display()))?;
    short_sample(&store, &sample, &reports, jobs).await?;
    let journeys = rsm_sample(&store, &rsm, &reports).await?;

    let step = 6 + journeys;
    release_and_export(&store, store_path, step, jobs).await?;
    println!(
        "next: `curator --store {0} review list`, `curator --store {0} release show {1}-1.0.0`, `curator benchmarks`, `curator --store {0} journey show 1`",
        store_path.display(),
        Dataset::Short
    );
    store.close().await;
    Ok(ExitCode::SUCCESS)
}

/// Steps 2 to 5: the SHORT catalogue, model views and queries, what the store holds, and the
/// checks with their coverage picture.
async fn short_sample(store: &Store, sample: &Path, reports: &Path, jobs: usize) -> Result<()> {
    let catalogue = sample.join("products.csv");
    let products = curator_ingest::ingest_products(store, &catalogue)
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
        let summary = crate::ingest::ingest_tree(store, kind, &dir, jobs).await?;
        println!(
            "{step}. {folder}: {} added, {} already stored, {} rejected",
            summary.added,
            summary.duplicates,
            summary.rejected.len()
        );
        for rejection in &summary.rejected {
            let path = Path::new(&rejection.path);
            let shown = path.strip_prefix(sample).unwrap_or(path);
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

    let counts = curator_ops::records::stored_counts(store).await?;
    println!("5. the store now holds:");
    for (role, count) in &counts.by_role {
        println!("   {count:>4}  {role}");
    }
    if !counts.phones.is_empty() {
        println!(
            "   query phones (from EXIF, or declared by the volunteer): {}",
            counts.phones.keys().cloned().collect::<Vec<_>>().join(", ")
        );
    }

    // Validation of the SHORT sample, with the settings the store keeps (step 1).
    let args = crate::validate::ShortArgs {
        json: false,
        picture: None,
        checks: CheckOptions::default(),
        jobs,
    };
    let report = crate::validate::run_short(store, &args).await?;
    let picture = reports.join("coverage.svg");
    crate::validate::write_picture(&picture, &report)?;
    println!(
        "   validation: {} products, {} covered (all 36 views sound), {} findings:",
        report.products,
        report.covered,
        report.findings.len()
    );
    let mut codes: BTreeMap<&str, usize> = BTreeMap::new();
    for finding in &report.findings {
        *codes.entry(finding.code).or_default() += 1;
    }
    for (code, count) in &codes {
        println!("   {count:>4}  {code}");
    }
    println!("   coverage picture: {}", picture.display());
    Ok(())
}

/// The RSM sample: its corridors, and each journey ingested and aligned with an estimated
/// clock offset, one step per journey from step 6. Gives the number of journeys.
async fn rsm_sample(store: &Store, rsm: &Path, reports: &Path) -> Result<usize> {
    println!("curator demo: RSM sample from {}", rsm.display());
    curator_ops::journey::ingest_corridors(store, &rsm.join("corridors.csv")).await?;
    let mut journeys: Vec<PathBuf> = std::fs::read_dir(rsm)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("journey.toml").is_file())
        .collect();
    journeys.sort();
    for (step, dir) in (6..).zip(&journeys) {
        let name = dir
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let outcome = curator_ingest::journey::ingest_journey(store, dir)
            .await
            .with_context(|| format!("ingesting the sample journey {}", dir.display()))?;
        println!(
            "{step}. journey {name}: {} as journey {} ({} frames at 208×117)",
            if outcome.added {
                "stored"
            } else {
                "already stored"
            },
            outcome.journey_id,
            outcome.frames
        );
        let csv = reports.join(format!("{name}-alignment.csv"));
        let plot = reports.join(format!("{name}-alignment.svg"));
        let args = AlignArgs {
            journey: outcome.journey_id.to_string(),
            offset: None,
            scale_to_length: false,
            corridors: None,
            search_window: 5.0,
            max_gap: 1.0,
            json: false,
            out: Some(csv.clone()),
            plot: Some(plot.clone()),
        };
        crate::journeys::align_stored(store, outcome.journey_id, &args, true).await?;
        if let Some(alignment) = store.alignment(outcome.journey_id).await? {
            let placed = alignment.frames.iter().filter(|(_, s)| s == "ok").count();
            println!(
                "   aligned: clock offset {:.3} s ({}, confidence {:.2}); {placed} of {} frames placed; {} findings",
                alignment.offset_s,
                alignment.offset_source,
                alignment.confidence,
                alignment.frames.len(),
                alignment.findings.len()
            );
        }
        println!("   alignment report: {}", csv.display());
        println!("   alignment plot:   {}", plot.display());
    }

    Ok(journeys.len())
}

/// Review, release and export: every pending contribution with recorded consent is accepted,
/// each dataset gets release 1.0.0, and one benchmark of each is exported.
async fn release_and_export(
    store: &Store,
    store_path: &Path,
    step: usize,
    jobs: usize,
) -> Result<()> {
    let pending = accept_consented(store, "demo: sample data", "demo").await?;
    println!("{step}. review: {} contributions pending", pending.len());
    for PendingDecision {
        contribution: c,
        accepted,
    } in &pending
    {
        if *accepted {
            println!("   accepted {} ({})", c.contribution_id, c.summary);
        } else {
            println!(
                "   left pending {} ({}): no consent recorded",
                c.contribution_id, c.summary
            );
        }
    }

    let existing = store.releases().await?;
    let exports = store_path.join("exports");
    for (n, dataset, benchmark) in [
        (step + 1, Dataset::Short, SHORT_BENCHMARK),
        (step + 2, Dataset::Rsm, BenchmarkId::RsmLoo),
    ] {
        let name = format!("{}-1.0.0", dataset.as_str());
        if existing.iter().any(|r| r.name == name) {
            println!("{n}. release {name}: already made");
        } else {
            let request = ReleaseRequest {
                dataset,
                version: "1.0.0".into(),
                notes: format!("{} sample release made by `curator demo`", dataset.title()),
                license: Some("see sample/SOURCES.md (per file)".into()),
                citation: None,
                created_by: "demo".into(),
                // The sample's prd002 lacks one view on purpose.
                allow_findings: match dataset {
                    Dataset::Short => vec!["view-missing".into()],
                    Dataset::Rsm => Vec::new(),
                },
                short_config: ShortConfig::of_store(store).await?,
                jobs,
            };
            let created = curator_ops::release::create(store, &request)
                .await
                .with_context(|| format!("creating the sample release {name}"))?;
            let allowed: Vec<String> = created
                .manifest
                .validation
                .counts
                .iter()
                .filter(|c| c.severity == "error")
                .map(|c| format!("{} × {}", c.count, c.code))
                .collect();
            println!(
                "{n}. release {name}: {} records from {} contributions, manifest {}{}",
                created.row.records,
                created.manifest.contributions.len(),
                &created.row.manifest_sha256.to_hex()[..16],
                if allowed.is_empty() {
                    String::new()
                } else {
                    format!(" (allowed: {})", allowed.join(", "))
                }
            );
        }
        let out = exports.join(format!("{name}-{benchmark}"));
        if out.exists() {
            println!("   export {benchmark}: already at {}", out.display());
            continue;
        }
        let request = ExportRequest {
            release: &name,
            benchmark,
            out: &out,
            seed: 0,
            link: false,
            with_baselines: true,
            include_withdrawn: false,
            jobs,
            rendition: None,
            views: None,
            stills: None,
            ts3_elevation_cm: None,
        };
        let exported = export(store, &request)
            .await
            .with_context(|| format!("exporting {benchmark} of {name}"))?;
        print!("   ");
        crate::release::print_export(&exported.summary);
        print_baselines(&exported);
    }
    Ok(())
}

/// One line per baseline computed on an export, as its baselines.json lists them.
fn print_baselines(exported: &ExportOutcome) {
    let published = exported.published;
    for entry in &exported.computed {
        let line = curator_ops::releases::headline(&entry["scores"]["pooled"]);
        println!(
            "   baseline {}: {line} (computed by curator; {published} published figures beside it in baselines.json)",
            entry["method"].as_str().unwrap_or("?")
        );
    }
}
