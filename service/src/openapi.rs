//! The OpenAPI 3.1 document of the API, served at `/api/v1/openapi.json`. Written by hand next
//! to the handlers it describes; a test checks that every route of the router is in it.

use curator_schema::{BenchmarkId, Dataset};
use serde_json::{Value, json};

fn error_response(description: &str) -> Value {
    json!({
        "description": description,
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}
    })
}

fn json_response(description: &str, schema: Value) -> Value {
    json!({"description": description, "content": {"application/json": {"schema": schema}}})
}

fn json_body(schema: Value) -> Value {
    json!({"required": true, "content": {"application/json": {"schema": schema}}})
}

fn reference(name: &str) -> Value {
    json!({"$ref": format!("#/components/schemas/{name}")})
}

fn path_param(name: &str, description: &str) -> Value {
    json!({"name": name, "in": "path", "required": true, "description": description,
           "schema": {"type": "string"}})
}

fn tus_header(name: &str, description: &str, required: bool) -> Value {
    json!({"name": name, "in": "header", "required": required, "description": description,
           "schema": {"type": "string"}})
}

/// The document.
fn unauthorized() -> Value {
    error_response("no token, or a token that is unknown or revoked")
}

fn forbidden() -> Value {
    error_response("the token's role may not do this")
}

fn not_found() -> Value {
    error_response("no such resource visible to this caller")
}

fn release_name() -> Value {
    path_param(
        "name",
        &format!("a release name such as {}-1.0.0", Dataset::Rsm),
    )
}

/// The bodies the paths refer to.
fn schemas() -> Value {
    json!({
        "ConsentForm": {
            "type": "object",
            "required": ["dataset", "version", "sha256", "added_by", "added_unix_ns"],
            "properties": {
                "dataset": {"enum": datasets()},
                "version": {"type": "string"},
                "sha256": reference("Sha256"),
                "added_by": {"type": "string"},
                "added_unix_ns": {"type": "integer"}
            }
        },
        "Invitation": {
            "type": "object",
            "required": ["invitation_id", "dataset", "max_uses", "uses", "state", "created_by",
                         "created_unix_ns", "expires_unix_ns", "revoked_unix_ns"],
            "properties": {
                "invitation_id": {"type": "integer"},
                "dataset": {"enum": datasets()},
                "max_uses": {"type": "integer"},
                "uses": {"type": "integer"},
                "state": {"enum": ["open", "expired", "used-up", "revoked"]},
                "created_by": {"type": "string"},
                "created_unix_ns": {"type": "integer"},
                "expires_unix_ns": {"type": "integer"},
                "revoked_unix_ns": {"type": ["integer", "null"]}
            }
        },
        "Error": {
            "type": "object", "required": ["error"],
            "properties": {"error": {"type": "object", "required": ["code", "message"],
                "properties": {"code": {"type": "string"}, "message": {"type": "string"}}}}
        },
        "Sha256": {"type": "string", "pattern": "^[0-9a-f]{64}$"},
        "Contribution": {
            "type": "object",
            "properties": {
                "id": {"type": "integer"},
                "kind": {"enum": ["journey", "queries", "model_views"]},
                "subject": {"type": "string"},
                "state": {"enum": ["pending", "accepted", "rejected"]},
                "volunteer": {"type": ["string", "null"]},
                "consent": {"type": ["string", "null"]},
                "consent_required": {"type": "boolean"},
                "reason": {"type": ["string", "null"]},
                "decided_by": {"type": ["string", "null"]},
                "summary": {"type": "string"},
                "counts": {"type": "object"}
            }
        },
        "FileVerdict": {
            "type": "object", "required": ["path", "sha256", "verdict"],
            "properties": {
                "path": {"type": "string"},
                "sha256": reference("Sha256"),
                "verdict": {"enum": ["accepted", "duplicate", "rejected", "ignored"]},
                "reason": {"type": "string"}
            }
        },
        "Submission": {
            "type": "object", "required": ["kind", "files"],
            "properties": {
                "kind": {"enum": ["journey", "queries", "model_views"]},
                "files": {"type": "array", "items": {
                    "type": "object", "required": ["path", "sha256"],
                    "properties": {
                        "path": {"type": "string", "description": "relative path in the SPEC §4 layout: journey.toml, wheel.csv, video.mp4 for a journey; <volunteer>/<sighted|blindfolded>/prdNNN/<file> and <volunteer>/volunteer.toml for queries; prdNNN/prdNNN_eE_rRR.jpg and masks for model views"},
                        "sha256": reference("Sha256")
                    }
                }}
            }
        },
        "SubmissionResult": {
            "type": "object",
            "properties": {
                "contribution": {"oneOf": [reference("Contribution"), {"type": "null"}]},
                "contributions": {"type": "array", "items": reference("Contribution")},
                "files": {"type": "array", "items": reference("FileVerdict")},
                "accepted": {"type": "integer"},
                "duplicates": {"type": "integer"},
                "rejected": {"type": "integer"},
                "ignored": {"type": "integer"},
                "findings": {"type": "array", "items": {"type": "object"}}
            }
        },
        "Release": {
            "type": "object",
            "properties": {
                "release_id": {"type": "integer"},
                "dataset": {"enum": datasets()},
                "version": {"type": "string"},
                "name": {"type": "string"},
                "parent": {"type": ["string", "null"]},
                "manifest_sha256": reference("Sha256"),
                "records": {"type": "integer"},
                "notes": {"type": "string"},
                "created_by": {"type": "string"},
                "created_unix_ns": {"type": "integer"}
            }
        }
    })
}

