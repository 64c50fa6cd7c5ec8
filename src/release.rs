//! The review, release, export and verify commands: resolving their settings, calling
//! `curator_ops`, printing, and exit codes.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_export::benchmarks;
use curator_export::manifest::Manifest;
use curator_export::write::ExportSummary;
use curator_ops::export::{ExportRequest, export as export_release};
use curator_ops::release::{
    DecisionError, DecisionRequest, ReleaseError, ReleaseRequest, facts, find_release,
    query_images_by_group,
};
use curator_schema::{Access, Dataset, ReleaseRow, ReviewState, StillRendition};

use crate::flags::release::{CreateArgs, ExportArgs, ReleaseCommand, ReviewCommand};
use crate::output::{EXIT_REJECTED, exit_for, open};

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
            let store = open(store_path, Access::Read).await?;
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
                        _ if c.withdrawn => "WITHDRAWN".into(),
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
        ReviewCommand::Accept {
            ids,
            reason,
            leave_out,
            by,
        } => {
            if !leave_out.is_empty() && ids.len() != 1 {
                anyhow::bail!(
                    "--leave-out names files of one contribution: give one contribution id"
                );
            }
            let decision = Decision {
                state: ReviewState::Accepted,
                reason,
                leave_out,
            };
            decide(store_path, &ids, decision, by).await
        }
        ReviewCommand::Reject { ids, reason, by } => {
            let decision = Decision {
                state: ReviewState::Rejected,
                reason: Some(reason),
                leave_out: Vec::new(),
            };
            decide(store_path, &ids, decision, by).await
        }
    }
}

fn plural_files(n: usize) -> String {
    format!("{n} file{}", if n == 1 { "" } else { "s" })
}

/// What `review accept` or `review reject` asks.
struct Decision {
    state: ReviewState,
    reason: Option<String>,
    leave_out: Vec<String>,
}

