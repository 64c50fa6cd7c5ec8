//! Reviewing a contribution: its details and the accept and reject forms, a confirmation page,
//! then the decision, recorded under the maintainer's name.

use axum::Form;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Redirect};
use curator_ops::evidence::{self, Evidence, Tile};
use curator_ops::queue;
use curator_ops::review::{self, DecisionRequest, ReviewError};
use curator_schema::{
    AssetRecord, AssetRole, Contribution, ContributionKind, Decision, ReviewState, TokenInfo,
};
use curator_validate::short::Severity;
use maud::{Markup, html};
use serde::Deserialize;

use super::layout::{self, Nav, consent_words, counted, kind_words};
use super::{MaintainerViewer, PageError, PageResult, SameOrigin, format_time};
use crate::AppState;

use curator_ops::review::MAX_REASON_CHARS;

/// The accept or reject form as posted, and the confirmation form that carries it on.
#[derive(Debug, Default)]
pub(super) struct DecisionForm {
    action: String,
    reason: String,
    /// The paths of the files ticked to be left out (repeated `leave_out` fields).
    leave_out: Vec<String>,
}

impl DecisionForm {
    /// The form from its fields as posted: `leave_out` may come many times.
    fn from_fields(fields: Vec<(String, String)>) -> Self {
        let mut form = Self::default();
        for (name, value) in fields {
            match name.as_str() {
                "action" => form.action = value,
                "reason" => form.reason = value,
                "leave_out" if !value.is_empty() && !form.leave_out.contains(&value) => {
                    form.leave_out.push(value);
                }
                _ => {}
            }
        }
        form
    }
}

/// A decision the forms asked for, checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Action {
    Accept,
    Reject,
}

impl Action {
    fn state(self) -> ReviewState {
        match self {
            Self::Accept => ReviewState::Accepted,
            Self::Reject => ReviewState::Rejected,
        }
    }

    fn verb(self) -> &'static str {
        match self {
            Self::Accept => "Accept",
            Self::Reject => "Reject",
        }
    }

    fn value(self) -> &'static str {
        match self {
            Self::Accept => "accept",
            Self::Reject => "reject",
        }
    }
}

/// What is wrong with a posted decision, said on the review page next to its form.
struct FormProblem {
    action: Option<Action>,
    message: &'static str,
}

/// The action and the reason (trimmed; `None` when empty), or what is wrong with them.
fn check(form: &DecisionForm) -> Result<(Action, Option<&str>), FormProblem> {
    let action = match form.action.as_str() {
        "accept" => Action::Accept,
        "reject" => Action::Reject,
        _ => {
            return Err(FormProblem {
                action: None,
                message: "Choose to accept or to reject the contribution.",
            });
        }
    };
    let reason = Some(form.reason.trim()).filter(|r| !r.is_empty());
    if reason.is_some_and(|r| r.chars().count() > MAX_REASON_CHARS) {
        return Err(FormProblem {
            action: Some(action),
            message: "The reason is too long: keep it under 2000 characters.",
        });
    }
    if action == Action::Reject && reason.is_none() {
        return Err(FormProblem {
            action: Some(action),
            message: "A rejection needs a reason: say what the volunteer should change.",
        });
    }
    if action == Action::Reject && !form.leave_out.is_empty() {
        return Err(FormProblem {
            action: Some(action),
            message: "Only an acceptance leaves files out: a rejection turns down every file.",
        });
    }
    Ok((action, reason))
}

/// The answer for an id that names no contribution.
fn no_contribution(viewer: &TokenInfo, id: &str) -> PageError {
    PageError::not_found(viewer, format!("There is no contribution {id}."))
}

fn review_error(viewer: &TokenInfo, id: &str, error: ReviewError) -> PageError {
    match error {
        ReviewError::Store(e) => e.into(),
        ReviewError::InvalidId(_) | ReviewError::NotFound(_) => no_contribution(viewer, id),
        ReviewError::InvalidState(_)
        | ReviewError::ReasonRequired
        | ReviewError::ReasonTooLong(_)
        | ReviewError::LeaveOutOnReject
        | ReviewError::NotAFile { .. } => PageError::bad_request(Some(viewer), error.to_string()),
    }
}

async fn load(state: &AppState, viewer: &TokenInfo, id: &str) -> Result<Contribution, PageError> {
    let contribution_id = review::contribution_id(id).map_err(|_| no_contribution(viewer, id))?;
    review::contribution(state.curation(), &viewer.into(), contribution_id)
        .await
        .map_err(|error| review_error(viewer, id, error))
}