/// Health, this document, the caller, tokens, consent forms, invitations and missing contents.
fn account_paths() -> Value {
    json!({
        "/healthz": {"get": {"summary": "Liveness", "security": [],
            "responses": {"200": {"description": "the process answers"}}}},
        "/readyz": {"get": {"summary": "Readiness: database and uploads folder", "security": [],
            "responses": {"200": {"description": "ready"}, "503": {"description": "not ready"}}}},
        "/api/v1/openapi.json": {"get": {"summary": "This document", "security": [],
            "responses": {"200": {"description": "OpenAPI 3.1"}}}},
        "/api/v1/me": {"get": {"summary": "Who the token is: its name (a volunteer's pseudonym) and role",
            "responses": {"200": json_response("the caller", json!({"type": "object",
                "properties": {"name": {"type": "string"}, "role": {"enum": ["volunteer", "maintainer"]}}})),
                "401": unauthorized()}}},
        "/api/v1/tokens": {
            "get": {"summary": "Tokens' names, roles and states, never a token (maintainers)",
                "responses": {"200": json_response("the tokens", json!({"type": "object"})),
                    "401": unauthorized(), "403": forbidden()}},
            "post": {"summary": "Enrol a volunteer or maintainer (maintainers); the token is in this answer only",
                "requestBody": json_body(json!({"type": "object", "required": ["name", "role"],
                    "properties": {"name": {"type": "string", "pattern": "^[A-Za-z0-9._-]{1,64}$"},
                        "role": {"enum": ["volunteer", "maintainer"]}}})),
                "responses": {"201": json_response("the new token", json!({"type": "object",
                    "properties": {"token": {"type": "string"}, "name": {"type": "string"}, "role": {"type": "string"}}})),
                    "400": error_response("invalid-token-name, invalid-role"),
                    "401": unauthorized(), "403": forbidden(),
                    "409": error_response("token-name-taken")}}
        },
        "/api/v1/tokens/{name}": {"parameters": [path_param("name", "the token's name")],
            "delete": {"summary": "Revoke a token at once (maintainers)",
                "responses": {"200": json_response("the revoked token's record", json!({"type": "object"})),
                    "401": unauthorized(), "403": forbidden(), "404": not_found()}}},
        "/api/v1/consent-forms": {
            "get": {"summary": "Consent forms' datasets, versions and SHA-256 (maintainers)",
                "responses": {"200": json_response("the forms", json!({"type": "object",
                    "properties": {"forms": {"type": "array", "items": reference("ConsentForm")}}})),
                    "401": unauthorized(), "403": forbidden()}},
            "post": {"summary": "Add a version of a dataset's consent form, in Markdown (maintainers); the join page shows the newest",
                "requestBody": json_body(json!({"type": "object", "required": ["dataset", "version", "body"],
                    "properties": {"dataset": {"enum": datasets()},
                        "version": {"type": "string", "pattern": "^[A-Za-z0-9._-]{1,64}$"},
                        "body": {"type": "string", "description": "the form in Markdown; raw HTML is shown as text"}}})),
                "responses": {"201": json_response("the form", reference("ConsentForm")),
                    "400": error_response("invalid-json, invalid-dataset, invalid-consent-form"),
                    "401": unauthorized(), "403": forbidden(),
                    "409": error_response("consent-version-taken")}}
        },
        "/api/v1/invitations": {
            "get": {"summary": "Invitations with their uses and state, never a code (maintainers)",
                "responses": {"200": json_response("the invitations", json!({"type": "object",
                    "properties": {"invitations": {"type": "array", "items": reference("Invitation")}}})),
                    "401": unauthorized(), "403": forbidden()}},
            "post": {"summary": "Invite volunteers to a dataset (maintainers); the link /join/<code> is in this answer only",
                "requestBody": json_body(json!({"type": "object", "required": ["dataset"],
                    "properties": {"dataset": {"enum": datasets()},
                        "uses": {"type": "integer", "minimum": 1, "maximum": curator_ops::invitations::MAX_USES, "default": 1},
                        "expires": {"type": "string", "pattern": "^[0-9]+[mhd]$", "default": "7d",
                            "description": "how long it stays open: minutes, hours or days, at most 365d"}}})),
                "responses": {"201": json_response("the invitation and its link", json!({"type": "object",
                    "required": ["invitation", "link"],
                    "properties": {"invitation": reference("Invitation"),
                        "link": {"type": "string", "description": "/join/<code>, relative to the service"}}})),
                    "400": error_response("invalid-json, invalid-dataset, invalid-uses, invalid-expiry"),
                    "401": unauthorized(), "403": forbidden()}}
        },
        "/api/v1/invitations/{id}": {"parameters": [path_param("id", "the invitation's id")],
            "delete": {"summary": "Revoke an invitation at once (maintainers)",
                "responses": {"200": json_response("the revoked invitation", reference("Invitation")),
                    "401": unauthorized(), "403": forbidden(),
                    "404": error_response("invitation-not-found")}}},
        "/api/v1/blobs/missing": {"post": {
            "summary": "Which contents the server lacks (and unfinished uploads of them to resume)",
            "requestBody": json_body(json!({"type": "object", "required": ["sha256"],
                "properties": {"sha256": {"type": "array", "items": reference("Sha256")}}})),
            "responses": {
                "200": json_response("contents neither stored nor uploaded by this caller", json!({
                    "type": "object", "properties": {"missing": {"type": "array", "items": {
                        "type": "object", "properties": {
                            "sha256": reference("Sha256"),
                            "upload": {"type": ["string", "null"], "description": "an unfinished upload of this content by the caller"},
                            "offset": {"type": ["integer", "null"]}}}}}})),
                "400": error_response("malformed request (invalid-json, invalid-sha256)"),
                "401": unauthorized()
            }}}
    })
}

