//! Server-rendered pages (no JavaScript needed).

use axum::Router;

use crate::AppState;

/// The pages' routes.
pub fn router() -> Router<AppState> {
    Router::new()
}
