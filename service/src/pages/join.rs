//! `/join/<code>`: an invitation's page. It shows the dataset's current consent form, then
//! asks for a pseudonym (one is proposed), an optional e-mail address, the phone and, for
//! SHORT, the condition. Accepting enrols the volunteer through `curator_ops::invitations`,
//! signs them in with a session and sends them to `/me`. An invitation that is unknown,
//! expired, used up or revoked, or a dataset without a consent form, gets a page that says
//! which, and nothing is stored. Failed codes count against the client's address.

use std::time::Instant;

use axum::Form;
use axum::extract::{Path as UrlPath, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Redirect, Response};
use curator_ops::invitations::{self, FieldError, JoinError, JoinForm, JoinView};
use curator_schema::{Condition, InvitationError, InvitationState};
use maud::{Markup, PreEscaped, html};
use serde::Deserialize;

use super::layout::{self, Nav};
use super::{ClientAddress, MaybeViewer, PageError, PageResult, SameOrigin};
use crate::AppState;
use crate::auth;

/// The join form as posted.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct JoinBody {
    pseudonym: String,
    email: String,
    phone_make: String,
    phone_model: String,
    condition: String,
    form_sha256: String,
    consent: Option<String>,
}

impl JoinBody {
    fn to_form(&self) -> JoinForm {
        JoinForm {
            pseudonym: self.pseudonym.clone(),
            email: self.email.clone(),
            phone_make: self.phone_make.clone(),
            phone_model: self.phone_model.clone(),
            condition: self.condition.clone(),
            form_sha256: self.form_sha256.clone(),
            consent: self.consent.is_some(),
        }
    }
}

/// The page of an invitation that admits no one, or of a dataset without a form.
fn refusal(error: &InvitationError, viewer: Option<&curator_schema::TokenInfo>) -> Response {
    let (status, title, message) = match error {
        InvitationError::Unknown => (
            StatusCode::NOT_FOUND,
            "Invitation not found",
            "No invitation has this link. Check that the whole link was copied, or ask the \
             person who invited you for a new one."
                .to_owned(),
        ),
        InvitationError::NotOpen(InvitationState::Expired) => (
            StatusCode::GONE,
            "Invitation expired",
            "This invitation has expired. Ask the person who invited you for a new one.".into(),
        ),
        InvitationError::NotOpen(InvitationState::UsedUp) => (
            StatusCode::GONE,
            "Invitation used up",
            "This invitation has been used as many times as it allows. Ask the person who \
             invited you for a new one."
                .into(),
        ),
        InvitationError::NotOpen(_) => (
            StatusCode::GONE,
            "Invitation revoked",
            "This invitation has been withdrawn by the maintainers. Ask them for a new one.".into(),
        ),
        InvitationError::NoConsentForm(dataset) => (
            StatusCode::CONFLICT,
            "No consent form yet",
            format!(
                "There is no consent form for {} yet, so no one can join yet. Please let the \
                 person who invited you know.",
                dataset.title()
            ),
        ),
        _ => (
            StatusCode::INTERNAL_SERVER_ERROR,
            "Server error",
            "The server failed to show this page.".into(),
        ),
    };
    let body = html! {
        p.alert role="alert" { (message) }
        p { "Nothing was recorded." }
    };
    layout::respond(status, layout::page(viewer, Nav::None, title, body))
}

/// 429 for an address that tried too many codes that did not work.
fn too_many(refused: &invitations::TooManyAttempts) -> Response {
    let body = html! {
        p.alert role="alert" {
            "Too many invitation links that did not work were opened from this address. Try \
             again in " (refused.retry_after.as_secs().div_ceil(60)) " minute(s)."
        }
    };
    let mut response = layout::respond(
        StatusCode::TOO_MANY_REQUESTS,
        layout::page(None, Nav::None, "Too many attempts", body),
    );
    response.headers_mut().insert(
        header::RETRY_AFTER,
        HeaderValue::from(refused.retry_after.as_secs()),
    );
    response
}

/// The message of `field`, if it has one.
fn message_of<'a>(errors: &'a [FieldError], field: &str) -> Option<&'a str> {
    errors
        .iter()
        .find(|e| e.field == field)
        .map(|e| e.message.as_str())
}

fn error_id(field: &str) -> String {
    format!("{field}-error")
}

