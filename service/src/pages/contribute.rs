//! `/contribute`: a signed-in volunteer sends photos and videos of a product, or a journey
//! (and a maintainer model views) from the phone's browser.
//!
//! Each form is a plain `multipart/form-data` form that works without JavaScript (the files
//! go with the form, received as they arrive, never held whole in memory). With JavaScript,
//! the page's own script (`/assets/contribute.js`, beside the vendored tus-js-client) hashes
//! the stills, skips those the server has, uploads the rest resumably to
//! `/contribute/uploads` (tus, the same handlers as `/api/v1/uploads`, with the session), and
//! then sends the form with the uploads' ids instead of the files. Either way the form's
//! files become a contribution through `curator_ops::contribute`, which submits them as the
//! API and `curator submit` do.

use axum::Json;
use axum::extract::{Multipart, Query, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use curator_ops::contribute::{self, ContributeError, ContributionForm, FormFile, Phone};
use curator_ops::submission::{self, SubmissionOutcome};
use curator_ops::uploads::{self, UploadError};
use curator_ops::wire;
use curator_schema::{Condition, ProductId, Sha256, TokenInfo};
use maud::{Markup, html};
use serde::Deserialize;

use super::layout::{self, Nav, counted};
use super::{PageError, PageResult, SameOrigin, Viewer};
use crate::AppState;

/// The vendored tus client (see `service/assets/vendor/tus-js-client-4.3.1/SOURCE.md`).
const TUS_JS: &[u8] = include_bytes!("../../assets/vendor/tus-js-client-4.3.1/tus.min.js");
/// Where the tus client is served; the version is in the path, so it may be cached for good.
pub(super) const TUS_JS_PATH: &str = "/assets/tus-js-client-4.3.1/tus.min.js";
/// The upload page's own script.
const PAGE_JS: &[u8] = include_bytes!("../../assets/contribute.js");
pub(super) const PAGE_JS_PATH: &str = "/assets/contribute.js";

/// The size of each upload request (tus PATCH) the page sends, unless the address asks for
/// another (`?chunk=BYTES`, from 16 KiB, for a slow or flaky link).
const DEFAULT_CHUNK: u64 = 4 * 1024 * 1024;
const MIN_CHUNK: u64 = 16 * 1024;

/// A script served by the service: long-cached when its path names its version.
fn script(bytes: &'static [u8], immutable: bool) -> Response {
    let mut response = (StatusCode::OK, bytes).into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/javascript; charset=utf-8"),
    );
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(
        header::CACHE_CONTROL,
        HeaderValue::from_static(if immutable {
            "public, max-age=31536000, immutable"
        } else {
            "no-cache"
        }),
    );
    response
}

/// `GET /assets/tus-js-client-4.3.1/tus.min.js`.
pub(super) async fn tus_js() -> Response {
    script(TUS_JS, true)
}

/// `GET /assets/contribute.js`.
pub(super) async fn page_js() -> Response {
    script(PAGE_JS, false)
}

#[derive(Debug, Deserialize)]
pub(super) struct PageQuery {
    chunk: Option<u64>,
    /// A pause before each upload request, milliseconds: a slow link, to try resumption.
    delay: Option<u64>,
}

/// How the page's script uploads: the size of each request and a pause before each.
#[derive(Debug, Clone, Copy, Default)]
struct Link {
    chunk: Option<u64>,
    delay_ms: Option<u64>,
}

/// What the page shows above its forms after a form was refused, and what it keeps.
#[derive(Debug, Default)]
struct Kept {
    /// Which form the message is about: `queries`, `journey`, `models`.
    form: &'static str,
    problem: Option<String>,
    /// A journey's video already received, kept for the next try: (upload id, file name).
    video: Option<(String, String)>,
    fields: std::collections::HashMap<String, String>,
}

/// `GET /contribute`.
pub(super) async fn page(
    Viewer(viewer): Viewer,
    State(state): State<AppState>,
    Query(query): Query<PageQuery>,
) -> PageResult {
    let link = Link {
        chunk: query.chunk,
        delay_ms: query.delay.map(|d| d.min(10_000)),
    };
    render(&state, &viewer, link, &Kept::default(), StatusCode::OK).await
}

