//! `GET /api/v1/releases/{name}/exports/{benchmark}`: an export as a tar download.

use axum::body::Body;
use axum::extract::{Path as UrlPath, Query, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use curator_ops::download::{self, DownloadError};
use curator_schema::{BenchmarkId, FrameRendition, UnknownBenchmark};
use serde::Deserialize;

use super::releases::release_error;
use crate::AppState;
use crate::error::{ApiError, ApiResult};

/// `?rendition=WxH|native`: RSM frames at another size than the stored 208×117.
#[derive(Debug, Deserialize)]
pub(super) struct ExportQuery {
    rendition: Option<String>,
}

/// The export as an uncompressed tar of one folder, built once and kept for the next download
/// (releases never change).
pub(super) async fn download_export(
    State(state): State<AppState>,
    UrlPath((name, benchmark)): UrlPath<(String, String)>,
    Query(query): Query<ExportQuery>,
) -> ApiResult<Response> {
    let benchmark: BenchmarkId = benchmark
        .parse()
        .map_err(|e: UnknownBenchmark| ApiError::not_found("benchmark-not-found", e.to_string()))?;
    let rendition = query
        .rendition
        .map(|r| r.parse::<FrameRendition>())
        .transpose()
        .map_err(|e| ApiError::bad_request("bad-rendition", format!("rendition: {e}")))?;
    let tar = download::export_tar(state.curation(), &name, benchmark, rendition)
        .await
        .map_err(|error| match error {
            DownloadError::Prepare(error) => release_error(error),
            DownloadError::RenditionUnavailable(message) => {
                ApiError::unprocessable("rendition-not-available", message)
            }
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
