//! A volunteer's own account on `/me`: who they are and the consent they gave, a token of
//! their own for `curator submit` (shown once), and the withdrawal of their consent,
//! confirmed twice. The use cases are `curator_ops::consent`'s; the token is the one their
//! sessions act for, given a new secret, so a browser never holds it as a cookie.

use axum::Form;
use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::Response;
use curator_ops::consent;
use curator_schema::{ConsentError, Role, TokenInfo};
use maud::{Markup, html};
use serde::Deserialize;

use super::layout::{self, Nav};
use super::{PageError, PageResult, SameOrigin, Viewer, format_time};
use crate::AppState;

/// The account sections of `/me`.
pub(super) async fn sections(state: &AppState, viewer: &TokenInfo) -> PageResult<Markup> {
    if viewer.role != Role::Volunteer {
        return Ok(html! {
            h2 { "Your access" }
            p {
                "You are a maintainer. Maintainers' tokens are made and revoked with "
                code { "curator token" } " on the server."
            }
        });
    }
    let mine = consent::of_volunteer(state.reader(), &viewer.name).await?;
    Ok(html! {
        h2 { "Who you are" }
        dl.facts {
            dt { "Pseudonym" } dd { (viewer.name) }
            dt { "Role" } dd { "volunteer" }
        }
        h3 { "Your consent" }
        @if mine.records.is_empty() {
            p { "No consent of yours is recorded." }
        } @else {
            ul {
                @for r in &mine.records {
                    li {
                        "Consent form " strong { (r.form_version) } ", given "
                        (format_time(r.recorded_unix_ns))
                        @match (r.invitation_id, &r.declared_in) {
                            (Some(_), _) => { " on the join page" }
                            (None, Some(file)) => { " in " code { (file) } }
                            (None, None) => {}
                        }
                        "."
                    }
                }
            }
        }
        @if let Some(w) = &mine.withdrawal {
            p.notice {
                "You withdrew your consent on " (format_time(w.withdrawn_unix_ns)) ". No new \
                 release holds your contributions, and downloads of earlier releases leave \
                 them out."
            }
        }
        h2 { "A token for curator submit" }
        p {
            "The command-line tool " code { "curator submit" } " needs an access token. \
             Creating one shows it here once; any token you created before stops working. \
             This browser stays signed in either way."
        }
        form.stacked method="post" action="/me/token" {
            p { button type="submit" { "Create a new token" } }
        }
        @if mine.withdrawal.is_none() {
            h2 { "Withdraw my consent" }
            p {
                "You may withdraw your consent at any time. Nothing is deleted, but no new \
                 release will hold your contributions, and downloads of earlier releases \
                 will leave them out."
            }
            p { a href="/me/withdraw" { "Withdraw my consent…" } }
        }
    })
}

/// `POST /me/token`: a new secret for the volunteer's token, shown once.
pub(super) async fn new_token(
    _origin: SameOrigin,
    viewer: Viewer,
    State(state): State<AppState>,
) -> PageResult {
    let Viewer(viewer) = viewer;
    if viewer.role != Role::Volunteer {
        return Err(PageError::forbidden(
            &viewer,
            "Maintainers' tokens are made with `curator token` on the server.",
        ));
    }
    let Some(token) = state
        .store()
        .reissue_token(viewer.token_id)
        .await
        .map_err(PageError::internal)?
    else {
        return Err(PageError::forbidden(
            &viewer,
            "Your token has been revoked.",
        ));
    };
    tracing::info!(volunteer = %viewer.name, "volunteer created their own token");
    let body = html! {
        p.notice role="status" {
            "This is your new token. It is shown only now: copy it to a safe place. Any token \
             you created before no longer works."
        }
        label for="token" { strong { "Your token" } }
        p { input type="text" id="token" name="token" readonly value=(token) size="70" spellcheck="false"; }
        p { "Use it with " code { "curator submit" } " like this:" }
        pre { code { "CURATOR_TOKEN=" (token) " curator submit --server <this site> queries FOLDER" } }
        p { a href="/me" { "Back to your page" } }
    };
    let mut response = layout::ok(layout::page(
        Some(&viewer),
        Nav::None,
        "Your new token",
        body,
    ));
    response
        .headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    Ok(response)
}

/// The steps of the withdrawal as posted.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct WithdrawBody {
    /// `confirm` (the first confirmation) or `final` (the second).
    step: String,
    understood: Option<String>,
    reason: String,
}