async fn render(
    state: &AppState,
    viewer: &TokenInfo,
    link: Link,
    kept: &Kept,
    status: StatusCode,
) -> PageResult {
    let curation = state.curation();
    let products = contribute::product_choices(curation).await?;
    let phone = contribute::last_phone(curation, &viewer.name).await?;
    let maintainer = viewer.role == curator_schema::Role::Maintainer;
    let chunk = link.chunk.unwrap_or(DEFAULT_CHUNK).max(MIN_CHUNK);
    let max = state.config().max_upload_bytes;
    let field = |name: &str| kept.fields.get(name).cloned().unwrap_or_default();
    let problem = |form: &str| {
        (kept.form == form)
            .then_some(kept.problem.as_deref())
            .flatten()
    };
    let body = html! {
        p {
            "Send your photos and videos of a product, or a journey along a corridor. "
            "You can choose files straight from your phone's camera. "
            "Afterwards, " a href="/me" { "My contributions" } " shows what became of each file."
        }
        p.hint {
            "Each file may be up to " (megabytes(max)) ". With JavaScript on, an upload that is "
            "cut off (no network, the phone asleep, the server restarting) goes on from where it "
            "stopped; without it, the files are sent with the form."
        }
        @if !maintainer && let Some(problem) = problem("models") {
            div.alert role="alert" { p { (problem) } }
        }
        div id="upload-config" hidden data-chunk-size=(chunk) data-max-bytes=(max)
            data-endpoint=(crate::uploads::PAGE_UPLOADS_PATH)
            data-chunk-delay=[link.delay_ms] {}

        h2 id="queries-heading" { "Photos and videos of a product" }
        @if let Some(problem) = problem("queries") {
            div.alert role="alert" { p { (problem) } }
        }
        @if products.is_empty() {
            p { "The server has no product catalogue yet, so there is nothing to photograph. A maintainer loads it first." }
        } @else {
            form.stacked.upload method="post" action="/contribute/queries"
                enctype="multipart/form-data" aria-labelledby="queries-heading" {
                fieldset {
                    legend { "Which product?" }
                    ul.products {
                        @for (i, choice) in products.iter().enumerate() {
                            @let id = format!("product-{}", choice.product.product_id);
                            @let chosen = field("product") == choice.product.product_id.to_string()
                                || (field("product").is_empty() && i == 0);
                            li {
                                input type="radio" name="product" id=(id)
                                    value=(choice.product.product_id.to_string()) required checked[chosen];
                                label for=(id) {
                                    @if let Some(front) = choice.front {
                                        img src={ "/thumbs/" (front) } width="64" height="43"
                                            loading="lazy" alt={ "front view of " (choice.product.name) };
                                    }
                                    span { (choice.product.name) " " span.hint { "(" (choice.product.product_id) ")" } }
                                }
                            }
                        }
                    }
                }
                fieldset {
                    legend { "How did you take them?" }
                    div.check {
                        input type="radio" name="condition" id="condition-sighted" value="sighted"
                            checked[field("condition") != "blindfolded"];
                        label for="condition-sighted" { "Sighted" }
                    }
                    div.check {
                        input type="radio" name="condition" id="condition-blindfolded" value="blindfolded"
                            checked[field("condition") == "blindfolded"];
                        label for="condition-blindfolded" { "Blindfolded" }
                    }
                }
                fieldset {
                    legend { "Your phone" }
                    p.hint { "Filled in from your first photo when it says, else from your last contribution." }
                    label for="phone_make" { "Make" }
                    input type="text" id="phone_make" name="phone_make" autocomplete="off"
                        value=(phone.make.clone().unwrap_or_default());
                    label for="phone_model" { "Model" }
                    input type="text" id="phone_model" name="phone_model" autocomplete="off"
                        value=(phone.model.clone().unwrap_or_default());
                }
                label for="files" { "Photos and videos" }
                input type="file" id="files" name="files" multiple required
                    accept="image/*,video/*,image/heic,image/heif";
                ul.progress id="files-progress" aria-live="polite" {}
                div { button type="submit" { "Send" } }
            }
        }

        h2 id="journey-heading" { "A journey" }
        p { "A walk along one corridor: the phone's video and the surveyor's wheel log (" code { "wheel.csv" } ")." }
        @if let Some(problem) = problem("journey") {
            div.alert role="alert" {
                p { (problem) }
                @if let Some((_, name)) = &kept.video {
                    p { "Your video " strong { (name) } " is kept: choose the corrected wheel log and send again." }
                }
            }
        }
        form.stacked.upload method="post" action="/contribute/journey"
            enctype="multipart/form-data" aria-labelledby="journey-heading" {
            label for="corridor" { "Corridor" }
            input type="text" id="corridor" name="corridor" required placeholder="C3" value=(field("corridor"));
            label for="pass" { "Pass" }
            input type="text" id="pass" name="pass" required inputmode="numeric" pattern="[0-9]+"
                value=(field("pass"));
            label for="device" { "Device" }
            input type="text" id="device" name="device" required placeholder="nexus4"
                value=(field("device"));
            @if let Some((id, name)) = &kept.video {
                input type="hidden" name="video.upload" value=(id);
                p { "Video: " strong { (name) } " (received)" }
            } @else {
                label for="video" { "The video" }
                input type="file" id="video" name="video" required accept="video/*";
            }
            label for="wheel" { "The wheel log (wheel.csv)" }
            input type="file" id="wheel" name="wheel" required accept=".csv,text/csv,text/plain";
            label for="notes" { "Notes (optional)" }
            textarea id="notes" name="notes" rows="3" { (field("notes")) }
            label for="clock_offset_s" { "Clock offset in seconds (optional)" }
            p.hint id="clock-hint" { "The phone's clock minus the wheel's, when you know it." }
            input type="text" id="clock_offset_s" name="clock_offset_s" inputmode="decimal"
                aria-describedby="clock-hint" value=(field("clock_offset_s"));
            ul.progress id="journey-progress" aria-live="polite" {}
            div { button type="submit" { "Send the journey" } }
        }

        @if maintainer && !products.is_empty() {
            h2 id="models-heading" { "Model views" }
            p { "Studio views named as SPEC §4 says (" code { "prdNNN_eE_rRR.jpg" } ", masks " code { "…_mask.png" } ")." }
            @if let Some(problem) = problem("models") {
                div.alert role="alert" { p { (problem) } }
            }
            form.stacked.upload method="post" action="/contribute/models"
                enctype="multipart/form-data" aria-labelledby="models-heading" {
                label for="model-product" { "Product" }
                select id="model-product" name="product" required {
                    @for choice in &products {
                        option value=(choice.product.product_id.to_string()) {
                            (choice.product.product_id) " " (choice.product.name)
                        }
                    }
                }
                label for="views" { "Views and masks" }
                input type="file" id="views" name="files" multiple required accept="image/*";
                ul.progress id="views-progress" aria-live="polite" {}
                div { button type="submit" { "Send the views" } }
            }
        }
        script src=(TUS_JS_PATH) {}
        script src=(PAGE_JS_PATH) {}
    };
    Ok(layout::respond(
        status,
        layout::page(Some(viewer), Nav::Contribute, "Contribute", body),
    ))
}

