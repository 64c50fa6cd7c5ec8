//! `/contributions` (maintainers): every contribution, filtered by state, kind, volunteer and
//! errors, sorted and paged; the filter is a plain GET form, so a filtered queue is a link.

use axum::extract::{Query, State};
use curator_ops::queue::{self, Order, Queue, QueueFilter};
use curator_schema::{ContributionKind, ReviewState, TokenInfo};
use maud::{Markup, html};
use serde::Deserialize;

use super::layout::{self, Nav, counted, kind_words};
use super::{MaintainerViewer, PageResult, format_time, query_escape};
use crate::AppState;

/// The filter form's fields as the address carries them.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct QueueQuery {
    state: String,
    kind: String,
    volunteer: String,
    errors: String,
    order: String,
    page: String,
}

impl QueueQuery {
    /// The filter it asks for; what does not parse is no filter.
    fn filter(&self) -> QueueFilter {
        QueueFilter {
            state: ReviewState::parse(&self.state),
            kind: ContributionKind::parse(&self.kind),
            volunteer: Some(self.volunteer.trim().to_owned()).filter(|v| !v.is_empty()),
            with_errors: self.errors == "1",
            order: if self.order == "newest" {
                Order::Newest
            } else {
                Order::Oldest
            },
            page: self.page.parse().unwrap_or(1),
        }
    }
}

/// The address of the queue under `filter` at `page`.
fn address(filter: &QueueFilter, page: usize) -> String {
    let mut parts = Vec::new();
    if let Some(state) = filter.state {
        parts.push(format!("state={}", state.as_str()));
    }
    if let Some(kind) = filter.kind {
        parts.push(format!("kind={}", kind.as_str()));
    }
    if let Some(volunteer) = &filter.volunteer {
        parts.push(format!("volunteer={}", query_escape(volunteer)));
    }
    if filter.with_errors {
        parts.push("errors=1".to_owned());
    }
    if filter.order == Order::Newest {
        parts.push("order=newest".to_owned());
    }
    parts.push(format!("page={page}"));
    format!("/contributions?{}", parts.join("&"))
}

/// `GET /contributions`.
pub(super) async fn page(
    MaintainerViewer(viewer): MaintainerViewer,
    State(state): State<AppState>,
    Query(query): Query<QueueQuery>,
) -> PageResult {
    let filter = query.filter();
    let queue = queue::queue(state.curation(), &filter).await?;
    Ok(layout::ok(render(&viewer, &filter, &queue)))
}

fn render(viewer: &TokenInfo, filter: &QueueFilter, queue: &Queue) -> Markup {
    let states = [
        ("", "any"),
        ("pending", "pending"),
        ("accepted", "accepted"),
        ("rejected", "rejected"),
    ];
    let kinds = [
        (None, "any"),
        (Some(ContributionKind::Queries), "queries"),
        (Some(ContributionKind::ModelViews), "model views"),
        (Some(ContributionKind::Journey), "journey"),
    ];
    let state_now = filter.state.map_or("", ReviewState::as_str);
    let body = html! {
        form.filters method="get" action="/contributions" {
            div {
                label for="state" { "State" }
                select id="state" name="state" {
                    @for (value, words) in states {
                        option value=(value) selected[state_now == value] { (words) }
                    }
                }
            }
            div {
                label for="kind" { "Kind" }
                select id="kind" name="kind" {
                    @for (kind, words) in kinds {
                        option value=(kind.map_or("", ContributionKind::as_str)) selected[filter.kind == kind] { (words) }
                    }
                }
            }
            div {
                label for="volunteer" { "Volunteer" }
                select id="volunteer" name="volunteer" {
                    option value="" selected[filter.volunteer.is_none()] { "anyone" }
                    @for v in &queue.volunteers {
                        option value=(v) selected[filter.volunteer.as_ref() == Some(v)] { (v) }
                    }
                }
            }
            div {
                label for="order" { "Order" }
                select id="order" name="order" {
                    option value="oldest" selected[filter.order == Order::Oldest] { "longest waiting first" }
                    option value="newest" selected[filter.order == Order::Newest] { "newest first" }
                }
            }
            div.check {
                input type="checkbox" id="errors" name="errors" value="1" checked[filter.with_errors];
                label for="errors" { "Only with errors" }
            }
            div { button type="submit" { "Show" } }
        }
        p role="status" {
            (counted(queue.matching, "contribution matches", "contributions match"))
            @if queue.pages > 1 { "; page " (queue.page) " of " (queue.pages) }
            "."
        }
        @if queue.entries.is_empty() {
            p { "Nothing to show with this filter." }
        } @else {
            ul.cards {
                @for e in &queue.entries {
                    @let c = &e.contribution;
                    li {
                        a href={ "/review/" (c.contribution_id) } { strong { "Contribution " (c.contribution_id) } }
                        " · " (kind_words(c.kind)) " · " strong { (c.state.as_str()) }
                        p { (c.summary) }
                        p.hint {
                            (c.volunteer.as_deref().unwrap_or("no volunteer")) " · sent " (format_time(c.created_unix_ns))
                            @if let Some(by) = &c.decided_by { " · decided by " (by) }
                            @if let Some(reason) = &c.reason { ": " (reason) }
                        }
                        @if e.errors + e.warnings > 0 {
                            p {
                                @if e.errors > 0 { span.error { (counted(e.errors, "error", "errors")) } }
                                @if e.errors > 0 && e.warnings > 0 { ", " }
                                @if e.warnings > 0 { span.warning { (counted(e.warnings, "warning", "warnings")) } }
                            }
                        }
                    }
                }
            }
        }
        @if queue.pages > 1 {
            nav aria-label="Pages" {
                ul.pager {
                    @if queue.page > 1 {
                        li { a href=(address(filter, queue.page - 1)) rel="prev" { "Previous page" } }
                    }
                    @if queue.page < queue.pages {
                        li { a href=(address(filter, queue.page + 1)) rel="next" { "Next page" } }
                    }
                }
            }
        }
    };
    layout::page(Some(viewer), Nav::Contributions, "Contributions", body)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_filtered_queue_is_an_address() {
        let query = QueueQuery {
            state: "pending".into(),
            kind: "model_views".into(),
            volunteer: "v 01".into(),
            errors: "1".into(),
            order: "newest".into(),
            page: "2".into(),
        };
        let filter = query.filter();
        assert_eq!(filter.state, Some(ReviewState::Pending));
        assert_eq!(filter.kind, Some(ContributionKind::ModelViews));
        assert_eq!(
            address(&filter, 3),
            "/contributions?state=pending&kind=model_views&volunteer=v%2001&errors=1&order=newest&page=3"
        );
        let none = QueueQuery::default().filter();
        assert_eq!(
            none,
            QueueFilter {
                page: 1,
                ..QueueFilter::default()
            }
        );
    }
}