async fn decide(
    store_path: &Path,
    ids: &[i64],
    decision: Decision,
    by: Option<String>,
) -> Result<ExitCode> {
    let Decision {
        state,
        reason,
        leave_out,
    } = decision;
    let store = open(store_path, Access::Write).await?;
    let by = decided_by(by);
    let request = DecisionRequest {
        ids,
        state,
        reason: reason.as_deref(),
        decided_by: &by,
        leave_out: &leave_out,
    };
    let decided = curator_ops::release::decide(&store, &request).await;
    let mut kept = Vec::new();
    if let Ok(decided) = &decided {
        for c in decided {
            kept.push(store.releases_holding(c.contribution_id).await?);
        }
    }
    store.close().await;
    let decided = match decided {
        Ok(decided) => decided,
        Err(DecisionError::NoReason) => {
            anyhow::bail!("--reason: say why the contribution is rejected")
        }
        Err(DecisionError::Unknown(ids)) => anyhow::bail!(
            "no contribution {}: `curator review list` shows the contributions; nothing was decided",
            ids.iter()
                .map(i64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Err(error) => return Err(error.into()),
    };
    for (c, releases) in decided.iter().zip(&kept) {
        println!(
            "contribution {} ({}) {} by {by}",
            c.contribution_id,
            c.summary,
            c.state.as_str()
        );
        if !leave_out.is_empty() {
            println!(
                "  without {}: {}",
                plural_files(leave_out.len()),
                leave_out.join(", ")
            );
        }
        if !releases.is_empty() {
            println!(
                "  {} keep{} it as it was (a release never changes); the next release follows \
                 this decision",
                releases.join(", "),
                if releases.len() == 1 { "s" } else { "" }
            );
        }
        if state == ReviewState::Accepted && c.withdrawn {
            eprintln!(
                "warning: the volunteer of contribution {} withdrew their consent, so no release \
                 will include it",
                c.contribution_id
            );
        } else if state == ReviewState::Accepted && !c.consented() {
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
            let store = open(store_path, Access::Read).await?;
            let releases = store.releases().await?;
            store.close().await;
            if json {
                for r in &releases {
                    println!("{}", serde_json::to_string(r)?);
                }
            } else if releases.is_empty() {
                let datasets: Vec<&str> = Dataset::ALL.iter().map(|d| d.as_str()).collect();
                println!(
                    "no releases yet: `curator release create --dataset {} --version X.Y.Z --notes …`",
                    datasets.join("|")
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
            let store = open(store_path, Access::Read).await?;
            let loaded = load(&store, &release).await;
            let withdrawn = match &loaded {
                Ok((_, manifest)) => {
                    curator_ops::consent::withdrawn_records(&store, manifest).await
                }
                Err(_) => Ok(Vec::new()),
            };
            store.close().await;
            let (row, manifest) = loaded?;
            let withdrawn = withdrawn?;
            if json {
                let mut facts = facts(&row, &manifest);
                facts["withdrawn"] = serde_json::json!(withdrawn);
                println!("{}", serde_json::to_string(&facts)?);
            } else {
                print_show(&row, &manifest);
                if !withdrawn.is_empty() {
                    println!(
                        "  withdrawn since: {} record(s) whose volunteers withdrew their consent \
                         (exports leave them out):",
                        withdrawn.len()
                    );
                    for id in &withdrawn {
                        println!("    {id}");
                    }
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        ReleaseCommand::Diff { from, to, json } => {
            let store = open(store_path, Access::Read).await?;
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
    let dataset = args.dataset;
    let store = open(store_path, Access::Write).await?;
    let short_config = match crate::validate::store_config(&store, &args.checks).await {
        Ok(config) => config,
        Err(e) => {
            store.close().await;
            return Err(e);
        }
    };
    let request = ReleaseRequest {
        dataset,
        version: args.version,
        notes: args.notes,
        license: args.license,
        citation: args.citation,
        created_by: decided_by(args.by),
        allow_findings: args.allow_findings,
        short_config,
        jobs,
    };
    let result = curator_ops::release::create(&store, &request).await;
    store.close().await;
    match result {
        Ok(created) => {
            let m = &created.manifest;
            if args.json {
                println!("{}", serde_json::to_string(&facts(&created.row, m))?);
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
            Ok(ExitCode::from(EXIT_REJECTED))
        }
        Err(ReleaseError::Unpublishable { all, .. }) => {
            eprintln!(
                "error: {} file(s) cannot be published (unreadable, damaged, or with private \
                 metadata that cannot be removed):",
                all.len()
            );
            for failure in &all {
                eprintln!("  {failure}");
            }
            eprintln!(
                "repair the store (`curator check --blobs --repair --from DIR`), or reject their \
                 contributions (`curator review reject ID --reason …`) or replace the files"
            );
            Ok(ExitCode::from(EXIT_REJECTED))
        }
        Err(other) => Err(other.into()),
    }
}

/// Finds a release by name and reads its manifest.
async fn load(store: &curator_schema::Store, name: &str) -> Result<(ReleaseRow, Manifest)> {
    Ok(find_release(store, name).await?)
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
        let groups = query_images_by_group(m);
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
        println!("{} ({})\n  {}", b.name(), b.dataset.as_str(), b.protocol);
    }
    ExitCode::SUCCESS
}

pub async fn export(store_path: &Path, args: ExportArgs, jobs: usize) -> Result<ExitCode> {
    let request = ExportRequest {
        release: &args.release,
        benchmark: args.benchmark,
        out: &args.out,
        seed: args.seed,
        link: args.link,
        with_baselines: args.with_baselines,
        include_withdrawn: args.include_withdrawn,
        jobs,
        rendition: args.rendition,
        views: args.views,
        stills: args.stills,
        ts3_elevation_cm: args.ts3_elevation,
    };
    let store = open(store_path, request.access()).await?;
    let exported = export_release(&store, &request).await;
    store.close().await;
    let outcome = exported?;
    let summary = &outcome.summary;
    if args.json {
        let mut value = serde_json::to_value(summary)?;
        value["withdrawn"] = serde_json::json!({
            "records": outcome.withdrawn,
            "included": outcome.withdrawn_included,
        });
        println!("{}", serde_json::to_string(&value)?);
    } else {
        print_export(summary);
        if !outcome.withdrawn.is_empty() {
            let what = if outcome.withdrawn_included {
                "included (--include-withdrawn)"
            } else {
                "left out"
            };
            println!(
                "{} record(s) whose volunteers withdrew their consent are {what}: {}",
                outcome.withdrawn.len(),
                outcome.withdrawn.join(" ")
            );
        }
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
    if summary.stills == Some(StillRendition::Jpeg) {
        println!("query stills that are not JPEG exported as JPEG renditions (--stills jpeg)");
    }
    let decoded = summary.videos_decoded + summary.videos_cached;
    if decoded > 0 {
        println!(
            "pictures at {}: {} journey videos decoded, {} from the store's renditions",
            summary.rendition, summary.videos_decoded, summary.videos_cached
        );
    }
    println!("check it with `curator verify {}`", summary.out.display());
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
    Ok(exit_for(report.is_clean()))
}