fn megabytes(bytes: u64) -> String {
    if bytes >= 1024 * 1024 * 1024 {
        format!("{:.1} GB", bytes as f64 / (1024.0 * 1024.0 * 1024.0))
    } else {
        format!("{:.0} MB", (bytes as f64 / (1024.0 * 1024.0)).ceil())
    }
}

/// `POST /contribute/missing` (JSON `{"sha256": [...]}`): which of these contents the server
/// lacks, as `POST /api/v1/blobs/missing` answers it, for the page's session.
pub(super) async fn missing(
    _same: SameOrigin,
    Viewer(viewer): Viewer,
    State(state): State<AppState>,
    Json(request): Json<wire::MissingRequest>,
) -> Response {
    match submission::missing(state.curation(), &viewer.name, &request.sha256) {
        Ok(missing) => Json(wire::MissingAnswer {
            missing: missing
                .into_iter()
                .map(|m| wire::MissingBlob {
                    sha256: m.sha256,
                    offset: m.resumable.as_ref().map(|r| r.offset),
                    upload: m
                        .resumable
                        .map(|r| format!("{}/{}", crate::uploads::PAGE_UPLOADS_PATH, r.id)),
                })
                .collect(),
        })
        .into_response(),
        Err(error) => (StatusCode::BAD_REQUEST, error.to_string()).into_response(),
    }
}

/// Text fields of a form are short; anything longer is refused.
const MAX_FIELD_BYTES: usize = 64 * 1024;

