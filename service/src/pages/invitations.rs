//! `/invitations` (maintainers): make an invitation to join a dataset, see every invitation
//! with its uses and state, and revoke one. The link is shown once, on the answer to the form;
//! the use cases are `curator_ops::invitations`'.

use axum::Form;
use axum::extract::{Path as UrlPath, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Redirect};
use curator_ops::invitations::{self, NewInvitation};
use curator_schema::{Dataset, InvitationState, TokenInfo};
use maud::{Markup, html};
use serde::Deserialize;

use super::layout::{self, Nav};
use super::{MaintainerViewer, PageError, PageResult, SameOrigin, format_time};
use crate::AppState;

/// The invitation form as posted.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct InviteBody {
    dataset: String,
    uses: String,
    expires: String,
}

/// `https://host` of the request, for a link to paste elsewhere.
fn site(headers: &HeaderMap) -> String {
    let host = headers
        .get(header::HOST)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("localhost");
    let https = headers
        .get("x-forwarded-proto")
        .and_then(|v| v.to_str().ok())
        .is_some_and(|p| p.trim().eq_ignore_ascii_case("https"));
    format!("{}://{host}", if https { "https" } else { "http" })
}

async fn listing(
    state: &AppState,
    viewer: &TokenInfo,
    created: Option<(String, i64)>,
    error: Option<&str>,
) -> PageResult<Markup> {
    let now = state.now_unix_ns();
    let all = invitations::list(state.reader()).await?;
    let body = html! {
        @if let Some((link, id)) = &created {
            div.notice role="status" {
                p { "Invitation " (id) " is made. Its link is shown only now: send it to the volunteers." }
                label for="link" { strong { "Link" } }
                p { input type="text" id="link" name="link" readonly value=(link) size="90"; }
            }
        }
        h2 { "New invitation" }
        @if let Some(error) = error { p.alert id="invite-error" role="alert" { (error) } }
        form.stacked method="post" action="/invitations" {
            label for="dataset" { "Dataset" }
            select id="dataset" name="dataset" {
                @for d in Dataset::ALL {
                    option value=(d.as_str()) selected[d == Dataset::Short] { (d.title()) }
                }
            }
            label for="uses" { "How many volunteers may join with it" }
            input type="text" inputmode="numeric" id="uses" name="uses" value="1";
            label for="expires" { "Open for" }
            p.hint id="expires-hint" { "Minutes, hours or days: 30m, 12h, 7d (at most 365d)." }
            input type="text" id="expires" name="expires" value="7d" aria-describedby="expires-hint";
            p { button type="submit" { "Make the invitation" } }
        }
        h2 { "Invitations" }
        @if all.is_empty() {
            p { "No invitation yet." }
        } @else {
            table {
                caption { (all.len()) " invitations, oldest first" }
                thead {
                    tr {
                        th scope="col" { "Invitation" }
                        th scope="col" { "Dataset" }
                        th scope="col" { "Used" }
                        th scope="col" { "State" }
                        th scope="col" { "Open until" }
                        th scope="col" { "Made by" }
                        th scope="col" { "Action" }
                    }
                }
                tbody {
                    @for i in &all {
                        tr {
                            th scope="row" { (i.invitation_id) }
                            td data-label="Dataset" { (i.dataset.title()) }
                            td data-label="Used" { (i.uses) " of " (i.max_uses) }
                            td data-label="State" { (i.state(now).as_str()) }
                            td data-label="Open until" { (format_time(i.expires_unix_ns)) }
                            td data-label="Made by" { (i.created_by) }
                            td data-label="Action" {
                                @if i.state(now) == InvitationState::Open {
                                    form.inline method="post" action={ "/invitations/" (i.invitation_id) "/revoke" } {
                                        button.secondary type="submit"
                                            aria-label={ "Revoke invitation " (i.invitation_id) } { "Revoke" }
                                    }
                                } @else { "—" }
                            }
                        }
                    }
                }
            }
        }
    };
    Ok(layout::page(
        Some(viewer),
        Nav::Invitations,
        "Invitations",
        body,
    ))
}

/// `GET /invitations`.
pub(super) async fn page(
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
) -> PageResult {
    Ok(layout::ok(listing(&state, &viewer, None, None).await?))
}

/// `POST /invitations`: makes one and shows its link once.
pub(super) async fn create(
    _origin: SameOrigin,
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    headers: HeaderMap,
    Form(body): Form<InviteBody>,
) -> PageResult {
    let refused = |message: String| {
        let state = state.clone();
        let viewer = viewer.clone();
        async move {
            Ok::<_, PageError>(layout::respond(
                StatusCode::UNPROCESSABLE_ENTITY,
                listing(&state, &viewer, None, Some(&message)).await?,
            ))
        }
    };
    let Some(dataset) = Dataset::parse(body.dataset.trim()) else {
        return refused(format!("Choose a dataset: {:?} is none.", body.dataset)).await;
    };
    let Ok(uses) = body.uses.trim().parse::<u64>() else {
        return refused(format!(
            "How many volunteers: {:?} is not a whole number.",
            body.uses
        ))
        .await;
    };
    let expires_in = match invitations::parse_expiry(&body.expires) {
        Ok(expires) => expires,
        Err(error) => return refused(error.to_string().replace("--expires", "Open for")).await,
    };
    let created = invitations::create(
        state.store(),
        &NewInvitation {
            dataset,
            uses,
            expires_in,
            created_by: &viewer.name,
            now_unix_ns: state.now_unix_ns(),
        },
    )
    .await;
    let created = match created {
        Ok(created) => created,
        Err(invitations::InviteError::BadUses(_)) => {
            return refused(format!(
                "How many volunteers: expected 1 to {}.",
                invitations::MAX_USES
            ))
            .await;
        }
        Err(other) => return Err(PageError::internal(other)),
    };
    tracing::info!(
        invitation = created.invitation.invitation_id,
        by = %viewer.name,
        "invitation created on the page"
    );
    let link = format!("{}{}", site(&headers), created.path);
    Ok(layout::ok(
        listing(
            &state,
            &viewer,
            Some((link, created.invitation.invitation_id)),
            None,
        )
        .await?,
    ))
}

/// `POST /invitations/{id}/revoke`.
pub(super) async fn revoke(
    _origin: SameOrigin,
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    UrlPath(id): UrlPath<i64>,
) -> PageResult {
    match invitations::revoke(state.store(), id, state.now_unix_ns()).await {
        Ok(_) => {
            tracing::info!(invitation = id, by = %viewer.name, "invitation revoked on the page");
            Ok(Redirect::to("/invitations").into_response())
        }
        Err(invitations::InviteError::Invitation(curator_schema::InvitationError::NotFound(_))) => {
            Err(PageError::not_found(
                &viewer,
                format!("There is no invitation {id}."),
            ))
        }
        Err(other) => Err(PageError::internal(other)),
    }
}