fn to_usize(n: u64) -> usize {
    usize::try_from(n).unwrap_or(usize::MAX)
}

fn role_words(role: AssetRole) -> &'static str {
    match role {
        AssetRole::ModelView => "model view",
        AssetRole::ModelMask => "mask",
        AssetRole::QueryStill => "still",
        AssetRole::QueryVideo => "video",
    }
}

/// Where a record belongs: its cell for a model file, its group and phone for a query.
fn placement(file: &AssetRecord) -> String {
    match (file.elevation_cm, file.rotation_deg) {
        (Some(cm), Some(deg)) => format!("{} {cm} cm {deg}°", file.product_id),
        _ => {
            let phone = [file.device_make.as_deref(), file.device_model.as_deref()]
                .into_iter()
                .flatten()
                .collect::<Vec<_>>()
                .join(" ");
            let mut parts = vec![file.product_id.to_string()];
            parts.extend(file.group.map(|g| g.to_string()));
            if !phone.is_empty() {
                parts.push(phone);
            }
            if let Some(frames) = file.frames {
                parts.push(format!("{frames} frames"));
            }
            parts.join(", ")
        }
    }
}

/// The contribution's findings, errors first, with what accepting each error means.
fn findings_section(evidence: &Evidence) -> Markup {
    let errors = evidence.errors().count();
    html! {
        h2 { "Findings" }
        @if evidence.findings.is_empty() {
            p { "The checks found nothing in this contribution." }
        } @else {
            @if errors > 0 {
                div.alert role="note" {
                    p { strong { (counted(errors, "error", "errors")) } " would block a release." }
                    ul {
                        @for (code, consequence) in &evidence.consequences {
                            li { code { (code) } ": " (consequence) }
                        }
                    }
                }
            }
            ul {
                @for f in &evidence.findings {
                    li {
                        span class=(f.severity.as_str()) { (f.severity.as_str()) } " "
                        code { (f.code) }
                        @if let Some(path) = &f.path { " " (path) }
                        ": " (f.message)
                    }
                }
            }
        }
    }
}

/// Every stored file with its preview and findings (marked when the latest decision left it
/// out), then the files that were turned away.
fn files_section(id: i64, evidence: &Evidence, left_out: &[String]) -> Markup {
    html! {
        h2 { "Files" }
        @if evidence.tiles.is_empty() {
            p { "No file is recorded under this contribution." }
        } @else {
            p {
                (counted(evidence.stored, "file is", "files are")) " stored under contribution " (id)
                @if evidence.tiles.len() < evidence.stored {
                    "; the first " (evidence.tiles.len()) " are shown"
                }
                "."
                @if evidence.tiles.iter().any(|t| t.mask.is_some()) {
                    " Each model view shows its mask: what the mask leaves out is dimmed."
                }
            }
            ul.tiles {
                @for tile in &evidence.tiles {
                    (tile_of(tile, left_out.contains(&tile.record.path)))
                }
            }
        }
        @if !evidence.turned_away.is_empty() {
            h3 { "Turned away when submitted" }
            p { "These files became no record; the volunteer was told why." }
            ul {
                @for t in &evidence.turned_away {
                    li {
                        strong { (t.file.verdict) } " " (t.file.path)
                        @if let Some(reason) = &t.file.reason { ": " (reason) }
                        " (" (format_time(t.submitted_unix_ns)) ")"
                    }
                }
            }
        }
    }
}

pub(super) fn file_tile(tile: &Tile) -> Markup {
    tile_of(tile, false)
}

/// A file's tile, saying when the contribution was accepted without it.
fn tile_of(tile: &Tile, left_out: bool) -> Markup {
    let file = &tile.record;
    let size = match (file.metadata.width, file.metadata.height) {
        (Some(w), Some(h)) => format!("{w}×{h}"),
        _ => "size unknown".to_owned(),
    };
    let errors = tile
        .findings
        .iter()
        .filter(|f| f.severity == Severity::Error)
        .count();
    html! {
        li.tile.has-error[errors > 0] {
            @if let Some(preview) = tile.preview {
                a href={ "/files/" (file.sha256.to_hex()) } {
                    img src=(super::coverage::preview_url(preview)) loading="lazy" width="160"
                        alt={ (role_words(file.role)) " " (file.path) };
                }
            } @else {
                p.hint { "No preview" }
            }
            p.name { a href={ "/files/" (file.sha256.to_hex()) } { (file.path) } }
            @if left_out {
                p { strong { "Left out" } ": the contribution was accepted without this file." }
            }
            p.hint {
                "stored · " (role_words(file.role)) " · " (placement(file)) " · " (size)
                @if file.role == AssetRole::QueryVideo { " · " (counted(tile.frames, "frame", "frames")) }
                @if let Some(mask) = &tile.mask { " · mask " (mask.path) }
            }
            @if !tile.findings.is_empty() {
                ul.findings {
                    @for f in &tile.findings {
                        li { span class=(f.severity.as_str()) { (f.severity.as_str()) } " " code { (f.code) } ": " (f.message) }
                    }
                }
            }
        }
    }
}

