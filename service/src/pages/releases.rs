//! Releases in the browser: the list, one release (what it holds, its validation summary, its
//! benchmarks with download links and baselines), the difference between two releases, and
//! for maintainers the create form, which refuses exactly as `curator release create` does and
//! lets the maintainer allow blocking codes by name.

use std::collections::BTreeMap;

use axum::body::Bytes;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Redirect};
use curator_export::manifest::{Manifest, ReleasedFinding};
use curator_ops::release::{PrepareError, ReleaseError, ReleaseRequest};
use curator_ops::releases::{self, CompareError, ReleaseView};
use curator_schema::{Dataset, ReleaseRow, Role, TokenInfo};
use maud::{Markup, html};
use serde::Deserialize;

use super::layout::{self, Nav, counted};
use super::{MaintainerViewer, MaybeViewer, PageError, PageResult, SameOrigin, format_time};
use crate::AppState;

/// Blocking findings a refused create form lists; the rest are counted.
const FINDINGS_LISTED: usize = 50;

/// The findings a release page lists; the rest are counted.
const RELEASE_FINDINGS_LISTED: usize = 200;

/// The create form's fields, as posted (or as shown again after a refusal).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
struct CreateForm {
    dataset: String,
    version: String,
    notes: String,
    license: String,
    citation: String,
    /// Error codes the maintainer allows, each ticked or typed.
    allow: Vec<String>,
}

impl CreateForm {
    /// Reads a posted form: `allow` may come once per ticked code and once as typed text
    /// (codes separated by commas or spaces).
    fn parse(body: &[u8]) -> Self {
        let mut form = Self::default();
        for (name, value) in form_urlencoded::parse(body) {
            let value = value.trim().to_owned();
            match name.as_ref() {
                "dataset" => form.dataset = value,
                "version" => form.version = value,
                "notes" => form.notes = value,
                "license" => form.license = value,
                "citation" => form.citation = value,
                "allow" | "allow_typed" => form.allow.extend(
                    value
                        .split([',', ' ', '\n', '\t'])
                        .map(str::trim)
                        .filter(|c| !c.is_empty())
                        .map(str::to_owned),
                ),
                _ => {}
            }
        }
        form.allow.sort();
        form.allow.dedup();
        form
    }
}