/// One form as it arrived: its text fields, its files (received or named), and the files that
/// could not be received.
#[derive(Debug, Default)]
struct Received {
    fields: std::collections::HashMap<String, String>,
    /// By input name (`files`, `video`, `wheel`).
    files: Vec<(String, FormFile)>,
    /// Upload ids of files received, by input name, with their file names.
    uploads: Vec<(String, String, String)>,
    problems: Vec<(String, String)>,
}

impl Received {
    fn field(&self, name: &str) -> Option<&str> {
        self.fields.get(name).map(String::as_str)
    }

    fn of(&self, input: &str) -> Vec<FormFile> {
        self.files
            .iter()
            .filter(|(name, _)| name == input)
            .map(|(_, f)| f.clone())
            .collect()
    }
}

/// Why a file was not received, in plain words.
fn upload_problem(error: &UploadError) -> String {
    match error {
        UploadError::TooLarge { limit, .. } => {
            format!(
                "too large: this server takes files of at most {}",
                megabytes(*limit)
            )
        }
        UploadError::BodyIncomplete => "cut off before it was complete: send it again".into(),
        UploadError::Quota { .. } => {
            "you have too many unfinished uploads on the server; send what you have first".into()
        }
        UploadError::NotFound { .. } | UploadError::Removed { .. } => {
            "its upload is no longer on the server (expired or used): choose the file again".into()
        }
        other => other.to_string(),
    }
}

/// Reads a multipart form: text fields kept, each file streamed into an upload of the caller
/// as it arrives; the uploads and known contents the page's script names are looked up.
async fn receive(
    state: &AppState,
    viewer: &TokenInfo,
    mut multipart: Multipart,
) -> Result<Received, PageError> {
    let uploads = state.uploads();
    let mut received = Received::default();
    let bad = |e: axum::extract::multipart::MultipartError| {
        PageError::bad_request(
            Some(viewer),
            format!("The form could not be read to its end ({e}). Send it again."),
        )
    };
    while let Some(field) = multipart.next_field().await.map_err(bad)? {
        let name = field.name().unwrap_or_default().to_owned();
        if let Some(filename) = field.file_name().map(str::to_owned) {
            if filename.is_empty() {
                continue;
            }
            match uploads::receive_whole(uploads, &viewer.name, Some(filename.clone()), field).await
            {
                Ok((id, sha256)) => {
                    received.uploads.push((name.clone(), id, filename.clone()));
                    received.files.push((name, FormFile { filename, sha256 }));
                }
                Err(error) => received.problems.push((filename, upload_problem(&error))),
            }
            continue;
        }
        let mut text = Vec::new();
        let mut field = field;
        while let Some(chunk) = field.chunk().await.map_err(bad)? {
            if text.len() + chunk.len() > MAX_FIELD_BYTES {
                return Err(PageError::bad_request(
                    Some(viewer),
                    format!("The form's field {name:?} is too long."),
                ));
            }
            text.extend_from_slice(&chunk);
        }
        let text = String::from_utf8_lossy(&text).into_owned();
        if let Some(input) = name.strip_suffix(".upload") {
            // A file the page's script uploaded (or one received by an earlier try).
            match uploads::complete_upload(uploads, &viewer.name, text.trim()) {
                Some((sha256, filename)) => {
                    let filename =
                        filename.unwrap_or_else(|| format!("{input}-{}", &sha256.to_hex()[..12]));
                    received.uploads.push((
                        input.to_owned(),
                        text.trim().to_owned(),
                        filename.clone(),
                    ));
                    received
                        .files
                        .push((input.to_owned(), FormFile { filename, sha256 }));
                }
                None => received.problems.push((
                    format!("upload {}", text.trim()),
                    upload_problem(&UploadError::NotFound { id: text.clone() }),
                )),
            }
        } else if let Some(input) = name.strip_suffix(".known") {
            // A still the server already has: `<sha256> <file name>`.
            let (sha, filename) = text.trim().split_once(' ').unwrap_or((text.trim(), ""));
            match sha.parse::<Sha256>() {
                Ok(sha256) => received.files.push((
                    input.to_owned(),
                    FormFile {
                        filename: if filename.is_empty() {
                            format!("{sha}.jpg")
                        } else {
                            filename.to_owned()
                        },
                        sha256,
                    },
                )),
                Err(_) => received
                    .problems
                    .push((filename.to_owned(), "its SHA-256 could not be read".into())),
            }
        } else {
            received.fields.insert(name, text);
        }
    }
    Ok(received)
}