/// What the review page shows beside the contribution's facts.
enum Shown {
    Short(Evidence),
    Journey(Box<review::JourneyView>),
    Nothing,
}

/// The review page, with the contribution's evidence; `posted` is the form shown again with
/// its `problem`.
async fn render(
    state: &AppState,
    viewer: &TokenInfo,
    c: &Contribution,
    problem: Option<&FormProblem>,
    posted: &DecisionForm,
) -> Result<Markup, PageError> {
    render_after(state, viewer, c, problem, posted, false).await
}

/// [`render`], saying when the page comes right after a decision, with the next pending
/// contribution.
async fn render_after(
    state: &AppState,
    viewer: &TokenInfo,
    c: &Contribution,
    problem: Option<&FormProblem>,
    posted: &DecisionForm,
    decided: bool,
) -> Result<Markup, PageError> {
    let history = queue::history(state.curation(), c.contribution_id).await?;
    let releases = review::releases_keeping(state.curation(), c.contribution_id).await?;
    let next = if decided {
        Some(queue::next_pending(state.curation(), c.contribution_id).await?)
    } else {
        None
    };
    let shown = match c.kind {
        ContributionKind::Journey => {
            match review::journey_view(state.curation(), &viewer.into(), &c.subject).await? {
                Some(view) => Shown::Journey(Box::new(view)),
                None => Shown::Nothing,
            }
        }
        ContributionKind::Queries | ContributionKind::ModelViews => {
            Shown::Short(evidence::evidence(state.curation(), c).await?)
        }
    };
    let after = After {
        history,
        next,
        releases,
    };
    Ok(review_page(viewer, c, &shown, &after, problem, posted))
}

/// The history of decisions, after a decision the next pending contribution (`Some(None)`:
/// none is left), and the releases that hold the contribution.
struct After {
    history: Vec<Decision>,
    next: Option<Option<i64>>,
    releases: Vec<String>,
}

impl After {
    /// The files the latest decision left out.
    fn left_out(&self) -> &[String] {
        self.history.last().map_or(&[], |d| d.left_out.as_slice())
    }
}

/// "Releases a and b keep it as it was": a release never changes, whatever is decided now.
fn releases_keep(releases: &[String]) -> Markup {
    html! {
        p {
            @if releases.len() == 1 { "Release " } @else { "Releases " }
            @for (i, name) in releases.iter().enumerate() {
                @if i > 0 { @if i + 1 == releases.len() { " and " } @else { ", " } }
                a href={ "/releases/" (name) } { (name) }
            }
            @if releases.len() == 1 { " keeps" } @else { " keep" }
            " this contribution as it was when released: a release never changes. "
            "A new decision reaches only the releases made after it."
        }
    }
}

