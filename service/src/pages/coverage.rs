//! The SHORT coverage grid (SPEC §2): every product's 3 × 12 cells of model views in words,
//! each linking to the files that fill it; the coverage picture; and the stored files
//! themselves, for maintainers.

use std::collections::{BTreeMap, HashMap};

use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::IntoResponse;
use curator_ops::review::{self, BlobFile, Cell, CellFiles};
use curator_ops::thumbnails::{self, Preview};
use curator_schema::{AssetRecord, Elevation, Sha256};
use curator_validate::short::{self, CellState, Finding, ShortReport};
use maud::{Markup, html};

use super::layout::{self, Nav};
use super::{MaintainerViewer, PageError, PageResult, Viewer};
use crate::AppState;

/// A cell's state in words.
pub(super) fn state_words(state: CellState) -> &'static str {
    match state {
        CellState::Sound => "sound",
        CellState::Missing => "missing",
        CellState::Duplicate => "duplicate",
        CellState::BadMask => "bad mask",
        CellState::WrongSize => "wrong size",
        CellState::Unsound => "unsound",
    }
}

fn state_class(state: CellState) -> &'static str {
    match state {
        CellState::Sound => "cell-sound",
        CellState::Missing => "cell-missing",
        CellState::Duplicate => "cell-duplicate",
        CellState::BadMask => "cell-bad-mask",
        CellState::WrongSize => "cell-wrong-size",
        CellState::Unsound => "cell-unsound",
    }
}

/// Counts of cell states over every product, in [`CellState::ALL`] order.
fn state_counts(report: &ShortReport) -> [usize; 6] {
    let mut counts = [0; 6];
    for state in report
        .coverage
        .iter()
        .flat_map(|p| p.cells.iter().flatten())
    {
        if let Some(i) = CellState::ALL.iter().position(|s| s == state) {
            counts[i] += 1;
        }
    }
    counts
}

/// What the coverage picture shows, in words.
fn picture_alt(report: &ShortReport) -> String {
    let counts = state_counts(report);
    let cells: Vec<String> = CellState::ALL
        .iter()
        .zip(counts)
        .filter(|(_, n)| *n > 0)
        .map(|(state, n)| format!("{n} {}", state_words(*state)))
        .collect();
    let cells = if cells.is_empty() {
        "no cells".to_owned()
    } else {
        cells.join(", ")
    };
    format!(
        "Coverage picture of the SHORT model views: {} products, {} covered; cells: {cells}. \
         The tables below give every cell in words.",
        report.products, report.covered
    )
}

fn cell_text(product: &str, e: usize, r: usize) -> String {
    format!("{product} {} cm {}°", Elevation::HEIGHTS_CM[e], r * 30)
}

fn file_links(what: &str, files: &[&AssetRecord], cell: &str) -> Markup {
    let many = files.len() > 1;
    html! {
        @for (i, file) in files.iter().enumerate() {
            a href={ "/files/" (file.sha256.to_hex()) } title=(file.path) {
                (what) @if many { " " (i + 1) }
                span.sr-only { " of " (cell) }
            }
        }
    }
}

/// What a finding is about: its cell, else its file, else the volunteer's queries.
fn finding_cell(finding: &Finding) -> String {
    match (
        finding.elevation_cm,
        finding.rotation_deg,
        &finding.path,
        &finding.volunteer,
    ) {
        (Some(cm), Some(deg), _, _) => format!("{cm} cm {deg}°"),
        (_, _, Some(path), _) => path.clone(),
        (_, _, None, Some(volunteer)) => format!("queries of {volunteer}"),
        _ => "the product".to_owned(),
    }
}