/// The tus endpoints.
fn upload_paths() -> Value {
    let tus_resumable = tus_header("Tus-Resumable", "always 1.0.0", true);
    let upload_id = path_param("id", "the upload's id, from the Location of its creation");
    json!({
        "/api/v1/uploads": {
            "options": {"summary": "tus capabilities", "security": [],
                "responses": {"204": {"description": "Tus-Version, Tus-Extension, Tus-Max-Size, Tus-Checksum-Algorithm"}}},
            "post": {"summary": "tus creation (with optional creation-with-upload body)",
                "parameters": [tus_resumable.clone(),
                    tus_header("Upload-Length", "the whole file's size in bytes", true),
                    tus_header("Upload-Metadata", "filename and sha256 (hex), each base64", false)],
                "responses": {
                    "201": {"description": "created; Location is the upload's URL, Upload-Offset its offset, Upload-Expires when it expires unless written to"},
                    "400": error_response("bad headers"),
                    "401": unauthorized(),
                    "412": error_response("wrong Tus-Resumable"),
                    "413": error_response("over the server's max_upload_bytes (upload-too-large)"),
                    "429": error_response("too many uploads in progress for this token"),
                    "460": error_response("checksum-mismatch")
                }}
        },
        "/api/v1/uploads/{id}": {
            "parameters": [upload_id],
            "head": {"summary": "tus offset", "parameters": [tus_resumable.clone()],
                "responses": {"200": {"description": "Upload-Offset, Upload-Length and Upload-Expires"},
                    "404": {"description": "no such upload of this caller"}}},
            "patch": {"summary": "tus: append bytes at Upload-Offset; 204 means they are durable",
                "parameters": [tus_resumable.clone(),
                    tus_header("Upload-Offset", "the offset the body starts at", true),
                    tus_header("Upload-Checksum", "sha256 <base64 digest of this body>", false)],
                "requestBody": {"required": true, "content": {"application/offset+octet-stream": {"schema": {"type": "string", "format": "binary"}}}},
                "responses": {
                    "204": {"description": "appended and synced; Upload-Offset is the new offset, Upload-Expires the new expiry"},
                    "404": not_found(),
                    "409": error_response("offset-mismatch, or the upload is complete"),
                    "413": error_response("beyond Upload-Length"),
                    "415": error_response("wrong Content-Type"),
                    "423": error_response("another PATCH is in progress"),
                    "429": error_response("too many uploads in progress for this token"),
                    "460": error_response("checksum-mismatch: this PATCH's bytes, or the whole upload against the declared sha256")
                }},
            "delete": {"summary": "tus termination", "parameters": [tus_resumable],
                "responses": {"204": {"description": "removed"}, "404": not_found()}}
        }
    })
}