fn review_page(
    viewer: &TokenInfo,
    c: &Contribution,
    shown: &Shown,
    after: &After,
    problem: Option<&FormProblem>,
    posted: &DecisionForm,
) -> Markup {
    let reason = posted.reason.as_str();
    let id = c.contribution_id;
    let left_out = after.left_out();
    let problem_for = |action: Action| problem.filter(|p| p.action == Some(action));
    let accept_problem = problem_for(Action::Accept);
    let reject_problem = problem_for(Action::Reject);
    let general_problem = problem.filter(|p| p.action.is_none());
    let n = &c.counts;
    let body = html! {
        @if let Some(p) = general_problem {
            p.alert role="alert" { (p.message) }
        }
        @if c.state != ReviewState::Pending {
            div.notice role="status" id="status" tabindex="-1" autofocus[after.next.is_some()] {
                p {
                    "This contribution is " strong { (c.state.as_str()) }
                    @if let Some(by) = &c.decided_by { " by " (by) }
                    @if let Some(at) = c.decided_unix_ns { " on " (format_time(at)) }
                    @if let Some(reason) = &c.reason { ": " (reason) }
                    "."
                    @if !left_out.is_empty() {
                        " It was accepted without " (counted(left_out.len(), "file", "files")) "."
                    }
                }
                @if after.next.is_some() && !after.releases.is_empty() {
                    (releases_keep(&after.releases))
                }
                @match after.next {
                    Some(Some(next)) => {
                        p { a href={ "/review/" (next) } id="next-pending" { "Review the next pending contribution (" (next) ")" } }
                    }
                    Some(None) => { p { "No other contribution waits for review. " a href="/contributions" { "All contributions" } } }
                    None => {}
                }
            }
        }
        @if let Shown::Short(evidence) = shown {
            (findings_section(evidence))
        }
        p { a href="#decide" { "Skip to the decision" } }
        h2 { "Details" }
        dl.facts {
            dt { "Summary" } dd { (c.summary) }
            dt { "Kind" } dd { (kind_words(c.kind)) " (" (c.kind.dataset()) ")" }
            dt { "Subject" } dd {
                @match c.kind {
                    ContributionKind::Journey => {
                        a href={ "/journeys/" (c.subject) } { "journey " (c.subject) }
                    }
                    ContributionKind::ModelViews => {
                        a href={ "/coverage#h-" (c.subject) } { (c.subject) }
                    }
                    ContributionKind::Queries => { (c.subject) }
                }
            }
            dt { "State" } dd { (c.state.as_str()) }
            dt { "Volunteer" } dd { (c.volunteer.as_deref().unwrap_or("—")) }
            dt { "Consent" } dd { (consent_words(c)) }
            dt { "Sent" } dd { (format_time(c.created_unix_ns)) }
            @match c.kind {
                ContributionKind::Journey => {
                    dt { "Journey" } dd {
                        (c.corridor.as_deref().unwrap_or("?")) " pass " (c.pass.unwrap_or(0))
                        " on " (c.device.as_deref().unwrap_or("?")) ", "
                        (counted(to_usize(n.frames), "frame", "frames"))
                    }
                }
                ContributionKind::Queries => {
                    dt { "Holds" } dd {
                        (counted(to_usize(n.stills), "still", "stills")) ", "
                        (counted(to_usize(n.videos), "video", "videos")) " ("
                        (counted(to_usize(n.video_frames), "frame", "frames")) ") over "
                        (counted(to_usize(n.products), "product", "products"))
                    }
                }
                ContributionKind::ModelViews => {
                    dt { "Holds" } dd {
                        (counted(to_usize(n.views), "view", "views")) ", "
                        (counted(to_usize(n.masks), "mask", "masks"))
                    }
                }
            }
            @if let Some(by) = &c.decided_by {
                dt { "Decided by" } dd { (by) }
            }
            @if let Some(reason) = &c.reason {
                dt { "Reason" } dd { (reason) }
            }
        }

        @match shown {
            Shown::Short(evidence) => { (files_section(id, evidence, left_out)) }
            Shown::Journey(view) => { (super::journeys::alignment_section(&view.journey, view.alignment.as_ref(), true)) }
            Shown::Nothing => {}
        }

        @if !after.history.is_empty() {
            h2 { "History" }
            ol {
                @for d in &after.history {
                    li {
                        strong { (d.state.as_str()) } " by " (d.decided_by) " on " (format_time(d.decided_unix_ns))
                        @if let Some(reason) = &d.reason { ": " (reason) }
                        @if !d.left_out.is_empty() {
                            " (without " (counted(d.left_out.len(), "file", "files")) ": " (d.left_out.join(", ")) ")"
                        }
                    }
                }
            }
        }

        h2 id="decide" { @if c.state == ReviewState::Pending { "Decide" } @else { "Decide again" } }
        p.hint { "Each button leads to a confirmation page; nothing changes before you confirm." }
        @if !after.releases.is_empty() { (releases_keep(&after.releases)) }
        form.stacked method="post" action={ "/review/" (id) "/confirm" } {
            h3 { "Accept" }
            input type="hidden" name="action" value="accept";
            @if let Some(p) = accept_problem {
                p.alert id="accept-error" role="alert" { (p.message) }
            }
            label for="accept-reason" { "Reason (optional)" }
            input type="text" id="accept-reason" name="reason"
                value=[accept_problem.map(|_| reason)]
                aria-describedby=[accept_problem.map(|_| "accept-error")];
            @if let Shown::Short(evidence) = shown {
                @if evidence.tiles.len() > 1 {
                    (leave_out_choice(evidence, if accept_problem.is_some() { &posted.leave_out } else { left_out }))
                }
            }
            p { button type="submit" { "Accept…" } }
        }
        form.stacked method="post" action={ "/review/" (id) "/confirm" } {
            h3 { "Reject" }
            input type="hidden" name="action" value="reject";
            @if let Some(p) = reject_problem {
                p.alert id="reject-error" role="alert" { (p.message) }
            }
            label for="reject-reason" { "Reason (required)" }
            p.hint id="reject-hint" { "The volunteer sees this reason with their contribution." }
            textarea id="reject-reason" name="reason" rows="4" required
                aria-invalid=[reject_problem.map(|_| "true")]
                aria-describedby=(if reject_problem.is_some() { "reject-error reject-hint" } else { "reject-hint" }) {
                @if reject_problem.is_some() { (reason) }
            }
            p { button type="submit" { "Reject…" } }
        }
    };
    layout::page(Some(viewer), Nav::None, &format!("Contribution {id}"), body)
}