/// The answer to a form: what became of each file, or the form again with what was wrong.
async fn answer(
    state: &AppState,
    viewer: &TokenInfo,
    form_name: &'static str,
    received: Received,
    form: Result<ContributionForm, String>,
) -> PageResult {
    let refused_form = |problem: String, video: Option<(String, String)>| Kept {
        form: form_name,
        problem: Some(problem),
        video,
        fields: received.fields.clone(),
    };
    let form = match form {
        Ok(form) => form,
        Err(problem) => {
            let problem = with_problems(problem, &received.problems);
            let video = kept_video(&received);
            return render(
                state,
                viewer,
                Link::default(),
                &refused_form(problem, video),
                StatusCode::BAD_REQUEST,
            )
            .await;
        }
    };
    // The same hourly limit as the API's submissions, per caller.
    if let Err(refused) = state
        .submission_quota()
        .admit(&viewer.name, std::time::Instant::now())
    {
        let problem = format!(
            "You have sent {} contributions in the last hour, the most this server takes: \
             send this one again in {} minutes.",
            refused.per_hour,
            refused.retry_after.as_secs().div_ceil(60)
        );
        let video = kept_video(&received);
        return render(
            state,
            viewer,
            Link::default(),
            &refused_form(problem, video),
            StatusCode::TOO_MANY_REQUESTS,
        )
        .await;
    }
    let caller = viewer.into();
    match contribute::contribute(state.curation(), &caller, form).await {
        Ok(outcome) => Ok(outcome_page(viewer, &outcome, &received.problems)),
        Err(error @ (ContributeError::Form(_) | ContributeError::WheelLog(_))) => {
            let problem = with_problems(error.to_string(), &received.problems);
            let video = kept_video(&received);
            render(
                state,
                viewer,
                Link::default(),
                &refused_form(problem, video),
                StatusCode::UNPROCESSABLE_ENTITY,
            )
            .await
        }
        Err(ContributeError::Submission(error)) => {
            let problem = with_problems(
                format!("The contribution was not taken: {error}."),
                &received.problems,
            );
            render(
                state,
                viewer,
                Link::default(),
                &refused_form(problem, kept_video(&received)),
                StatusCode::UNPROCESSABLE_ENTITY,
            )
            .await
        }
        Err(ContributeError::Upload(error)) => Err(PageError::internal(error)),
        Err(ContributeError::Store(error)) => Err(error.into()),
    }
}

/// A journey's video received in this or an earlier try, kept for the next one.
fn kept_video(received: &Received) -> Option<(String, String)> {
    received
        .uploads
        .iter()
        .find(|(input, _, _)| input == "video")
        .map(|(_, id, name)| (id.clone(), name.clone()))
}

fn with_problems(problem: String, problems: &[(String, String)]) -> String {
    let mut text = problem;
    for (file, why) in problems {
        text.push_str(&format!(" {file}: {why}."));
    }
    text
}

/// `POST /contribute/queries`: photos and videos of a product.
pub(super) async fn queries(
    _same: SameOrigin,
    Viewer(viewer): Viewer,
    State(state): State<AppState>,
    multipart: Multipart,
) -> PageResult {
    let received = receive(&state, &viewer, multipart).await?;
    let form = (|| -> Result<ContributionForm, String> {
        let product = received
            .field("product")
            .and_then(|p| p.trim().parse::<ProductId>().ok())
            .ok_or("Choose the product the photos are of.")?;
        let condition = received
            .field("condition")
            .and_then(|c| Condition::parse(c.trim()))
            .ok_or("Say whether you took them sighted or blindfolded.")?;
        let files = received.of("files");
        if files.is_empty() {
            return Err("Choose at least one photo or video.".to_owned());
        }
        Ok(ContributionForm::Queries {
            product,
            condition,
            phone: Phone {
                make: received.field("phone_make").map(str::to_owned),
                model: received.field("phone_model").map(str::to_owned),
            },
            files,
        })
    })();
    answer(&state, &viewer, "queries", received, form).await
}

/// `POST /contribute/models`: a maintainer's model views of a product.
pub(super) async fn models(
    _same: SameOrigin,
    Viewer(viewer): Viewer,
    State(state): State<AppState>,
    multipart: Multipart,
) -> PageResult {
    let received = receive(&state, &viewer, multipart).await?;
    let form = received
        .field("product")
        .and_then(|p| p.trim().parse::<ProductId>().ok())
        .ok_or_else(|| "Choose the product the views are of.".to_owned())
        .map(|product| ContributionForm::ModelViews {
            product,
            files: received.of("files"),
        });
    answer(&state, &viewer, "models", received, form).await
}