/// Contributions and their review.
fn contribution_paths() -> Value {
    let contribution_id = path_param("id", "the contribution's id");
    json!({
        "/api/v1/contributions": {
            "get": {"summary": "Contributions: all for a maintainer, their own for a volunteer",
                "parameters": [{"name": "state", "in": "query", "required": false,
                    "schema": {"enum": ["pending", "accepted", "rejected", "all"]}}],
                "responses": {"200": json_response("the contributions", json!({"type": "object",
                    "properties": {"contributions": {"type": "array", "items": reference("Contribution")}}})),
                    "401": unauthorized()}},
            "post": {"summary": "Submit a journey, a query batch or a model-view set from uploaded contents",
                "requestBody": json_body(reference("Submission")),
                "responses": {
                    "201": json_response("new records stored; a verdict per file", reference("SubmissionResult")),
                    "200": json_response("nothing new (all duplicate or rejected); a verdict per file", reference("SubmissionResult")),
                    "400": error_response("invalid-json, invalid-kind, invalid-path, invalid-sha256, no-files"),
                    "401": unauthorized(),
                    "403": error_response("the token's role may not submit this, or consent-withdrawn: the volunteer withdrew their consent"),
                    "409": error_response("no-catalogue"),
                    "422": error_response("blob-missing, upload-incomplete, invalid-manifest"),
                    "429": error_response("submission-quota: over max_submissions_per_hour for this token; Retry-After says when to send again")
                }}
        },
        "/api/v1/contributions/{id}": {"parameters": [contribution_id.clone()],
            "get": {"summary": "One contribution (with its journey's alignment findings)",
                "responses": {"200": json_response("the contribution", json!({"type": "object"})),
                    "401": unauthorized(), "404": not_found()}}},
        "/api/v1/contributions/{id}/accept": {"parameters": [contribution_id.clone()],
            "post": {"summary": "Accept (maintainers), without the files `leave_out` names",
                "requestBody": {"required": false, "content": {"application/json": {"schema": {
                    "type": "object", "properties": {"reason": {"type": "string"},
                        "leave_out": {"type": "array", "items": {"type": "string"},
                            "description": "paths of the contribution's files to leave out"}}}}}},
                "responses": {"200": json_response("the decided contribution", json!({"type": "object"})),
                    "401": unauthorized(), "403": forbidden(), "404": not_found(),
                    "422": error_response("not-a-file")}}},
        "/api/v1/contributions/{id}/reject": {"parameters": [contribution_id],
            "post": {"summary": "Reject with a reason (maintainers)",
                "requestBody": json_body(json!({"type": "object", "required": ["reason"],
                    "properties": {"reason": {"type": "string"}}})),
                "responses": {"200": json_response("the decided contribution", json!({"type": "object"})),
                    "401": unauthorized(), "403": forbidden(), "404": not_found(),
                    "422": error_response("reason-required")}}}
    })
}