pub(super) fn product_section(
    coverage: &short::ProductCoverage,
    name: Option<&str>,
    files: &HashMap<Cell, CellFiles<'_>>,
    findings: &[&Finding],
) -> Markup {
    let id = &coverage.product_id;
    let sound = coverage
        .cells
        .iter()
        .flatten()
        .filter(|s| **s == CellState::Sound)
        .count();
    let none = CellFiles::default();
    html! {
        section aria-labelledby={ "h-" (id) } {
            h2 id={ "h-" (id) } {
                (id) @if let Some(name) = name { ": " (name) }
            }
            p { a href={ "/products/" (id) } { "Everything about " (id) ", its queries included" } }
            p {
                (coverage.first_release) ". " (sound) " of 36 cells sound; "
                @if coverage.covered { "covered (TS1)." } @else { "not covered." }
                " TS2: " @if coverage.subsets.ts2 { "yes" } @else { "no" } "."
                " TS3 elevations: "
                @if coverage.subsets.ts3_elevations_cm.is_empty() { "none" } @else {
                    (coverage.subsets.ts3_elevations_cm.iter().map(|cm| format!("{cm} cm"))
                        .collect::<Vec<_>>().join(", "))
                }
                "."
            }
            div.scroll role="region" aria-label={ "Grid of " (id) " (scrolls sideways)" } tabindex="0" {
            table.grid {
                caption { "Model views of " (id) ": elevations in rows, rotations in columns" }
                thead {
                    tr {
                        th scope="col" { "Elevation" }
                        @for r in 0..12 { th scope="col" { (r * 30) "°" } }
                    }
                }
                tbody {
                    @for (e, row) in coverage.cells.iter().enumerate() {
                        tr {
                            th scope="row" { (Elevation::HEIGHTS_CM[e]) " cm" }
                            @for (r, state) in row.iter().enumerate() {
                                @let cell = files.get(&(id.clone(), e, r)).unwrap_or(&none);
                                @let text = cell_text(id, e, r);
                                td class=(state_class(*state)) {
                                    span.state { (state_words(*state)) }
                                    (file_links("view", &cell.views, &text))
                                    (file_links("mask", &cell.masks, &text))
                                }
                            }
                        }
                    }
                }
            }
            }
            @if !findings.is_empty() {
                table {
                    caption { "Findings for " (id) }
                    thead {
                        tr {
                            th scope="col" { "Severity" }
                            th scope="col" { "Code" }
                            th scope="col" { "Cell or file" }
                            th scope="col" { "Message" }
                        }
                    }
                    tbody {
                        @for finding in findings {
                            tr {
                                td class=(finding.severity.as_str()) data-label="Severity" { (finding.severity.as_str()) }
                                td data-label="Code" { code { (finding.code) } }
                                td data-label="Cell or file" { (finding_cell(finding)) }
                                td data-label="Message" { (finding.message) }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// `GET /coverage`: the grid of every product.
pub(super) async fn page(
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
) -> PageResult {
    let view = state.curation().short_snapshot().await?;
    let (report, models) = (&view.report, &view.models);
    let names: HashMap<String, &str> = models
        .products
        .iter()
        .map(|p| (p.product_id.to_string(), p.name.as_str()))
        .collect();
    let files = review::cell_files(&models.records);
    let mut by_product: BTreeMap<&str, Vec<&Finding>> = BTreeMap::new();
    for finding in &report.findings {
        if let Some(product) = finding.product_id.as_deref() {
            by_product.entry(product).or_default().push(finding);
        }
    }
    let counts = state_counts(report);
    let body = html! {
        h2 { "Summary" }
        p {
            (report.products) " products in the catalogue, " (report.covered)
            " covered (all 36 views sound). "
            "Cells: "
            (CellState::ALL.iter().zip(counts).map(|(s, n)| format!("{n} {}", state_words(*s)))
                .collect::<Vec<_>>().join(", "))
            "."
        }
        p {
            img.plot src="/coverage.svg" alt=(picture_alt(report));
        }
        @if !report.coverage.is_empty() {
            table {
                caption { "Products" }
                thead {
                    tr {
                        th scope="col" { "Product" }
                        th scope="col" { "Release" }
                        th scope="col" { "Sound cells" }
                        th scope="col" { "Covered" }
                        th scope="col" { "TS2" }
                        th scope="col" { "Findings" }
                    }
                }
                tbody {
                    @for product in &report.coverage {
                        @let id = &product.product_id;
                        tr {
                            th scope="row" { a href={ "#h-" (id) } { (id) } }
                            td data-label="Release" { (product.first_release) }
                            td.num data-label="Sound cells" {
                                (product.cells.iter().flatten().filter(|s| **s == CellState::Sound).count())
                                " of 36"
                            }
                            td data-label="Covered" { @if product.covered { "yes" } @else { "no" } }
                            td data-label="TS2" { @if product.subsets.ts2 { "yes" } @else { "no" } }
                            td.num data-label="Findings" { (by_product.get(id.as_str()).map_or(0, Vec::len)) }
                        }
                    }
                }
            }
        } @else {
            p { "The catalogue holds no products yet." }
        }
        @for product in &report.coverage {
            (product_section(
                product,
                names.get(&product.product_id).copied(),
                &files,
                by_product.get(product.product_id.as_str()).map_or(&[][..], Vec::as_slice),
            ))
        }
    };
    Ok(layout::ok(layout::page(
        Some(&viewer),
        Nav::Coverage,
        "SHORT coverage",
        body,
    )))
}

/// `GET /coverage.svg`: the coverage picture.
pub(super) async fn picture(
    MaintainerViewer(_viewer): MaintainerViewer,
    State(state): State<AppState>,
) -> PageResult {
    let view = state.curation().short_snapshot().await?;
    Ok(layout::svg(short::picture::coverage_svg(&view.report)))
}

/// Whether a recognised media type is served as itself; anything else goes out as bytes to
/// download, so that no contributed file is ever run by the browser as a page or a script.
fn served_as_is(media_type: &str) -> bool {
    (media_type.starts_with("image/") || media_type.starts_with("video/"))
        && !media_type.contains("svg")
}

/// `GET /files/{sha256}`: a stored blob, with the media type its bytes were recognised as.
pub(super) async fn file(
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    Path(sha): Path<String>,
) -> PageResult {
    let Ok(sha) = sha.parse::<Sha256>() else {
        return Err(PageError::bad_request(
            Some(&viewer),
            "A file is named by its SHA-256: 64 hexadecimal digits.",
        ));
    };
    let BlobFile {
        file,
        length: len,
        media_type,
    } = match review::open_blob(state.curation(), sha).await {
        Ok(Some(found)) => found,
        Ok(None) => {
            return Err(PageError::not_found(
                &viewer,
                format!("The store holds no file with SHA-256 {sha}."),
            ));
        }
        Err(e) => return Err(PageError::internal(format!("reading blob {sha}: {e}"))),
    };
    let media_type = media_type
        .filter(|t| served_as_is(t))
        .unwrap_or_else(|| "application/octet-stream".to_owned());
    let body = Body::from_stream(tokio_util::io::ReaderStream::new(
        tokio::fs::File::from_std(file),
    ));
    let mut response = (StatusCode::OK, body).into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_str(&media_type).map_err(PageError::internal)?,
    );
    headers.insert(header::CONTENT_LENGTH, HeaderValue::from(len));
    headers.insert(
        header::CONTENT_DISPOSITION,
        HeaderValue::from_static("inline"),
    );
    stored_content(headers);
    Ok(response)
}

/// The headers of a stored file or its preview: never sniffed, never run, and kept by the
/// signed-in browser only, unchanged for a day (a blob's bytes never change).
fn stored_content(headers: &mut axum::http::HeaderMap) {
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static("default-src 'none'; sandbox"),
    );
    headers.insert(
        header::CACHE_CONTROL,
        HeaderValue::from_static("private, max-age=86400, immutable"),
    );
}

/// The optional mask of a preview.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(default)]
pub(super) struct PreviewQuery {
    mask: Option<String>,
}

/// The address of a preview.
pub(super) fn preview_url(preview: Preview) -> String {
    match preview {
        Preview::Picture(sha) => format!("/thumbs/{sha}"),
        Preview::Masked { view, mask } => format!("/thumbs/{view}?mask={mask}"),
    }
}

/// `GET /thumbs/{sha256}[?mask={sha256}]`: a small JPEG preview of a stored picture (a model
/// view with its mask laid over it), made once and kept. A maintainer sees any; a volunteer
/// the studio's pictures and their own files, and nothing of another volunteer's (which they
/// are told does not exist, as for a picture the store lacks).
pub(super) async fn thumbnail(
    Viewer(viewer): Viewer,
    State(state): State<AppState>,
    Path(sha): Path<String>,
    axum::extract::Query(query): axum::extract::Query<PreviewQuery>,
) -> PageResult {
    let parse = |text: &str| {
        text.parse::<Sha256>().map_err(|_| {
            PageError::bad_request(
                Some(&viewer),
                "A file is named by its SHA-256: 64 hexadecimal digits.",
            )
        })
    };
    let picture = parse(&sha)?;
    let preview = match &query.mask {
        Some(mask) => Preview::Masked {
            view: picture,
            mask: parse(mask)?,
        },
        None => Preview::Picture(picture),
    };
    let allowed =
        curator_ops::contribute::may_preview(state.curation(), &(&viewer).into(), preview).await?;
    if !allowed {
        return Err(PageError::not_found(
            &viewer,
            format!("There is no preview of {sha} that you may see."),
        ));
    }
    let path = match thumbnails::thumbnail(state.reader(), preview).await {
        Ok(Some(path)) => path,
        Ok(None) => {
            return Err(PageError::not_found(
                &viewer,
                format!(
                    "There is no preview of {sha}: the store has no such picture, or it is not a picture (JPEG, PNG, HEIC or AVIF) that decodes."
                ),
            ));
        }
        Err(e) => return Err(PageError::internal(format!("preview of {sha}: {e}"))),
    };
    let bytes = tokio::fs::read(&path)
        .await
        .map_err(|e| PageError::internal(format!("reading {}: {e}", path.display())))?;
    let mut response = (StatusCode::OK, bytes).into_response();
    let headers = response.headers_mut();
    headers.insert(header::CONTENT_TYPE, HeaderValue::from_static("image/jpeg"));
    stored_content(headers);
    Ok(response)
}
