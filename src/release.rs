//! The review, release, export and verify commands: argument shapes, printing, exit codes.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use curator_evaluate::run::Method;
use curator_export::Dataset;
use curator_export::benchmarks;
use curator_export::manifest::Manifest;
use curator_export::prepare::{PreparedExport, find_release, prepare_export};
use curator_export::release::{ReleaseError, ReleaseRequest};
use curator_export::write::{ExportOptions, ExportSummary};
use curator_schema::{Access, ReleaseRow, ReviewState, Store};

#[derive(Debug, Subcommand)]
pub enum ReviewCommand {
    /// Contributions with their state, volunteer, consent and what they hold.
    List {
        /// Only those in this state: pending, accepted or rejected.
        #[arg(long)]
        state: Option<String>,
        /// One JSON object per line.
        #[arg(long)]
        json: bool,
    },
    /// Accept contributions: they may enter the next release (if their consent is recorded).
    Accept {
        #[arg(required = true)]
        ids: Vec<i64>,
        #[arg(long)]
        reason: Option<String>,
        /// Who decides (default: $USER).
        #[arg(long)]
        by: Option<String>,
    },
    /// Reject contributions, saying why: they enter no release.
    Reject {
        #[arg(required = true)]
        ids: Vec<i64>,
        #[arg(long, required = true)]
        reason: String,
        /// Who decides (default: $USER).
        #[arg(long)]
        by: Option<String>,
    },
}