/// Why a create form was shown again.
enum Refusal {
    /// A field is wrong: said next to the form.
    Field(String),
    /// Blocking findings: listed, with a box per code to allow it.
    Blocked {
        summary: String,
        findings: Vec<ReleasedFinding>,
    },
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct ListQuery {
    dataset: String,
}

/// `GET /releases`: every release, newest first, and for maintainers the create form.
pub(super) async fn list(
    MaybeViewer(viewer): MaybeViewer,
    State(state): State<AppState>,
    Query(query): Query<ListQuery>,
) -> PageResult {
    let releases = releases::list(state.reader()).await?;
    let form = CreateForm {
        dataset: query.dataset,
        ..CreateForm::default()
    };
    Ok(layout::ok(list_page(
        viewer.as_ref(),
        &releases,
        &form,
        None,
    )))
}

fn list_page(
    viewer: Option<&TokenInfo>,
    releases: &[ReleaseRow],
    form: &CreateForm,
    refusal: Option<&Refusal>,
) -> Markup {
    let maintainer = viewer.is_some_and(|v| v.role == Role::Maintainer);
    let body = html! {
        @if releases.is_empty() {
            p { "No release has been cut yet." }
        } @else {
            ul.cards {
                @for r in releases {
                    li {
                        a href={ "/releases/" (r.name) } { strong { (r.name) } }
                        dl.facts {
                            dt { "Records" } dd { (r.records) }
                            dt { "Parent" } dd { (r.parent.as_deref().unwrap_or("none")) }
                            dt { "Created" } dd { (format_time(r.created_unix_ns)) " by " (r.created_by) }
                            @if !r.notes.is_empty() { dt { "Notes" } dd { (r.notes) } }
                        }
                    }
                }
            }
        }
        @if maintainer {
            (create_form(form, refusal))
        }
    };
    layout::page(viewer, Nav::Releases, "Releases", body)
}

fn create_form(form: &CreateForm, refusal: Option<&Refusal>) -> Markup {
    let datasets = [Dataset::Short, Dataset::Rsm];
    html! {
        h2 id="create" { "Create a release" }
        p.hint {
            "A release holds every accepted contribution of the dataset whose consent is "
            "recorded, validated with the store's settings. It can never be changed or deleted."
        }
        @match refusal {
            Some(Refusal::Field(message)) => {
                div.alert role="alert" id="create-problem" { p { (message) } }
            }
            Some(Refusal::Blocked { summary, findings }) => {
                div.alert role="alert" id="create-problem" {
                    p {
                        strong { "Refused: " (counted(findings.len(), "blocking finding", "blocking findings")) }
                        " (" (summary) "). Fix them, reject the contributions they are about, "
                        "or allow their codes below and create it again."
                    }
                    ul {
                        @for f in findings.iter().take(FINDINGS_LISTED) {
                            li { code { (f.code) } " " (f.subject) ": " (f.message) }
                        }
                    }
                    @if findings.len() > FINDINGS_LISTED {
                        p { "and " (findings.len() - FINDINGS_LISTED) " more." }
                    }
                }
            }
            None => {}
        }
        form.stacked method="post" action="/releases" aria-describedby=[refusal.map(|_| "create-problem")] {
            label for="dataset" { "Dataset" }
            select id="dataset" name="dataset" required {
                @for d in datasets {
                    option value=(d.as_str()) selected[form.dataset == d.as_str()] { (d.title()) }
                }
            }
            label for="version" { "Version" }
            p.hint id="version-hint" { "Three whole numbers, like 1.0.0; larger than the dataset's latest." }
            input type="text" id="version" name="version" required value=(form.version)
                aria-describedby="version-hint" inputmode="decimal" autocomplete="off";
            label for="notes" { "Notes" }
            textarea id="notes" name="notes" rows="3" { (form.notes) }
            label for="license" { "Licence (optional)" }
            input type="text" id="license" name="license" value=(form.license);
            label for="citation" { "Citation (optional)" }
            input type="text" id="citation" name="citation" value=(form.citation);
            @if let Some(Refusal::Blocked { findings, .. }) = refusal {
                fieldset {
                    legend { "Allow these blocking codes" }
                    @for (code, count) in codes(findings) {
                        div.check {
                            input type="checkbox" id={ "allow-" (code) } name="allow" value=(code)
                                checked[form.allow.iter().any(|a| a == code)];
                            label for={ "allow-" (code) } { code { (code) } " (" (count) ")" }
                        }
                    }
                }
            }
            label for="allow_typed" { "Allow other codes (optional)" }
            p.hint id="allow-hint" { "Finding codes separated by commas, as `--allow-findings` takes them." }
            input type="text" id="allow_typed" name="allow_typed" aria-describedby="allow-hint"
                autocomplete="off";
            p { button type="submit" { "Create the release" } }
        }
    }
}

/// The codes of `findings` with how many of each, in code order.
fn codes(findings: &[ReleasedFinding]) -> BTreeMap<&str, usize> {
    let mut codes = BTreeMap::new();
    for f in findings {
        *codes.entry(f.code.as_str()).or_default() += 1;
    }
    codes
}

/// `POST /releases` (maintainers): creates a release as `curator release create` does.
pub(super) async fn create(
    _origin: SameOrigin,
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    body: Bytes,
) -> PageResult {
    let form = CreateForm::parse(&body);
    let refusal = match form.dataset.parse::<Dataset>() {
        Err(_) => Refusal::Field("Choose the dataset to release.".into()),
        Ok(dataset) => {
            let request = ReleaseRequest {
                dataset,
                version: form.version.clone(),
                notes: form.notes.clone(),
                license: Some(form.license.clone()).filter(|l| !l.is_empty()),
                citation: Some(form.citation.clone()).filter(|c| !c.is_empty()),
                created_by: viewer.name.clone(),
                allow_findings: form.allow.clone(),
                short_config: state.curation().short_config().clone(),
                jobs: 2,
            };
            let created = {
                let _guard = state.curation().ingest_guard().await;
                curator_ops::release::create(state.store(), &request).await
            };
            match created {
                Ok(created) => {
                    tracing::info!(release = %created.row.name, by = %viewer.name, "release created");
                    let mut to = format!("/releases/{}?created=1", created.row.name);
                    if !created.unused_allowances.is_empty() {
                        to.push_str("&unused=");
                        to.push_str(&super::query_escape(&created.unused_allowances.join(", ")));
                    }
                    return Ok(Redirect::to(&to).into_response());
                }
                Err(ReleaseError::Blocked {
                    summary, findings, ..
                }) => Refusal::Blocked { summary, findings },
                Err(ReleaseError::Store(e)) => return Err(e.into()),
                Err(error) => Refusal::Field(error.to_string()),
            }
        }
    };
    let releases = releases::list(state.reader()).await?;
    Ok(layout::respond(
        StatusCode::UNPROCESSABLE_ENTITY,
        list_page(Some(&viewer), &releases, &form, Some(&refusal)),
    ))
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct ShowQuery {
    created: Option<String>,
    unused: Option<String>,
}

fn no_release(viewer: Option<&TokenInfo>, error: PrepareError) -> PageError {
    match error {
        PrepareError::NoRelease { .. } | PrepareError::NoReleases { .. } => {
            let mut e = PageError::new(StatusCode::NOT_FOUND, "Not found", error.to_string());
            if let Some(viewer) = viewer {
                e = e.with_viewer(viewer);
            }
            e
        }
        other => PageError::internal(other),
    }
}

/// `GET /releases/{name}`.
pub(super) async fn show(
    MaybeViewer(viewer): MaybeViewer,
    State(state): State<AppState>,
    Path(name): Path<String>,
    Query(query): Query<ShowQuery>,
) -> PageResult {
    let view = releases::show(state.reader(), &name)
        .await
        .map_err(|e| no_release(viewer.as_ref(), e))?;
    let maintainer = viewer.as_ref().is_some_and(|v| v.role == Role::Maintainer);
    let body = release_body(&view, maintainer, &query);
    Ok(layout::ok(layout::page(
        viewer.as_ref(),
        Nav::Releases,
        &format!("Release {}", view.row.name),
        body,
    )))
}

fn release_body(view: &ReleaseView, maintainer: bool, query: &ShowQuery) -> Markup {
    let ReleaseView {
        row,
        manifest: m,
        benchmarks,
        siblings,
        withdrawn,
    } = view;
    html! {
        @if query.created.is_some() {
            div.notice role="status" tabindex="-1" id="status" autofocus {
                p { "Created " (row.name) " with " (counted(usize::try_from(row.records).unwrap_or(usize::MAX), "record", "records")) "." }
                @if let Some(unused) = &query.unused {
                    p { "No finding of this release has the allowed codes " code { (unused) } ": were they typed right?" }
                }
            }
        }
        dl.facts {
            dt { "Dataset" } dd { (m.dataset.title()) }
            dt { "Version" } dd { (row.version) }
            dt { "Parent" } dd {
                @if let Some(parent) = &row.parent {
                    a href={ "/releases/" (parent) } { (parent) }
                    " (" a href={ "/releases/" (parent) "/diff/" (row.name) } { "what changed" } ")"
                } @else { "none" }
            }
            dt { "Records" } dd { (row.records) }
            dt { "Created" } dd { (m.created) " by " (m.created_by) }
            dt { "curator" } dd { (m.tool_version) }
            dt { "Manifest SHA-256" } dd { code.wrap { (row.manifest_sha256) } }
            @if let Some(license) = &m.license { dt { "Licence" } dd { (license) } }
            @if let Some(citation) = &m.citation { dt { "Citation" } dd { (citation) } }
            @if !m.notes.is_empty() { dt { "Notes" } dd { (m.notes) } }
        }
        @if !siblings.is_empty() {
            h2 { "Compare" }
            ul {
                @for other in siblings {
                    li {
                        a href={ "/releases/" (row.name) "/diff/" (other) } {
                            "What changed from " (row.name) " to " (other)
                        }
                    }
                }
            }
        }
        (benchmarks_section(row, benchmarks))
        (validation_section(m))
        (contributions_section(m, maintainer))
        (withdrawn_section(withdrawn))
    }
}

fn benchmarks_section(row: &ReleaseRow, benchmarks: &[releases::BenchmarkView]) -> Markup {
    html! {
        h2 { "Benchmarks" }
        p.hint {
            "Each download is a tar of the benchmark's export: its splits, ground truth, "
            "documentation, baselines and checksums (check it with " code { "curator verify" } "). "
            "The first download of a benchmark builds it, which can take a while."
        }
        ul.cards {
            @for b in benchmarks {
                @let name = b.benchmark.name();
                li {
                    strong { (name) }
                    p { (b.benchmark.protocol) }
                    p {
                        a href={ "/api/v1/releases/" (row.name) "/exports/" (name) } download {
                            "Download " (row.name) "-" (name) ".tar"
                        }
                    }
                    @if b.baselines.is_empty() {
                        p.hint { "No baseline computed yet (exporting computes them)." }
                    } @else {
                        ul {
                            @for baseline in &b.baselines {
                                li { (baseline.method) ": " (baseline.headline) " (curator " (baseline.tool_version) ")" }
                            }
                        }
                    }
                }
            }
        }
    }
}

fn validation_section(m: &Manifest) -> Markup {
    let v = &m.validation;
    html! {
        h2 { "Validation" }
        @if v.counts.is_empty() {
            p { "Validation found nothing in this release." }
        } @else {
            ul {
                @for count in &v.counts {
                    li {
                        code { (count.code) } ": " (count.count) " " span class=(count.severity) { (count.severity) }
                        @if v.allowed.iter().any(|a| a == &count.code) { " (allowed)" }
                    }
                }
            }
            details {
                summary { "Every finding (" (v.findings.len()) ")" }
                ul {
                    @for f in v.findings.iter().take(RELEASE_FINDINGS_LISTED) {
                        li { code { (f.code) } " " (f.subject) ": " (f.message) }
                    }
                }
                @if v.findings.len() > RELEASE_FINDINGS_LISTED {
                    p { "and " (v.findings.len() - RELEASE_FINDINGS_LISTED) " more (the manifest has them all)." }
                }
            }
        }
    }
}

/// The records of a release whose volunteers withdrew their consent since it was made, at most
/// this many listed.
const WITHDRAWN_LISTED: usize = 50;

fn withdrawn_section(withdrawn: &[String]) -> Markup {
    html! {
        @if !withdrawn.is_empty() {
            h2 { "Withdrawn since" }
            p {
                (counted(withdrawn.len(), "record's volunteer", "records' volunteers"))
                " withdrew their consent after this release was made: its downloads and "
                "exports leave them out (the maintainers' own audits may keep them with "
                code { "curator export --include-withdrawn" } ")."
            }
            ul {
                @for record in withdrawn.iter().take(WITHDRAWN_LISTED) { li { (record) } }
                @if withdrawn.len() > WITHDRAWN_LISTED {
                    li { "and " (withdrawn.len() - WITHDRAWN_LISTED) " more" }
                }
            }
        }
    }
}

fn contributions_section(m: &Manifest, maintainer: bool) -> Markup {
    html! {
        h2 { "Contributions" }
        p { "It holds " (counted(m.contributions.len(), "contribution", "contributions")) "." }
        ul {
            @for c in &m.contributions {
                li {
                    @if maintainer {
                        a href={ "/review/" (c.id) } { "Contribution " (c.id) }
                    } @else {
                        "Contribution " (c.id)
                    }
                    ": " (c.kind.replace('_', " ")) " of " (c.subject)
                    @if let Some(consent) = &c.consent { ", consent " (consent) }
                    ", accepted by " (c.decided_by)
                }
            }
        }
        @if !m.left_out.is_empty() {
            h3 { "Left out" }
            ul {
                @for left in &m.left_out {
                    li { "Contribution " (left.id) " (" (left.kind.replace('_', " ")) " of " (left.subject) "): " (left.reason) }
                }
            }
        }
    }
}

/// `GET /releases/{from}/diff/{to}`.
pub(super) async fn diff(
    MaybeViewer(viewer): MaybeViewer,
    State(state): State<AppState>,
    Path((from, to)): Path<(String, String)>,
) -> PageResult {
    let diff = match releases::compare(state.reader(), &from, &to).await {
        Ok(diff) => diff,
        Err(CompareError::Release(e)) => return Err(no_release(viewer.as_ref(), e)),
        Err(CompareError::Diff(e)) => {
            let mut error = PageError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "Not comparable",
                e.to_string(),
            );
            if let Some(viewer) = &viewer {
                error = error.with_viewer(viewer);
            }
            return Err(error);
        }
    };
    let body = html! {
        p {
            "From " a href={ "/releases/" (diff.from) } { (diff.from) }
            " to " a href={ "/releases/" (diff.to) } { (diff.to) } ". "
            a href={ "/releases/" (diff.to) "/diff/" (diff.from) } { "The other way round" } "."
        }
        h2 { "Records" }
        ul.cards {
            @for (kind, c) in &diff.records {
                li {
                    strong { (kind.replace('_', " ")) }
                    ": " (c.added) " added, " (c.removed) " removed, " (c.changed) " changed, "
                    (c.unchanged) " unchanged"
                    @if !c.added_ids.is_empty() { p { "Added: " (c.added_ids.join(", ")) @if c.truncated { ", …" } } }
                    @if !c.removed_ids.is_empty() { p { "Removed: " (c.removed_ids.join(", ")) @if c.truncated { ", …" } } }
                    @if !c.changed_ids.is_empty() { p { "Changed: " (c.changed_ids.join(", ")) @if c.truncated { ", …" } } }
                }
            }
        }
        h2 { "Benchmarks" }
        @if diff.benchmarks.not_comparable.is_empty() {
            p { "Every benchmark's results compare across the two releases." }
        } @else {
            p { "Results of these benchmarks do not compare across the two releases:" }
            ul {
                @for b in &diff.benchmarks.not_comparable {
                    li {
                        strong { (b.benchmark) }
                        @if b.folds.is_empty() { " (every fold)" } @else { " (folds " (b.folds.join(", ")) ")" }
                        ": " (b.reasons.join("; "))
                    }
                }
            }
        }
        @if !diff.benchmarks.comparable.is_empty() {
            p { "Comparable: " (diff.benchmarks.comparable.join(", ")) "." }
        }
        @if !diff.notes.is_empty() {
            h2 { "Notes" }
            ul { @for note in &diff.notes { li { (note) } } }
        }
        h2 { "The whole report" }
        p.hint { "As " code { "curator release diff" } " prints it." }
        pre.report { (curator_export::diff::render_text(&diff)) }
    };
    Ok(layout::ok(layout::page(
        viewer.as_ref(),
        Nav::Releases,
        &format!("{from} to {to}"),
        body,
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allowed_codes_come_ticked_and_typed() {
        let form = CreateForm::parse(
            b"dataset=short&version=+1.1.0&allow=view-missing&allow=view-wrong-size\
              &allow_typed=duplicate-exact%2C+view-missing&notes=a+b",
        );
        assert_eq!(form.dataset, "short");
        assert_eq!(form.version, "1.1.0");
        assert_eq!(form.notes, "a b");
        assert_eq!(
            form.allow,
            ["duplicate-exact", "view-missing", "view-wrong-size"]
        );
        assert_eq!(CreateForm::parse(b"").allow, Vec::<String>::new());
    }
}