fn withdraw_page(viewer: &TokenInfo, error: Option<&str>) -> Markup {
    let body = html! {
        p {
            "Withdrawing your consent means that from now on no new release of the dataset \
             holds any of your contributions, that downloads of earlier releases leave them \
             out, and that your contributions still waiting for review are rejected. Nothing \
             is deleted, and it cannot be undone."
        }
        @if let Some(error) = error { p.alert id="understood-error" role="alert" { (error) } }
        form.stacked method="post" action="/me/withdraw" {
            input type="hidden" name="step" value="confirm";
            div {
                input type="checkbox" id="understood" name="understood" value="yes"
                    aria-invalid=[error.map(|_| "true")]
                    aria-describedby=[error.map(|_| "understood-error")];
                label.inline for="understood" {
                    "I understand what withdrawing my consent does."
                }
            }
            label for="reason" { "Why (optional)" }
            textarea id="reason" name="reason" rows="3" {}
            p { button type="submit" { "Continue" } " " a href="/me" { "Keep my consent" } }
        }
    };
    layout::page(Some(viewer), Nav::None, "Withdraw my consent", body)
}

/// `GET /me/withdraw`: what withdrawing does, and the first confirmation.
pub(super) async fn withdraw_form(viewer: Viewer) -> PageResult {
    let Viewer(viewer) = viewer;
    if viewer.role != Role::Volunteer {
        return Err(PageError::forbidden(
            &viewer,
            "Only a volunteer withdraws their own consent; a maintainer acting on a request \
             uses `curator volunteer withdraw`.",
        ));
    }
    Ok(layout::ok(withdraw_page(&viewer, None)))
}

/// `POST /me/withdraw`: the first confirmation leads to the second; the second records the
/// withdrawal.
pub(super) async fn withdraw(
    _origin: SameOrigin,
    viewer: Viewer,
    State(state): State<AppState>,
    Form(body): Form<WithdrawBody>,
) -> PageResult {
    let Viewer(viewer) = viewer;
    if viewer.role != Role::Volunteer {
        return Err(PageError::forbidden(
            &viewer,
            "Only a volunteer withdraws their own consent.",
        ));
    }
    if body.understood.is_none() {
        return Ok(layout::respond(
            StatusCode::UNPROCESSABLE_ENTITY,
            withdraw_page(
                &viewer,
                Some("Tick the box to confirm that you understand, or keep your consent."),
            ),
        ));
    }
    if body.step != "final" {
        let body = html! {
            p.alert role="alert" {
                "Last step: do you really want to withdraw your consent as "
                strong { (viewer.name) } "? This cannot be undone."
            }
            form.stacked method="post" action="/me/withdraw" {
                input type="hidden" name="step" value="final";
                input type="hidden" name="understood" value="yes";
                input type="hidden" name="reason" value=(body.reason);
                p {
                    button type="submit" { "Yes, withdraw my consent" } " "
                    a href="/me" { "No, keep my consent" }
                }
            }
        };
        return Ok(layout::ok(layout::page(
            Some(&viewer),
            Nav::None,
            "Confirm the withdrawal",
            body,
        )));
    }
    let reason = (!body.reason.trim().is_empty()).then_some(body.reason.as_str());
    let outcome = match consent::withdraw(state.store(), &viewer.name, &viewer.name, reason).await {
        Ok(outcome) => outcome,
        Err(ConsentError::AlreadyWithdrawn { .. }) => {
            return Ok(done_page(
                &viewer,
                "You had already withdrawn your consent.",
                &[],
            ));
        }
        Err(ConsentError::UnknownVolunteer(_)) => {
            return Err(PageError::bad_request(
                Some(&viewer),
                "Nothing of yours is recorded, so there is no consent to withdraw.",
            ));
        }
        Err(other) => return Err(PageError::internal(other)),
    };
    tracing::info!(volunteer = %viewer.name, rejected = outcome.rejected.len(), "consent withdrawn");
    Ok(done_page(
        &viewer,
        "Your consent is withdrawn.",
        &outcome.rejected,
    ))
}

fn done_page(viewer: &TokenInfo, headline: &str, rejected: &[i64]) -> Response {
    let body = html! {
        p.notice role="status" { (headline) }
        p {
            "No new release holds your contributions, and downloads of earlier releases leave \
             them out."
        }
        @if !rejected.is_empty() {
            p { (rejected.len()) " contribution(s) of yours that were waiting for review are rejected." }
        }
        p { a href="/me" { "Back to your page" } }
    };
    layout::ok(layout::page(
        Some(viewer),
        Nav::None,
        "Consent withdrawn",
        body,
    ))
}