/// `POST /contribute/journey`: a journey's video and wheel log; the server writes its
/// `journey.toml`.
pub(super) async fn journey(
    _same: SameOrigin,
    Viewer(viewer): Viewer,
    State(state): State<AppState>,
    multipart: Multipart,
) -> PageResult {
    let received = receive(&state, &viewer, multipart).await?;
    let form = (|| -> Result<ContributionForm, String> {
        let text = |name: &str| received.field(name).map(str::trim).unwrap_or("").to_owned();
        let pass = text("pass")
            .parse::<u32>()
            .map_err(|_| "The pass is a whole number (1, 2, …).".to_owned())?;
        let clock_offset_s = match text("clock_offset_s") {
            t if t.is_empty() => None,
            t => Some(t.replace(',', ".").parse::<f64>().map_err(|_| {
                "The clock offset is a number of seconds, such as -1.5.".to_owned()
            })?),
        };
        let video = received
            .of("video")
            .into_iter()
            .next()
            .ok_or("Choose the journey's video.")?;
        let wheel = received
            .of("wheel")
            .into_iter()
            .next()
            .ok_or("Choose the wheel log (wheel.csv).")?;
        Ok(ContributionForm::Journey {
            corridor: text("corridor"),
            pass,
            device: text("device"),
            notes: received.field("notes").map(str::to_owned),
            clock_offset_s,
            video,
            wheel,
        })
    })();
    answer(&state, &viewer, "journey", received, form).await
}

/// What became of a form's files.
fn outcome_page(
    viewer: &TokenInfo,
    outcome: &SubmissionOutcome,
    problems: &[(String, String)],
) -> Response {
    let files: Vec<&wire::FileVerdict> = outcome
        .files
        .iter()
        .filter(|f| !contribute::is_written_for_the_form(&f.path))
        .collect();
    let stored = files
        .iter()
        .filter(|f| f.verdict == wire::Verdict::Accepted)
        .count();
    let body = html! {
        p role="status" {
            (counted(files.len(), "file was", "files were")) " sent; "
            (counted(stored, "is", "are")) " stored."
        }
        @if !problems.is_empty() {
            div.alert role="alert" {
                p { "These files did not arrive:" }
                ul { @for (file, why) in problems { li { strong { (file) } ": " (why) } } }
            }
        }
        ul.cards {
            @for f in &files {
                li {
                    p { strong { (f.path.rsplit('/').next().unwrap_or(&f.path)) } }
                    p { (verdict_words(f)) }
                    @let own: Vec<&wire::Finding> = outcome.findings.iter().filter(|x| x.path() == Some(f.path.as_str())).collect();
                    @if !own.is_empty() {
                        ul.findings { @for x in own { li { span class=(x.severity()) { (x.severity()) } " " (x.message()) } } }
                    }
                }
            }
        }
        @let general: Vec<&wire::Finding> = outcome.findings.iter().filter(|x| x.path().is_none()).collect();
        @if !general.is_empty() {
            h2 { "What the checks found" }
            ul { @for x in general { li { span class=(x.severity()) { (x.severity()) } " " (x.message()) } } }
        }
        p {
            a href="/me" { "See all your contributions" } " · "
            a href="/contribute" { "Send more" }
        }
    };
    layout::ok(layout::page(
        Some(viewer),
        Nav::Contribute,
        "Your files were sent",
        body,
    ))
}

/// A file's verdict in the plain words of the volunteer's history.
fn verdict_words(f: &wire::FileVerdict) -> String {
    curator_ops::evidence::verdict_words(&curator_schema::SubmittedFile {
        path: f.path.clone(),
        sha256: f.sha256,
        verdict: f.verdict.as_str().to_owned(),
        reason: f.reason.clone(),
    })
}

/// A preview a volunteer's own page shows.
pub(super) fn own_tile_markup(tile: &curator_ops::evidence::Tile) -> Markup {
    html! {
        @if let Some(preview) = tile.preview {
            img src=(super::coverage::preview_url(preview)) loading="lazy" width="160"
                alt={ "your file " (tile.record.path.rsplit('/').next().unwrap_or(&tile.record.path)) };
        }
    }
}
