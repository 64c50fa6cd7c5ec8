//! `GET /api/v1/releases/{name}/exports/{benchmark}`: an export as a tar download.

use axum::body::Body;
use axum::extract::{Path as UrlPath, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use curator_ops::download::{self, DownloadError};
use curator_schema::{BenchmarkId, UnknownBenchmark};

use super::releases::release_error;
use crate::AppState;
use crate::error::{ApiError, ApiResult};

/// The export as an uncompressed tar of one folder, built once and kept for the next download
/// (releases never change).
pub(super) async fn download_export(
    State(state): State<AppState>,
    UrlPath((name, benchmark)): UrlPath<(String, String)>,
) -> ApiResult<Response> {
    let benchmark: BenchmarkId = benchmark
        .parse()
        .map_err(|e: UnknownBenchmark| ApiError::not_found("benchmark-not-found", e.to_string()))?;
    let tar = download::export_tar(state.curation(), &name, benchmark)
        .await
        .map_err(|error| match error {
            DownloadError::Prepare(error) => release_error(error),
            error => ApiError::internal(error),
        })?;
    let file = tokio::fs::File::from_std(tar.file);
    let body = Body::from_stream(tokio_util::io::ReaderStream::new(file));
    Ok((
        [
            (header::CONTENT_TYPE, "application/x-tar".to_string()),
            (header::CONTENT_LENGTH, tar.length.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{}.tar\"", tar.folder),
            ),
        ],
        body,
    )
        .into_response())
}