#[derive(Debug, Subcommand)]
pub enum ReleaseCommand {
    /// Freeze the accepted, consented records of a dataset into a new, immutable release.
    Create(CreateArgs),
    /// Every release.
    List {
        /// One JSON object per line.
        #[arg(long)]
        json: bool,
    },
    /// One release: what it holds, its validation summary and contributions.
    Show {
        /// The release's name, like rsm-1.0.0.
        release: String,
        /// One JSON object: the release's facts and counts.
        #[arg(long)]
        json: bool,
    },
    /// What changed between two releases of a dataset: records, moved ground truth, counts,
    /// and which benchmarks' results are no longer comparable.
    Diff {
        from: String,
        to: String,
        /// One JSON object: records, ground_truth, counts, benchmarks, notes.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
pub struct CreateArgs {
    /// rsm or short.
    #[arg(long)]
    dataset: String,
    /// X.Y.Z.
    #[arg(long)]
    version: String,
    /// Release notes.
    #[arg(long)]
    notes: String,
    /// The licence the release is published under (text or SPDX id).
    #[arg(long)]
    license: Option<String>,
    /// How to cite the dataset.
    #[arg(long)]
    citation: Option<String>,
    /// Error codes allowed to remain (each names a finding code).
    #[arg(long = "allow-findings", num_args = 1..)]
    allow_findings: Vec<String>,
    /// Who creates the release (default: $USER).
    #[arg(long)]
    by: Option<String>,
    /// SHORT: the settings of the checks, as `validate short` takes them.
    #[command(flatten)]
    checks: crate::validate::CheckOptions,
    /// Print the created release as one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The release, like short-1.0.0 (see `curator release list`).
    release: String,
    /// The benchmark (see `curator benchmarks`).
    #[arg(long)]
    benchmark: String,
    /// The folder to create (it must not exist).
    #[arg(long)]
    out: PathBuf,
    /// Seed of seeded splits (short-by-volunteer).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Hard-link files that need no change instead of copying them. The export then shares
    /// those bytes with the store: never edit such an export in place.
    #[arg(long)]
    link: bool,
    /// Compute the reference baselines (random and appearance) on the export and put their
    /// scores in baselines.json beside the published ones; scores the store already has for
    /// this release and benchmark are reused (and are included even without this flag).
    #[arg(long)]
    with_baselines: bool,
    /// Print the export's summary as one JSON object.
    #[arg(long)]
    json: bool,
}

fn decided_by(by: Option<String>) -> String {
    by.or_else(|| std::env::var("USER").ok().filter(|u| !u.is_empty()))
        .unwrap_or_else(|| "maintainer".into())
}

pub async fn review(store_path: &Path, command: ReviewCommand) -> Result<ExitCode> {
    match command {
        ReviewCommand::List { state, json } => {
            let state = match state.as_deref() {
                None => None,
                Some(text) => Some(ReviewState::parse(text).with_context(|| {
                    format!("--state {text:?}: expected pending, accepted or rejected")
                })?),
            };
            let store = crate::open(store_path, Access::Read).await?;
            let contributions = store.contributions(state).await?;
            store.close().await;
            if json {
                for c in &contributions {
                    println!("{}", serde_json::to_string(c)?);
                }
            } else {
                println!(
                    "{:>4}  {:<11}  {:<8}  {:<12}  {:<24}  summary",
                    "id", "kind", "state", "volunteer", "consent"
                );
                for c in &contributions {
                    let consent = match (&c.consent, c.consent_required) {
                        (Some(form), _) => form.clone(),
                        (None, true) => "NONE RECORDED".into(),
                        (None, false) => "not needed".into(),
                    };
                    println!(
                        "{:>4}  {:<11}  {:<8}  {:<12}  {:<24}  {}",
                        c.contribution_id,
                        c.kind.as_str(),
                        c.state.as_str(),
                        c.volunteer.as_deref().unwrap_or("-"),
                        consent,
                        c.summary
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        ReviewCommand::Accept { ids, reason, by } => {
            decide(store_path, &ids, ReviewState::Accepted, reason, by).await
        }
        ReviewCommand::Reject { ids, reason, by } => {
            if reason.trim().is_empty() {
                bail!("--reason: say why the contribution is rejected");
            }
            decide(store_path, &ids, ReviewState::Rejected, Some(reason), by).await
        }
    }
}

async fn decide(
    store_path: &Path,
    ids: &[i64],
    state: ReviewState,
    reason: Option<String>,
    by: Option<String>,
) -> Result<ExitCode> {
    let store = crate::open(store_path, Access::Write).await?;
    let by = decided_by(by);
    // Every id must exist before any is decided, so a typo changes nothing.
    let mut missing = Vec::new();
    for &id in ids {
        if store.contribution(id).await?.is_none() {
            missing.push(id.to_string());
        }
    }
    if !missing.is_empty() {
        store.close().await;
        bail!(
            "no contribution {}: `curator review list` shows the contributions; nothing was decided",
            missing.join(", ")
        );
    }
    let mut decided = Vec::with_capacity(ids.len());
    for &id in ids {
        match store.decide(id, state, reason.as_deref(), &by).await {
            Ok(c) => decided.push(c),
            Err(e) => {
                store.close().await;
                return Err(e.into());
            }
        }
    }
    store.close().await;
    for c in &decided {
        println!(
            "contribution {} ({}) {} by {by}",
            c.contribution_id,
            c.summary,
            c.state.as_str()
        );
        if state == ReviewState::Accepted && !c.consented() {
            eprintln!(
                "warning: contribution {} has no recorded consent, so no release will include \
                 it until the volunteer's consent is recorded",
                c.contribution_id
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub async fn release(store_path: &Path, command: ReleaseCommand, jobs: usize) -> Result<ExitCode> {
    match command {
        ReleaseCommand::Create(args) => create(store_path, args, jobs).await,
        ReleaseCommand::List { json } => {
            let store = crate::open(store_path, Access::Read).await?;
            let releases = store.releases().await?;
            store.close().await;
            if json {
                for r in &releases {
                    println!("{}", serde_json::to_string(r)?);
                }
            } else if releases.is_empty() {
                println!(
                    "no releases yet: `curator release create --dataset rsm|short --version X.Y.Z --notes …`"
                );
            } else {
                for r in &releases {
                    println!(
                        "{:<16} {:>8} records  parent {:<16} manifest {}  {}",
                        r.name,
                        r.records,
                        r.parent.as_deref().unwrap_or("-"),
                        &r.manifest_sha256.to_hex()[..16],
                        r.notes.lines().next().unwrap_or("")
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        ReleaseCommand::Show { release, json } => {
            let store = crate::open(store_path, Access::Read).await?;
            let loaded = load(&store, &release).await;
            store.close().await;
            let (row, manifest) = loaded?;
            if json {
                println!("{}", serde_json::to_string(&show_json(&row, &manifest))?);
            } else {
                print_show(&row, &manifest);
            }
            Ok(ExitCode::SUCCESS)
        }
        ReleaseCommand::Diff { from, to, json } => {
            let store = crate::open(store_path, Access::Read).await?;
            let a = load(&store, &from).await;
            let b = load(&store, &to).await;
            store.close().await;
            let ((_, a), (_, b)) = (a?, b?);
            let diff = curator_export::diff::diff(&a, &b).map_err(anyhow::Error::msg)?;
            if json {
                println!("{}", serde_json::to_string(&diff)?);
            } else {
                print!("{}", curator_export::diff::render_text(&diff));
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

async fn create(store_path: &Path, args: CreateArgs, jobs: usize) -> Result<ExitCode> {
    let dataset = Dataset::parse(&args.dataset)
        .with_context(|| format!("--dataset {:?}: expected rsm or short", args.dataset))?;

    let request = ReleaseRequest {
        dataset,
        version: args.version,
        notes: args.notes,
        license: args.license,
        citation: args.citation,
        created_by: decided_by(args.by),
        allow_findings: args.allow_findings,
        short_config: crate::validate::config(&args.checks)?,
        jobs,
    };
    let store = crate::open(store_path, Access::Write).await?;
    let result = curator_export::release::create_release(&store, &request).await;
    store.close().await;
    match result {
        Ok(created) => {
            let m = &created.manifest;
            if args.json {
                println!("{}", serde_json::to_string(&show_json(&created.row, m))?);
            } else {
                println!(
                    "created {} ({} records from {} contributions; parent {}); manifest {}",
                    created.row.name,
                    created.row.records,
                    m.contributions.len(),
                    m.parent.as_ref().map_or("none", |p| p.name.as_str()),
                    created.row.manifest_sha256
                );
                for left in &m.left_out {
                    println!(
                        "  left out contribution {} ({} of {}): {}",
                        left.id, left.kind, left.subject, left.reason
                    );
                }
                for count in &m.validation.counts {
                    let allowed = if count.severity == "error" {
                        " (allowed)"
                    } else {
                        ""
                    };
                    println!(
                        "  {:>5}  {:<7}  {}{allowed}",
                        count.count, count.severity, count.code
                    );
                }
            }
            for code in &created.unused_allowances {
                eprintln!(
                    "warning: --allow-findings {code}: no finding of this release has that code"
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(ReleaseError::Blocked {
            name,
            total,
            summary,
            findings,
        }) => {
            eprintln!("error: {name} refused: {total} blocking finding(s): {summary}");
            for f in findings.iter().take(20) {
                eprintln!("  {} {}: {}", f.code, f.subject, f.message);
            }
            if findings.len() > 20 {
                eprintln!("  … and {} more", findings.len() - 20);
            }
            eprintln!(
                "fix them, reject the contributions (`curator review reject ID --reason …`), or \
                 allow the codes with --allow-findings CODE…; `curator validate --explain CODE` \
                 explains a code"
            );
            Ok(ExitCode::from(crate::EXIT_REJECTED))
        }
        Err(ReleaseError::Unpublishable { all, .. }) => {
            eprintln!(
                "error: {} file(s) cannot be published, as their private metadata cannot be \
                 removed:",
                all.len()
            );
            for failure in &all {
                eprintln!("  {failure}");
            }
            eprintln!(
                "reject their contributions (`curator review reject ID --reason …`) or replace the files"
            );
            Ok(ExitCode::from(crate::EXIT_REJECTED))
        }
        Err(other) => Err(other.into()),
    }
}

/// Finds a release by name and reads its manifest.
async fn load(store: &Store, name: &str) -> Result<(ReleaseRow, Manifest)> {
    Ok(find_release(store, name).await?)
}

fn show_json(row: &ReleaseRow, m: &Manifest) -> serde_json::Value {
    serde_json::json!({
        "name": row.name,
        "dataset": row.dataset,
        "version": row.version,
        "parent": row.parent,
        "manifest_sha256": row.manifest_sha256,
        "records": row.records,
        "created": m.created,
        "created_by": m.created_by,
        "tool_version": m.tool_version,
        "notes": m.notes,
        "license": m.license,
        "contributions": m.contributions,
        "left_out": m.left_out,
        "validation": {
            "allowed": m.validation.allowed,
            "counts": m.validation.counts,
        },
        "journeys": m.rsm.as_ref().map(|r| r.journeys.len()),
        "views": m.short.as_ref().map(|s| s.views.len()),
        "queries": m.short.as_ref().map(|s| s.queries.len()),
        "privacy_files": m.privacy.len(),
    })
}

fn print_show(row: &ReleaseRow, m: &Manifest) {
    println!(
        "{} ({} records), created {} by {}",
        row.name, row.records, m.created, m.created_by
    );
    println!("  manifest {}", row.manifest_sha256);
    println!("  parent   {}", row.parent.as_deref().unwrap_or("none"));
    println!("  curator  {}", m.tool_version);
    if let Some(license) = &m.license {
        println!("  licence  {license}");
    }
    println!("  notes    {}", m.notes);
    if let Some(rsm) = &m.rsm {
        println!("  {} journeys:", rsm.journeys.len());
        for j in &rsm.journeys {
            let placed = j.frames.iter().filter(|f| f.position_m.is_some()).count();
            println!(
                "    {} {} {} frames ({placed} with a position), offset {:.3} s ({})",
                j.record_id,
                j.device,
                j.frames.len(),
                j.offset_s,
                j.offset_source
            );
        }
    }
    if let Some(short) = &m.short {
        let mut groups = std::collections::BTreeMap::<&str, usize>::new();
        for q in &short.queries {
            *groups.entry(q.group.as_str()).or_default() +=
                if q.is_video() { q.frames.len() } else { 1 };
        }
        println!(
            "  {} products, {} model views; queries: {}",
            short.products.len(),
            short.views.len(),
            groups
                .iter()
                .map(|(g, n)| format!("{g} {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!(
            "  files with private metadata that exports strip: {}",
            m.privacy.len()
        );
    }
    println!("  contributions:");
    for c in &m.contributions {
        println!(
            "    {} {} {} (consent {}, accepted by {})",
            c.id,
            c.kind,
            c.subject,
            c.consent.as_deref().unwrap_or("not needed"),
            c.decided_by
        );
    }
    for left in &m.left_out {
        println!(
            "    left out {} {} {}: {}",
            left.id, left.kind, left.subject, left.reason
        );
    }
    if !m.validation.counts.is_empty() {
        println!(
            "  validation (allowed: {}):",
            if m.validation.allowed.is_empty() {
                "none".into()
            } else {
                m.validation.allowed.join(", ")
            }
        );
        for c in &m.validation.counts {
            println!("    {:>5}  {:<7}  {}", c.count, c.severity, c.code);
        }
    }
}

/// `curator benchmarks`.
pub fn list_benchmarks() -> ExitCode {
    for b in benchmarks::benchmarks() {
        println!("{} ({})\n  {}", b.name, b.dataset.as_str(), b.protocol);
    }
    ExitCode::SUCCESS
}

pub async fn export(store_path: &Path, args: ExportArgs, jobs: usize) -> Result<ExitCode> {
    // Computing baselines stores their scores, so it needs the writer's lock.
    let access = if args.with_baselines {
        Access::Write
    } else {
        Access::Read
    };
    let store = crate::open(store_path, access).await?;
    let request = ExportRequest {
        release: &args.release,
        benchmark: &args.benchmark,
        out: &args.out,
        seed: args.seed,
        link: args.link,
        with_baselines: args.with_baselines,
        jobs,
    };
    let summary = export_with(&store, &request).await;
    store.close().await;
    let summary = summary?;
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print_export(&summary);
    }
    Ok(ExitCode::SUCCESS)
}

pub fn print_export(summary: &ExportSummary) {
    println!(
        "exported {} of {} to {}: {} folds ({}), {} files ({:.1} MB, {} with private metadata removed{})",
        summary.benchmark,
        summary.release,
        summary.out.display(),
        summary.folds,
        summary
            .rows
            .iter()
            .map(|(role, n)| format!("{n} {role} rows"))
            .collect::<Vec<_>>()
            .join(", "),
        summary.files,
        summary.bytes as f64 / 1e6,
        summary.stripped,
        if summary.linked > 0 {
            format!(", {} hard-linked", summary.linked)
        } else {
            String::new()
        }
    );
    println!("check it with `curator verify {}`", summary.out.display());
}

/// What to export, and how.
#[derive(Debug, Clone)]
pub struct ExportRequest<'a> {
    pub release: &'a str,
    pub benchmark: &'a str,
    pub out: &'a Path,
    pub seed: u64,
    pub link: bool,
    /// Compute the reference baselines that the store has no scores of for this release and
    /// benchmark (stored ones are always included).
    pub with_baselines: bool,
    pub jobs: usize,
}

/// Makes one export (also used by the demo and by `curator baseline`). Computed baselines
/// are stored, so the next export of the same release and benchmark reuses them.
pub async fn export_with(store: &Store, request: &ExportRequest<'_>) -> Result<ExportSummary> {
    let PreparedExport {
        row,
        manifest,
        benchmark: info,
        folds,
        split_seed,
        stored: entries,
    } = prepare_export(store, request.release, request.benchmark, request.seed).await?;
    let benchmark = request.benchmark;
    let missing: Vec<Method> = if request.with_baselines {
        [Method::Random, Method::Appearance]
            .into_iter()
            .filter(|m| !entries.iter().any(|(method, _)| method == m.as_str()))
            .collect()
    } else {
        Vec::new()
    };
    let blobs = store.blobs().clone();
    let options = ExportOptions {
        out: request.out.to_path_buf(),
        jobs: request.jobs,
        link: request.link,
        seed: request.seed,
    };
    let sha = row.manifest_sha256;
    let jobs = request.jobs;
    let release_date = manifest.created.clone();
    let fresh = std::sync::Mutex::new(Vec::<(String, serde_json::Value)>::new());
    let known = entries.clone();
    let summary = tokio::task::block_in_place(|| {
        let computed = |root: &Path| -> Result<
            Vec<serde_json::Value>,
            curator_export::write::BaselineFailure,
        > {
            let mut all = known.clone();
            if !missing.is_empty() {
                let set =
                    curator_evaluate::export_dir::load_export(root).map_err(|e| e.to_string())?;
                for &method in &missing {
                    tracing::info!(method = method.as_str(), "computing a baseline");
                    let entry = crate::evaluate::baseline_entry(&set, method, &release_date, jobs)
                        .map_err(|e| e.to_string())?;
                    fresh
                        .lock()
                        .expect("no panic while holding it")
                        .push((method.as_str().to_string(), entry.clone()));
                    all.push((method.as_str().to_string(), entry));
                }
            }
            all.sort_by(|a, b| a.0.cmp(&b.0));
            Ok(all.into_iter().map(|(_, e)| e).collect())
        };
        curator_export::write::write_export(
            &blobs, &manifest, sha, &info, &folds, &options, &computed,
        )
    })?;
    for (method, entry) in fresh.into_inner().expect("no panic while holding it") {
        store
            .save_baseline(&curator_schema::BaselineResult {
                release_id: row.release_id,
                benchmark: benchmark.to_string(),
                split_seed,
                method,
                tool_version: env!("CARGO_PKG_VERSION").to_string(),
                entry: serde_json::to_string(&entry)?,
            })
            .await?;
    }
    Ok(summary)
}

/// `curator verify DIR`.
pub fn verify(dir: &Path, json: bool) -> Result<ExitCode> {
    let report = curator_export::verify::verify(dir)?;
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        for c in &report.changed {
            println!(
                "changed  {}: expected SHA-256 {}, found {}",
                c.path, c.expected, c.found
            );
        }
        for m in &report.missing {
            println!("missing  {m}");
        }
        for u in &report.unlisted {
            println!("unlisted {u}: in the folder but not in SHA256SUMS");
        }
        println!(
            "{}: {} of {} files intact, {} changed, {} missing, {} unlisted",
            dir.display(),
            report.ok,
            report.checked,
            report.changed.len(),
            report.missing.len(),
            report.unlisted.len()
        );
    }
    Ok(crate::exit_for(report.is_clean()))
}
