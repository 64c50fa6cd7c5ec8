//! The maintainers' dashboard (what waits for review, the latest releases, what the checks
//! found) and every caller's own contributions.

use axum::extract::State;
use axum::response::{IntoResponse, Redirect, Response};
use std::collections::BTreeMap;

use curator_ops::review::{self, FlaggedJourney, ShortSnapshot};
use curator_schema::{Contribution, ContributionKind, ReleaseRow, Role};
use curator_validate::short::Severity;
use maud::{Markup, html};

use super::layout::{self, Nav, consent_words, counted, kind_words};
use super::{MaybeViewer, PageResult, Viewer, format_time};
use crate::AppState;

/// `GET /`: the dashboard for maintainers; volunteers go to their contributions, and a browser
/// without a session to the sign-in form.
pub(super) async fn dashboard(
    MaybeViewer(viewer): MaybeViewer,
    State(state): State<AppState>,
) -> PageResult {
    let Some(viewer) = viewer else {
        return Ok(Redirect::to("/login").into_response());
    };
    if viewer.role != Role::Maintainer {
        return Ok(Redirect::to("/me").into_response());
    }
    let review::Dashboard {
        pending,
        releases,
        short,
        short_codes,
        journeys,
        unaligned,
        flagged,
    } = review::dashboard(state.curation()).await?;

    let body = html! {
        (pending_section(&pending))
        (releases_section(&releases))
        (findings_section(&short, &short_codes, journeys, unaligned, &flagged))
    };
    Ok(layout::ok(layout::page(
        Some(&viewer),
        Nav::Dashboard,
        "Dashboard",
        body,
    )))
}

fn pending_section(pending: &[Contribution]) -> Markup {
    html! {
        h2 { "Pending contributions" }
        @if pending.is_empty() {
            p { "Nothing waits for review." }
        } @else {
            table {
                caption {
                    (counted(pending.len(), "contribution waits", "contributions wait"))
                    " for review"
                }
                thead {
                    tr {
                        th scope="col" { "Contribution" }
                        th scope="col" { "Kind" }
                        th scope="col" { "Volunteer" }
                        th scope="col" { "Summary" }
                        th scope="col" { "Consent" }
                    }
                }
                tbody {
                    @for c in pending {
                        tr {
                            th scope="row" {
                                a href={ "/review/" (c.contribution_id) } {
                                    span.sr-only { "Review contribution " } (c.contribution_id)
                                }
                            }
                            td data-label="Kind" { (kind_words(c.kind)) }
                            td data-label="Volunteer" { (c.volunteer.as_deref().unwrap_or("—")) }
                            td data-label="Summary" { (c.summary) }
                            td data-label="Consent" { (consent_words(c)) }
                        }
                    }
                }
            }
        }

    }
}

fn releases_section(releases: &[ReleaseRow]) -> Markup {
    html! {
        h2 { "Latest releases" }
        p { a href="/releases" { "All releases, and the form to create one" } "." }
        @if releases.is_empty() {
            p { "No release has been cut yet." }
        } @else {
            table {
                caption {
                    @if releases.len() == 1 { "The most recent release" }
                    @else { "The " (releases.len()) " most recent releases, newest first" }
                }
                thead {
                    tr {
                        th scope="col" { "Release" }
                        th scope="col" { "Records" }
                        th scope="col" { "Created" }
                        th scope="col" { "Notes" }
                    }
                }
                tbody {
                    @for r in releases {
                        tr {
                            th scope="row" { a href={ "/releases/" (r.name) } { (r.name) } }
                            td.num data-label="Records" { (r.records) }
                            td data-label="Created" { (format_time(r.created_unix_ns)) }
                            td data-label="Notes" { (r.notes) }
                        }
                    }
                }
            }
        }

    }
}