/// The accept form's choice of files to leave out, `ticked` ticked (the latest decision's, or
/// what was posted), files with errors first.
fn leave_out_choice(evidence: &Evidence, ticked: &[String]) -> Markup {
    let mut tiles: Vec<&Tile> = evidence.tiles.iter().collect();
    tiles.sort_by_key(|t| !t.findings.iter().any(|f| f.severity == Severity::Error));
    html! {
        details open[!ticked.is_empty()] {
            summary { "Accept without some files" }
            fieldset {
                legend { "Leave these files out (no release will hold them)" }
                ul.choices {
                    @for (i, tile) in tiles.iter().enumerate() {
                        @let errors = tile.findings.iter().filter(|f| f.severity == Severity::Error).count();
                        li {
                            input type="checkbox" id={ "leave-out-" (i) } name="leave_out"
                                value=(tile.record.path) checked[ticked.contains(&tile.record.path)];
                            " "
                            label for={ "leave-out-" (i) } {
                                (tile.record.path)
                                @if errors > 0 { " (" (counted(errors, "error", "errors")) ")" }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// `?decided=1`: the page comes right after a decision.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct PageQuery {
    decided: Option<String>,
}

/// `GET /review/{id}`.
pub(super) async fn page(
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    Path(id): Path<String>,
    Query(query): Query<PageQuery>,
) -> PageResult {
    let contribution = load(&state, &viewer, &id).await?;
    let decided = query.decided.is_some() && contribution.state != ReviewState::Pending;
    Ok(layout::ok(
        render_after(
            &state,
            &viewer,
            &contribution,
            None,
            &DecisionForm::default(),
            decided,
        )
        .await?,
    ))
}

/// `POST /review/{id}/confirm`: asks to confirm the decision, or shows the form again with
/// what is missing.
pub(super) async fn confirm(
    _origin: SameOrigin,
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    Path(id): Path<String>,
    Form(fields): Form<Vec<(String, String)>>,
) -> PageResult {
    let form = DecisionForm::from_fields(fields);
    let c = load(&state, &viewer, &id).await?;
    let (action, reason) = match check(&form) {
        Ok(checked) => checked,
        Err(problem) => {
            return Ok(layout::respond(
                StatusCode::UNPROCESSABLE_ENTITY,
                render(&state, &viewer, &c, Some(&problem), &form).await?,
            ));
        }
    };
    let question = format!(
        "{} contribution {} ({})?",
        action.verb(),
        c.contribution_id,
        c.summary
    );
    // Accepting over an error is allowed, but never without saying so; an error of a file
    // left out no longer counts.
    let evidence = match (action, c.kind) {
        (Action::Accept, ContributionKind::Queries | ContributionKind::ModelViews) => {
            Some(evidence::evidence(state.curation(), &c).await?)
        }
        _ => None,
    };
    let kept = |f: &&curator_validate::short::Finding| {
        f.path.as_ref().is_none_or(|p| !form.leave_out.contains(p))
    };
    let errors: Vec<_> = evidence
        .iter()
        .flat_map(Evidence::errors)
        .filter(kept)
        .collect();
    let left_out_errors = evidence.iter().flat_map(Evidence::errors).count() - errors.len();
    let mut codes: Vec<&str> = errors.iter().map(|f| f.code).collect();
    codes.sort_unstable();
    codes.dedup();
    let releases = review::releases_keeping(state.curation(), c.contribution_id).await?;
    let body = html! {
        @if !errors.is_empty() {
            div.alert role="alert" {
                p {
                    "It has " (counted(errors.len(), "error finding", "error findings")) ": "
                    @for (i, code) in codes.iter().enumerate() {
                        @if i > 0 { ", " }
                        code { (code) }
                    }
                    "."
                }
                ul {
                    @for code in &codes {
                        li { code { (code) } ": " (evidence::consequence(code)) }
                    }
                    @for f in &errors {
                        @if let Some(path) = &f.path {
                            li { code { (f.code) } " " (path) ": " (f.message) }
                        }
                    }
                }
            }
        }
        @if left_out_errors > 0 {
            p { (counted(left_out_errors, "error finding is", "error findings are")) " about files left out." }
        }
        p { (question) }
        @if let Some(reason) = reason {
            p { "Reason: " (reason) }
        } @else {
            p { "No reason given." }
        }
        @if !form.leave_out.is_empty() {
            p { "Without " (counted(form.leave_out.len(), "file", "files")) ", which no release will hold:" }
            ul { @for path in &form.leave_out { li { (path) } } }
        }
        @if !releases.is_empty() { (releases_keep(&releases)) }
        form method="post" action={ "/review/" (c.contribution_id) "/decide" } {
            input type="hidden" name="action" value=(action.value());
            input type="hidden" name="reason" value=(reason.unwrap_or(""));
            @for path in &form.leave_out {
                input type="hidden" name="leave_out" value=(path);
            }
            p {
                button type="submit" { "Confirm" }
                " "
                a href={ "/review/" (c.contribution_id) } { "Cancel" }
            }
        }
    };
    Ok(layout::ok(layout::page(
        Some(&viewer),
        Nav::None,
        &format!("{} contribution {}?", action.verb(), c.contribution_id),
        body,
    )))
}

/// `POST /review/{id}/decide`: records the decision and goes back to the contribution.
pub(super) async fn decide(
    _origin: SameOrigin,
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    Path(id): Path<String>,
    Form(fields): Form<Vec<(String, String)>>,
) -> PageResult {
    let form = DecisionForm::from_fields(fields);
    let c = load(&state, &viewer, &id).await?;
    let (action, reason) = match check(&form) {
        Ok(checked) => checked,
        Err(problem) => {
            return Ok(layout::respond(
                StatusCode::UNPROCESSABLE_ENTITY,
                render(&state, &viewer, &c, Some(&problem), &form).await?,
            ));
        }
    };
    let request = DecisionRequest {
        contribution_id: c.contribution_id,
        to: action.state(),
        reason: reason.map(str::to_string),
        by: viewer.name.clone(),
        leave_out: form.leave_out.clone(),
    };
    let decided = review::decide(state.curation(), &request)
        .await
        .map_err(|error| review_error(&viewer, &id, error))?;
    Ok(Redirect::to(&format!("/review/{}?decided=1", decided.contribution_id)).into_response())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn form(action: &str, reason: &str) -> DecisionForm {
        DecisionForm {
            action: action.into(),
            reason: reason.into(),
            leave_out: Vec::new(),
        }
    }

    #[test]
    fn decisions_are_checked() {
        assert_eq!(
            check(&form("accept", "")).ok(),
            Some((Action::Accept, None))
        );
        assert_eq!(
            check(&form("accept", " fine ")).ok(),
            Some((Action::Accept, Some("fine")))
        );
        assert!(check(&form("reject", "  ")).is_err());
        assert_eq!(
            check(&form("reject", "blurred")).ok(),
            Some((Action::Reject, Some("blurred")))
        );
        assert!(check(&form("delete", "x")).is_err());
        assert!(check(&form("accept", &"x".repeat(MAX_REASON_CHARS + 1))).is_err());
        let fields = |pairs: &[(&str, &str)]| {
            pairs
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect::<Vec<_>>()
        };
        let posted = DecisionForm::from_fields(fields(&[
            ("action", "accept"),
            ("leave_out", "a.jpg"),
            ("leave_out", "b.jpg"),
            ("leave_out", "a.jpg"),
            ("leave_out", ""),
        ]));
        assert_eq!(posted.leave_out, ["a.jpg", "b.jpg"]);
        let rejection = DecisionForm::from_fields(fields(&[
            ("action", "reject"),
            ("reason", "blurred"),
            ("leave_out", "a.jpg"),
        ]));
        assert!(check(&rejection).is_err(), "a rejection leaves nothing out");
    }
}
