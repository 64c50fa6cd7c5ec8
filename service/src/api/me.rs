//! `GET /api/v1/me`.

use axum::Json;
use serde_json::Value;

use super::render;
use crate::auth::Caller;
use crate::error::ApiResult;

/// Who the token is, so a client can stop before uploading what its role may not submit.
pub(super) async fn me(caller: Caller) -> ApiResult<Json<Value>> {
    render(&curator_ops::wire::Me {
        name: caller.0.name,
        role: caller.0.role.as_str().to_string(),
    })
}