/// One labelled text field with its hint and error.
fn text_field(
    field: &'static str,
    label: &str,
    kind: &str,
    value: &str,
    hint: Option<&str>,
    errors: &[FieldError],
    autocomplete: &str,
) -> Markup {
    let error = message_of(errors, field);
    let hint_id = format!("{field}-hint");
    let described: Vec<String> = hint
        .map(|_| hint_id.clone())
        .into_iter()
        .chain(error.map(|_| error_id(field)))
        .collect();
    html! {
        label for=(field) { (label) }
        @if let Some(hint) = hint { p.hint id=(hint_id) { (hint) } }
        @if let Some(error) = error { p.error id=(error_id(field)) { (error) } }
        input type=(kind) id=(field) name=(field) value=(value) autocomplete=(autocomplete)
            aria-invalid=[error.map(|_| "true")]
            aria-describedby=[(!described.is_empty()).then(|| described.join(" "))];
    }
}

/// The join page: the form, the questions, and the errors of a previous try.
fn join_page(
    code: &str,
    view: &JoinView,
    values: &JoinBody,
    errors: &[FieldError],
    notice: Option<&str>,
    viewer: Option<&curator_schema::TokenInfo>,
) -> Markup {
    let dataset = view.invitation.dataset;
    let pseudonym = if values.pseudonym.is_empty() {
        view.proposed_pseudonym.as_str()
    } else {
        values.pseudonym.as_str()
    };
    let condition_error = message_of(errors, "condition");
    let consent_error = message_of(errors, "consent");
    let body = html! {
        @if let Some(viewer) = viewer {
            p.notice {
                "You are signed in as " (viewer.name) ". Joining signs this browser in as the \
                 new volunteer instead."
            }
        }
        @if let Some(notice) = notice { p.notice role="status" { (notice) } }
        @if !errors.is_empty() {
            div.alert role="alert" {
                p { "Please correct " (errors.len()) " thing(s) below; nothing was recorded yet." }
                ul {
                    @for e in errors { li { a href={ "#" (e.field) } { (e.message) } } }
                }
            }
        }
        p {
            "You have been invited to contribute to " strong { (dataset.title()) } ". Please \
             read the consent form, then tell us how to record your contributions."
        }
        section.consent-form aria-labelledby="consent-heading" {
            h2 id="consent-heading" { "Consent form (" (view.form.version) ")" }
            (PreEscaped(super::markdown::consent_html(&view.form.body)))
        }
        h2 { "About you" }
        form.stacked method="post" action={ "/join/" (code) } novalidate {
            input type="hidden" name="form_sha256" value=(view.form.sha256.to_hex());
            (text_field("pseudonym", "Pseudonym", "text", pseudonym,
                Some("Your contributions are published under this name. We proposed one; \
                      you may choose another, but never your real name."),
                errors, "off"))
            (text_field("email", "E-mail address (optional)", "email", &values.email,
                Some("Only if you want the maintainers to be able to reach you. It is stored \
                      only if you give it, and never published."),
                errors, "email"))
            (text_field("phone_make", "Phone make (optional)", "text", &values.phone_make,
                Some("For example Apple, Samsung or Google. Photos that say it themselves \
                      need no answer here."),
                errors, "off"))
            (text_field("phone_model", "Phone model (optional)", "text", &values.phone_model,
                Some("For example iPhone 12 or Pixel 7."), errors, "off"))
            @if view.asks_condition() {
                fieldset aria-invalid=[condition_error.map(|_| "true")]
                    aria-describedby=[condition_error.map(|_| error_id("condition"))] {
                    legend id="condition" { "How do you take part?" }
                    @if let Some(error) = condition_error {
                        p.error id=(error_id("condition")) { (error) }
                    }
                    @for (condition, words) in [(Condition::Sighted, "Sighted"),
                                                (Condition::Blindfolded, "Blindfolded (or blind or partially sighted)")] {
                        @let value = condition.as_str();
                        div {
                            input type="radio" id={ "condition-" (value) } name="condition"
                                value=(value) checked[values.condition == value];
                            label.inline for={ "condition-" (value) } { (words) }
                        }
                    }
                }
            }
            div {
                input type="checkbox" id="consent" name="consent" value="yes"
                    checked[values.consent.is_some()]
                    aria-invalid=[consent_error.map(|_| "true")]
                    aria-describedby=[consent_error.map(|_| error_id("consent"))];
                label.inline for="consent" {
                    "I have read the consent form " (view.form.version) " and I agree to it."
                }
                @if let Some(error) = consent_error {
                    p.error id=(error_id("consent")) { (error) }
                }
            }
            p { button type="submit" { "Join" } }
        }
    };
    layout::page(
        viewer,
        Nav::None,
        &format!("Join {}", dataset.title()),
        body,
    )
}