/// Releases, diffs and export downloads.
fn release_paths() -> Value {
    json!({
        "/api/v1/releases": {
            "get": {"summary": "Published releases (public)", "security": [],
                "responses": {"200": json_response("the releases", json!({"type": "object",
                    "properties": {"releases": {"type": "array", "items": reference("Release")}}}))}},
            "post": {"summary": "Create a release (maintainers), as `curator release create`",
                "requestBody": json_body(json!({"type": "object", "required": ["dataset", "version", "notes"],
                    "properties": {"dataset": {"enum": datasets()}, "version": {"type": "string", "pattern": "^[0-9]+\\.[0-9]+\\.[0-9]+$"},
                        "notes": {"type": "string"}, "license": {"type": "string"}, "citation": {"type": "string"},
                        "allow_findings": {"type": "array", "items": {"type": "string"}}}})),
                "responses": {"201": json_response("the release", json!({"type": "object"})),
                    "400": error_response("invalid-json, invalid-dataset, invalid-version"),
                    "401": unauthorized(), "403": forbidden(),
                    "409": error_response("release-exists"),
                    "422": error_response("release-refused: blocking findings, nothing to release")}}
        },
        "/api/v1/releases/{name}": {"parameters": [release_name()],
            "get": {"summary": "One release (public)", "security": [],
                "responses": {"200": json_response("the release", json!({"type": "object"})),
                    "404": not_found()}}},
        "/api/v1/releases/{name}/diff/{other}": {"parameters": [release_name(),
                path_param("other", "the release compared against")],
            "get": {"summary": "What changed between two releases (public)", "security": [],
                "responses": {"200": json_response("the diff", json!({"type": "object"})),
                    "404": not_found(), "422": error_response("not-comparable")}}},
        "/api/v1/releases/{name}/exports/{benchmark}": {"parameters": [release_name(),
                path_param("benchmark", &format!("a benchmark name such as {}", BenchmarkId::RsmLoo)),
                {"name": "rendition", "in": "query", "required": false,
                 "description": "RSM: the frames' size, WxH or native (default 208x117, the \
                     stored frames); published renditions 1920x1080 1280x720 1024x576 640x360 \
                     416x234 208x117",
                 "schema": {"type": "string"}}],
            "get": {"summary": "Download an export as a tar of one folder (public)", "security": [],
                "responses": {"200": {"description": "the export", "content": {"application/x-tar": {"schema": {"type": "string", "format": "binary"}}}},
                    "400": error_response("bad-rendition"),
                    "404": not_found(), "422": error_response("benchmark-not-available")}}}
    })
}

/// The document.
pub fn document() -> Value {
    let mut paths = serde_json::Map::new();
    for part in [
        account_paths(),
        upload_paths(),
        contribution_paths(),
        release_paths(),
    ] {
        if let Value::Object(part) = part {
            paths.extend(part);
        }
    }
    json!({
        "openapi": "3.1.0",
        "info": {
            "title": "curator",
            "version": env!("CARGO_PKG_VERSION"),
            "description": "The curation service of the RSM and SHORT benchmarks: resumable uploads (tus 1.0), contributions and their review, releases, diffs and export downloads. Every request except the public release reads sends `Authorization: Bearer <token>` (`curator token create`). Errors are `{\"error\": {\"code\", \"message\"}}` with a stable code."
        },
        "components": {
            "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer"}},
            "schemas": schemas()
        },
        "security": [{"bearer": []}],
        "paths": paths
    })
}

/// The dataset names, as the API spells them.
fn datasets() -> Vec<&'static str> {
    Dataset::ALL.iter().map(|d| d.as_str()).collect()
}
