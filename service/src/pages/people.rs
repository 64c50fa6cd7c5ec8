//! `/people` (maintainers): the tokens that sign people in, with a form to create one (shown
//! once) and a button to revoke each, and everyone contributions are recorded under.

use axum::Form;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Redirect};
use curator_ops::people::{self, People};
use curator_schema::{Role, TokenError, TokenInfo};
use maud::{Markup, html};
use serde::Deserialize;

use super::layout::{self, Nav, counted};
use super::{MaintainerViewer, PageError, PageResult, SameOrigin, format_time};
use crate::AppState;

/// The create form as posted.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct TokenForm {
    name: String,
    role: String,
}

/// The revoke button's form.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct RevokeForm {
    name: String,
}

/// `GET /people`.
pub(super) async fn page(
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
) -> PageResult {
    let people = people::people(state.reader()).await?;
    Ok(layout::ok(render(
        &viewer,
        &people,
        &TokenForm::default(),
        None,
        None,
    )))
}

/// What the page says above its lists after an action.
enum Outcome {
    /// A token was made: shown this once.
    Created {
        name: String,
        role: Role,
        token: String,
    },
    Revoked(String),
    /// The create form was wrong.
    Problem(String),
}

fn render(
    viewer: &TokenInfo,
    people: &People,
    form: &TokenForm,
    outcome: Option<&Outcome>,
    focus: Option<&str>,
) -> Markup {
    let live = people
        .tokens
        .iter()
        .filter(|t| t.revoked_unix_ns.is_none())
        .count();
    let body = html! {
        @match outcome {
            Some(Outcome::Created { name, role, token }) => {
                div.notice role="status" id="status" tabindex="-1" autofocus[focus.is_some()] {
                    p { "Created the " (role.as_str()) " token " strong { (name) } ". It is shown here once, and only its hash is kept: copy it now and give it to them privately." }
                    p { code.wrap id="new-token" { (token) } }
                    @if *role == Role::Volunteer {
                        p.hint { "With it they sign in at /login, or send files with " code { "CURATOR_TOKEN=… curator submit" } "." }
                    }
                }
            }
            Some(Outcome::Revoked(name)) => {
                div.notice role="status" id="status" tabindex="-1" autofocus[focus.is_some()] {
                    p { "Revoked " strong { (name) } ": it signs nobody in any more, and its sessions have ended." }
                }
            }
            _ => {}
        }
        h2 { "Tokens" }
        p { (counted(live, "live token", "live tokens")) ", " (people.tokens.len() - live) " revoked." }
        ul.cards {
            @for t in &people.tokens {
                li {
                    strong { (t.name) } " · " (t.role.as_str())
                    " · created " (format_time(t.created_unix_ns))
                    @if let Some(revoked) = t.revoked_unix_ns {
                        " · revoked " (format_time(revoked))
                    } @else if t.name == viewer.name {
                        " · yours"
                    } @else {
                        form.inline method="post" action="/people/tokens/revoke" {
                            input type="hidden" name="name" value=(t.name);
                            " "
                            button.secondary type="submit" { "Revoke " span.sr-only { (t.name) } }
                        }
                    }
                }
            }
        }
        h2 id="create" { "Create a token" }
        @if let Some(Outcome::Problem(problem)) = outcome {
            div.alert role="alert" id="token-problem" { p { (problem) } }
        }
        form.stacked method="post" action="/people/tokens" {
            label for="name" { "Name" }
            p.hint id="name-hint" { "For a volunteer, the pseudonym their contributions are recorded under (never a real name): letters, digits, '-', '_' or '.'." }
            input type="text" id="name" name="name" required value=(form.name) autocomplete="off"
                aria-describedby="name-hint" autofocus[focus == Some("name")];
            label for="role" { "Role" }
            select id="role" name="role" {
                option value="volunteer" selected[form.role != "maintainer"] { "volunteer: sends contributions, sees their own" }
                option value="maintainer" selected[form.role == "maintainer"] { "maintainer: reviews, releases, sees everything" }
            }
            p { button type="submit" { "Create the token" } }
        }
        p { "Volunteers join through " a href="/invitations" { "invitations" } ", which give them a token of their own." }
        h2 { "Contributors" }
        @if people.contributors.is_empty() {
            p { "Nobody has contributed yet." }
        } @else {
            ul.cards {
                @for c in &people.contributors {
                    li {
                        strong { (c.name) } ": "
                        (c.pending) " pending, " (c.accepted) " accepted, " (c.rejected) " rejected"
                        @if c.latest_unix_ns > 0 { "; latest " (format_time(c.latest_unix_ns)) }
                        p.hint {
                            @match (&c.consent, c.withdrawn_unix_ns) {
                                (_, Some(at)) => { strong { "consent withdrawn " (format_time(at)) } }
                                (Some(version), None) => { "consent " (version) }
                                (None, None) => { "no consent recorded" }
                            }
                        }
                    }
                }
            }
        }
    };
    layout::page(Some(viewer), Nav::People, "People", body)
}

fn problem(error: &TokenError) -> Option<String> {
    match error {
        TokenError::NameTaken(_) | TokenError::BadName(_) | TokenError::NotFound(_) => {
            Some(error.to_string())
        }
        TokenError::Random(_) | TokenError::Store(_) => None,
    }
}

/// `POST /people/tokens`: makes a token and shows it once.
pub(super) async fn create(
    _origin: SameOrigin,
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    Form(form): Form<TokenForm>,
) -> PageResult {
    let name = form.name.trim().to_owned();
    let outcome = match Role::parse(&form.role) {
        None => Outcome::Problem("Choose the role: volunteer or maintainer.".into()),
        Some(role) => match people::create_token(state.store(), &name, role).await {
            Ok((token, info)) => {
                tracing::info!(name = %info.name, role = role.as_str(), by = %viewer.name, "token created");
                Outcome::Created {
                    name: info.name,
                    role,
                    token,
                }
            }
            Err(error) => match problem(&error) {
                Some(text) => Outcome::Problem(text),
                None => return Err(PageError::internal(error)),
            },
        },
    };
    let people = people::people(state.reader()).await?;
    let (status, form, focus) = match &outcome {
        Outcome::Problem(_) => (StatusCode::UNPROCESSABLE_ENTITY, form, Some("name")),
        _ => (StatusCode::OK, TokenForm::default(), Some("status")),
    };
    Ok(layout::respond(
        status,
        render(&viewer, &people, &form, Some(&outcome), focus),
    ))
}

/// `POST /people/tokens/revoke`.
pub(super) async fn revoke(
    _origin: SameOrigin,
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    Form(form): Form<RevokeForm>,
) -> PageResult {
    if form.name == viewer.name {
        return Err(PageError::bad_request(
            Some(&viewer),
            "You cannot revoke the token you are signed in with here: ask another maintainer, or use `curator token revoke`.",
        ));
    }
    match people::revoke_token(state.store(), &form.name).await {
        Ok(info) => {
            tracing::info!(name = %info.name, by = %viewer.name, "token revoked");
            let people = people::people(state.reader()).await?;
            Ok(layout::ok(render(
                &viewer,
                &people,
                &TokenForm::default(),
                Some(&Outcome::Revoked(info.name)),
                Some("status"),
            )))
        }
        Err(TokenError::NotFound(_)) => Ok(Redirect::to("/people").into_response()),
        Err(error) => Err(PageError::internal(error)),
    }
}