fn findings_section(
    short: &ShortSnapshot,
    short_codes: &BTreeMap<&'static str, (Severity, usize)>,
    journeys: usize,
    unaligned: usize,
    flagged: &[FlaggedJourney],
) -> Markup {
    html! {
        h2 { "Findings" }
        h3 { "SHORT checks" }
        p {
            (counted(short.report.products, "product", "products")) ", "
            (short.report.covered) " covered. "
            a href="/coverage" { "See the coverage grid" } "."
        }
        @if short_codes.is_empty() {
            p { "The SHORT checks found nothing." }
        } @else {
            table {
                caption { "SHORT findings by code" }
                thead {
                    tr {
                        th scope="col" { "Code" }
                        th scope="col" { "Severity" }
                        th scope="col" { "Findings" }
                    }
                }
                tbody {
                    @for (name, (severity, count)) in short_codes {
                        tr {
                            th scope="row" { code { (name) } }
                            td class=(severity.as_str()) data-label="Severity" { (severity.as_str()) }
                            td.num data-label="Findings" { (count) }
                        }
                    }
                }
            }
        }
        h3 { "Journeys" }
        p {
            a href="/journeys" { (counted(journeys, "journey", "journeys")) " stored" }
            @if unaligned > 0 { ", " (unaligned) " not aligned yet" }
            "."
        }
        @if flagged.is_empty() {
            p { "No journey's alignment has an error or a warning." }
        } @else {
            table {
                caption { "Journeys whose alignment has errors or warnings" }
                thead {
                    tr {
                        th scope="col" { "Journey" }
                        th scope="col" { "Volunteer" }
                        th scope="col" { "Errors" }
                        th scope="col" { "Warnings" }
                        th scope="col" { "Codes" }
                    }
                }
                tbody {
                    @for j in flagged {
                        tr {
                            th scope="row" {
                                a href={ "/journeys/" (j.journey_id) } {
                                    (j.corridor) " pass " (j.pass)
                                }
                            }
                            td data-label="Volunteer" { (j.volunteer) }
                            td.num data-label="Errors" { (j.errors) }
                            td.num data-label="Warnings" { (j.warnings) }
                            td data-label="Codes" {
                                @for (i, code) in j.codes.iter().enumerate() {
                                    @if i > 0 { ", " }
                                    code { (code) }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// `GET /me`: the caller's own contributions, those recorded under their name.
pub(super) async fn mine(viewer: Viewer, State(state): State<AppState>) -> PageResult<Response> {
    let maintainer = viewer.is_maintainer();
    let Viewer(viewer) = viewer;
    let mine = review::own_contributions(state.curation(), &viewer.name).await?;
    let history = curator_ops::evidence::history(state.curation(), &viewer.name).await?;
    let account = super::account::sections(&state, &viewer).await?;
    let body = html! {
        p {
            "Contributions recorded under the name " strong { (viewer.name) } "."
            @if maintainer { " The " a href="/" { "dashboard" } " lists everyone's." }
        }
        @if mine.is_empty() {
            p { "You have no contributions yet." }
        } @else {
            table {
                caption { "Your " (mine.len()) " contributions" }
                thead {
                    tr {
                        th scope="col" { "Contribution" }
                        th scope="col" { "Kind" }
                        th scope="col" { "State" }
                        th scope="col" { "Summary" }
                        th scope="col" { "Decision reason" }
                        th scope="col" { "Sent" }
                    }
                }
                tbody {
                    @for c in &mine {
                        tr {
                            th scope="row" {
                                @if maintainer {
                                    a href={ "/review/" (c.contribution_id) } { (c.contribution_id) }
                                } @else {
                                    (c.contribution_id)
                                }
                            }
                            td { (kind_words(c.kind)) }
                            td { (c.state.as_str()) }
                            td {
                                @if c.kind == ContributionKind::Journey {
                                    a href={ "/journeys/" (c.subject) } { (c.summary) }
                                } @else {
                                    (c.summary)
                                }
                            }
                            td { (c.reason.as_deref().unwrap_or("—")) }
                            td { (format_time(c.created_unix_ns)) }
                        }
                    }
                }
            }
        }
        p { a href="/contribute" { "Send photos, videos or a journey" } }
        (history_section(&history))
        (account)
    };
    Ok(layout::ok(layout::page(
        Some(&viewer),
        Nav::Mine,
        "My contributions",
        body,
    )))
}

/// A contribution's state in plain words, with the reviewer's reason.
fn state_words(c: &Contribution) -> String {
    let reason = c.reason.as_deref().map(str::trim).filter(|r| !r.is_empty());
    match (c.state.as_str(), reason) {
        ("pending", _) => "waiting for review".to_owned(),
        ("accepted", _) => "accepted".to_owned(),
        ("rejected", Some(reason)) => format!("rejected: {reason}"),
        (state, Some(reason)) => format!("{state}: {reason}"),
        (state, None) => state.to_owned(),
    }
}

/// Everything the caller sent, newest first: each sending with the state of its
/// contributions, and each file with its verdict, its preview and what the checks found.
fn history_section(history: &[curator_ops::evidence::Sent]) -> Markup {
    html! {
        h2 id="history" { "What became of your files" }
        @if history.is_empty() {
            p { "Nothing sent yet." }
        } @else {
            ul.history {
                @for sent in history {
                    li {
                        h3 {
                            (layout::kind_words(sent.kind)) ", sent " (format_time(sent.submitted_unix_ns))
                        }
                        @if sent.contributions.is_empty() {
                            p { "No file of it was stored, so it is no contribution." }
                        }
                        @for c in &sent.contributions {
                            p.state { "Contribution " (c.contribution_id) ": " (state_words(c)) }
                        }
                        @for f in &sent.findings {
                            p { span class=(f.severity.as_str()) { (f.severity.as_str()) } " " (f.message) }
                        }
                        ul.sent {
                            @for file in sent.files.iter().filter(|f| !curator_ops::contribute::is_written_for_the_form(&f.file.path)) {
                                li {
                                    @if let Some(tile) = &file.tile {
                                        (super::contribute::own_tile_markup(tile))
                                    }
                                    p { strong { (file.file.path.rsplit('/').next().unwrap_or(&file.file.path)) } }
                                    p class=[(file.file.verdict == "rejected").then_some("error")] { (file.verdict) }
                                    @if let Some(tile) = &file.tile {
                                        @if !tile.findings.is_empty() {
                                            ul.findings {
                                                @for f in &tile.findings {
                                                    li {
                                                        span class=(f.severity.as_str()) { (f.severity.as_str()) } " " (f.message)
                                                        @if f.severity == Severity::Error {
                                                            " " (curator_ops::evidence::consequence(f.code))
                                                        }
                                                    }
                                                }
                                            }
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}
