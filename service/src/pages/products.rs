//! `/products/{id}` (maintainers): one product's 36-cell grid with its files and findings, and
//! its queries by group, counted against the published smallest number per product, each with
//! its preview and findings.

use axum::extract::{Path, State};
use curator_ops::evidence;
use curator_ops::review;
use maud::html;

use super::layout::{self, Nav, counted};
use super::{MaintainerViewer, PageError, PageResult};
use crate::AppState;

/// `GET /products/{id}`.
pub(super) async fn page(
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> PageResult {
    let view = evidence::product(state.curation(), &id)
        .await?
        .ok_or_else(|| {
            PageError::not_found(&viewer, format!("The catalogue has no product {id}."))
        })?;
    let snapshot = state.curation().short_snapshot().await?;
    let files = review::cell_files(&snapshot.models.records);
    let findings: Vec<_> = view.findings.iter().collect();
    let name = view.product.name.as_str();
    let body = html! {
        p {
            (view.product.first_release.as_str()) ". "
            a href="/coverage" { "Every product's grid" } "."
        }
        @match &view.coverage {
            Some(coverage) => { (super::coverage::product_section(coverage, Some(name), &files, &findings)) }
            None => { p { "No model view of " (id) " is stored." } }
        }
        h2 { "Queries" }
        ul {
            @for (group, images, published) in &view.groups {
                li {
                    strong { (group) } ": " (counted(usize::try_from(*images).unwrap_or(usize::MAX), "image", "images"))
                    " (the published SHORT-30 products have at least " (published) ")"
                }
            }
        }
        @if view.tiles.is_empty() {
            p { "No query of " (id) " is stored." }
        } @else {
            p {
                (counted(view.queries, "query file is", "query files are")) " stored"
                @if view.tiles.len() < view.queries { "; the first " (view.tiles.len()) " are shown" }
                "."
            }
            ul.tiles {
                @for tile in &view.tiles {
                    (super::review::file_tile(tile))
                }
            }
        }
    };
    Ok(layout::ok(layout::page(
        Some(&viewer),
        Nav::Coverage,
        &format!("Product {id}"),
        body,
    )))
}