/// `GET /join/{code}`.
pub(super) async fn page(
    State(state): State<AppState>,
    ClientAddress(address): ClientAddress,
    MaybeViewer(viewer): MaybeViewer,
    UrlPath(code): UrlPath<String>,
) -> PageResult {
    let attempts = state.join_attempts();
    if let Err(refused) = attempts.check(&address, Instant::now()) {
        return Ok(too_many(&refused));
    }
    match invitations::view(state.reader(), &code, state.now_unix_ns()).await {
        Ok(view) => Ok(layout::ok(join_page(
            &code,
            &view,
            &JoinBody::default(),
            &[],
            None,
            viewer.as_ref(),
        ))),
        Err(InvitationError::Store(error)) => Err(error.into()),
        Err(error) => {
            if !matches!(error, InvitationError::NoConsentForm(_)) {
                attempts.failed(&address, Instant::now());
            }
            Ok(refusal(&error, viewer.as_ref()))
        }
    }
}

/// `POST /join/{code}`: enrols, signs in and goes to `/me`; or shows the form again with what
/// to correct, or the current consent form if it changed meanwhile.
pub(super) async fn accept(
    _origin: SameOrigin,
    State(state): State<AppState>,
    ClientAddress(address): ClientAddress,
    MaybeViewer(viewer): MaybeViewer,
    UrlPath(code): UrlPath<String>,
    headers: HeaderMap,
    Form(body): Form<JoinBody>,
) -> PageResult {
    let attempts = state.join_attempts();
    if let Err(refused) = attempts.check(&address, Instant::now()) {
        return Ok(too_many(&refused));
    }
    let now = state.now_unix_ns();
    let outcome = invitations::accept(
        state.store(),
        &code,
        &body.to_form(),
        now,
        state.config().session_lifetime(),
    )
    .await;
    match outcome {
        Ok(enrolled) => {
            tracing::info!(
                volunteer = %enrolled.token.name,
                invitation = enrolled.invitation_id,
                form = %enrolled.form_version,
                "volunteer enrolled"
            );
            // The browser's earlier session, if any, ends: it now acts as the new volunteer.
            auth::end_session(&state, &headers).await?;
            let max_age_s = state.config().session_max_days.saturating_mul(24 * 3600);
            let cookie = HeaderValue::from_str(&super::login::session_cookie(
                &enrolled.session_id,
                max_age_s,
                &headers,
            ))
            .map_err(PageError::internal)?;
            let mut response = Redirect::to("/me").into_response();
            response.headers_mut().insert(header::SET_COOKIE, cookie);
            Ok(response)
        }
        Err(JoinError::Fields(errors)) => {
            let again = Again {
                code: &code,
                values: &body,
                errors: &errors,
                notice: None,
                viewer: viewer.as_ref(),
            };
            again.show(&state, StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(JoinError::Invitation(InvitationError::FormChanged { .. })) => {
            // The box ticked was for the earlier form: it is asked again for this one.
            let values = JoinBody {
                consent: None,
                ..body
            };
            let again = Again {
                code: &code,
                values: &values,
                errors: &[],
                notice: Some(
                    "The consent form changed while you were reading it. This is the current \
                     form: please read it and accept it again.",
                ),
                viewer: viewer.as_ref(),
            };
            again.show(&state, StatusCode::CONFLICT).await
        }
        Err(JoinError::Invitation(InvitationError::Store(error))) => Err(error.into()),
        Err(JoinError::Invitation(error)) => {
            if matches!(
                error,
                InvitationError::Unknown | InvitationError::NotOpen(_)
            ) {
                attempts.failed(&address, Instant::now());
            }
            match error {
                InvitationError::Unknown
                | InvitationError::NotOpen(_)
                | InvitationError::NoConsentForm(_) => Ok(refusal(&error, viewer.as_ref())),
                other => Err(PageError::internal(other)),
            }
        }
    }
}

/// The join page shown again after a refused try.
struct Again<'a> {
    code: &'a str,
    values: &'a JoinBody,
    errors: &'a [FieldError],
    notice: Option<&'a str>,
    viewer: Option<&'a curator_schema::TokenInfo>,
}

impl Again<'_> {
    async fn show(&self, state: &AppState, status: StatusCode) -> PageResult {
        match invitations::view(state.reader(), self.code, state.now_unix_ns()).await {
            Ok(view) => Ok(layout::respond(
                status,
                join_page(
                    self.code,
                    &view,
                    self.values,
                    self.errors,
                    self.notice,
                    self.viewer,
                ),
            )),
            Err(InvitationError::Store(error)) => Err(PageError::from(error)),
            Err(error) => Ok(refusal(&error, self.viewer)),
        }
    }
}
