//! The service over HTTP: bad input of every kind answered with its 4xx and code and leaving no
//! trace in the store; roles; the public release endpoints; a load of 20 concurrent volunteers.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::{Duration, Instant};

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use reqwest::StatusCode;
use reqwest::blocking::{Client, RequestBuilder, Response};
use serde_json::{Value, json};
use sha2::Digest;

use super::server::{Server, client, token};
use super::support::{curator, run_expecting, stdout, store_with_products};

pub(super) fn hex(bytes: &[u8]) -> String {
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

pub(super) fn b64(text: &str) -> String {
    BASE64.encode(text)
}

pub(super) fn tus(builder: RequestBuilder, token: &str) -> RequestBuilder {
    builder.bearer_auth(token).header("Tus-Resumable", "1.0.0")
}

fn header(response: &Response, name: &str) -> String {
    response
        .headers()
        .get(name)
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string()
}

/// Checks an error answer: its status, its code, and that it leaks no server detail.
#[track_caller]
fn expect_error(response: Response, status: u16, code: &str, store: &Path) -> String {
    assert_eq!(response.status().as_u16(), status, "status for {code}");
    let body: Value = response.json().expect("a JSON error body");
    assert_eq!(body["error"]["code"], code, "{body}");
    let message = body["error"]["message"].as_str().unwrap().to_string();
    assert!(!message.is_empty());
    for leak in [
        store.to_str().unwrap(),
        "SELECT",
        "sqlx",
        "panicked",
        "/tmp/",
    ] {
        assert!(
            !message.contains(leak),
            "the message leaks {leak:?}: {message}"
        );
    }
    message
}

/// Creates an upload of `length` bytes declared as `sha256`; returns its URL.
fn create_upload(
    http: &Client,
    server: &Server,
    token: &str,
    length: usize,
    sha256: &str,
) -> String {
    let response = tus(http.post(format!("{}/api/v1/uploads", server.url)), token)
        .header("Upload-Length", length.to_string())
        .header(
            "Upload-Metadata",
            format!("filename {},sha256 {}", b64("x.jpg"), b64(sha256)),
        )
        .send()
        .unwrap();
    assert_eq!(response.status(), StatusCode::CREATED);
    format!("{}{}", server.url, header(&response, "location"))
}

/// POSTs `body` as JSON with `token`.
fn post_json(http: &Client, url: impl reqwest::IntoUrl, token: &str, body: &Value) -> Response {
    http.post(url).bearer_auth(token).json(body).send().unwrap()
}

fn patch(
    http: &Client,
    url: &str,
    token: &str,
    offset: usize,
    body: &[u8],
    checksum: Option<&[u8]>,
) -> Response {
    let mut request = tus(http.patch(url), token)
        .header("Content-Type", "application/offset+octet-stream")
        .header("Upload-Offset", offset.to_string());
    if let Some(sum) = checksum {
        request = request.header(
            "Upload-Checksum",
            format!("sha256 {}", BASE64.encode(sha2::Sha256::digest(sum))),
        );
    }
    request.body(body.to_vec()).send().unwrap()
}

/// What of a store a failed request could have touched: blob files, records, contributions,
/// staged files and uploads.
fn trace(store: &Path) -> (BTreeSet<String>, String, String, usize, usize) {
    let blobs = super::support::files_under(&store.join("blobs"))
        .into_iter()
        .map(|p| p.display().to_string())
        .collect();
    let records = stdout(&run_expecting(
        curator(store).args(["list", "assets", "--json"]),
        0,
    ));
    let contributions = stdout(&run_expecting(
        curator(store).args(["review", "list", "--json"]),
        0,
    ));
    let staged = super::support::staging_files(store);
    let uploads = std::fs::read_dir(store.join("uploads")).map_or(0, |d| d.count());
    (blobs, records, contributions, staged, uploads)
}

#[test]
fn bad_input_gets_its_4xx_and_leaves_no_trace() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1, 2]);
    let volunteer = token(&store, "volunteer", "v01");
    let maintainer = token(&store, "maintainer", "boss");
    let server = Server::start(&store, &["--max-upload-bytes", "100000"]);
    let http = client();
    let before = trace(&store);
    let photo = curator_testdata::jpeg_with_exif(320, 240, 7, 80, None);
    let sha = hex(&photo);

    // No token, a wrong token.
    let response = http
        .get(format!("{}/api/v1/contributions", server.url))
        .send()
        .unwrap();
    expect_error(response, 401, "unauthenticated", &store);
    let response = http
        .get(format!("{}/api/v1/contributions", server.url))
        .bearer_auth("cur_0000")
        .send()
        .unwrap();
    expect_error(response, 401, "invalid-token", &store);

    // A wrong per-PATCH checksum: 460, and the bytes are dropped.
    let url = create_upload(&http, &server, &volunteer, photo.len(), &sha);
    let response = patch(&http, &url, &volunteer, 0, &photo, Some(b"something else"));
    expect_error(response, 460, "checksum-mismatch", &store);
    let head = tus(http.head(&url), &volunteer).send().unwrap();
    assert_eq!(head.status(), StatusCode::OK);
    assert_eq!(header(&head, "upload-offset"), "0");
    // A wrong offset: 409.
    let response = patch(&http, &url, &volunteer, 5, &photo[..10], None);
    expect_error(response, 409, "offset-mismatch", &store);
    // Content other than declared: 460 at the last byte, and the upload is gone.
    let other = curator_testdata::jpeg_with_exif(320, 240, 8, 80, None);
    let url2 = create_upload(&http, &server, &volunteer, other.len(), &sha);
    let response = patch(&http, &url2, &volunteer, 0, &other, Some(&other));
    expect_error(response, 460, "checksum-mismatch", &store);
    let head = tus(http.head(&url2), &volunteer).send().unwrap();
    assert_eq!(head.status(), StatusCode::NOT_FOUND);

    // Over the size limit: 413.
    let response = tus(
        http.post(format!("{}/api/v1/uploads", server.url)),
        &volunteer,
    )
    .header("Upload-Length", "100001")
    .send()
    .unwrap();
    expect_error(response, 413, "upload-too-large", &store);
    // Past the declared length: 413.
    let response = patch(
        &http,
        &url,
        &volunteer,
        0,
        &[photo.clone(), vec![0; 10]].concat(),
        None,
    );
    expect_error(response, 413, "beyond-upload-length", &store);
    // Another volunteer's upload does not exist for them.
    let response = tus(http.head(&url), &maintainer).send().unwrap();
    assert_eq!(response.status(), StatusCode::NOT_FOUND);

    // A truncated upload submitted as if complete: 422 upload-incomplete.
    let response = patch(
        &http,
        &url,
        &volunteer,
        0,
        &photo[..photo.len() / 2],
        Some(&photo[..photo.len() / 2]),
    );
    assert_eq!(response.status(), StatusCode::NO_CONTENT);
    assert_eq!(
        header(&response, "upload-offset"),
        (photo.len() / 2).to_string()
    );
    let submission = |path: &str, sha: &str| json!({"kind": "queries", "files": [{"path": path, "sha256": sha}]});
    let contributions = format!("{}/api/v1/contributions", server.url);
    let response = post_json(
        &http,
        &contributions,
        &volunteer,
        &submission("v01/sighted/prd001/a.jpg", &sha),
    );
    let message = expect_error(response, 422, "upload-incomplete", &store);
    assert!(message.contains("v01/sighted/prd001/a.jpg"), "{message}");
    // A manifest naming content the server does not have: 422 blob-missing.
    let response = http
        .post(&contributions)
        .bearer_auth(&volunteer)
        .json(&submission(
            "v01/sighted/prd001/b.jpg",
            &hex(b"never uploaded"),
        ))
        .send()
        .unwrap();
    let message = expect_error(response, 422, "blob-missing", &store);
    assert!(message.contains("b.jpg"), "{message}");
    // Malformed JSON, an unknown field, a wrong content type: 400 / 415.
    let response = http
        .post(&contributions)
        .bearer_auth(&volunteer)
        .header("Content-Type", "application/json")
        .body("{\"kind\": \"queries\", \"files\": [")
        .send()
        .unwrap();
    expect_error(response, 400, "invalid-json", &store);
    let response = post_json(
        &http,
        &contributions,
        &volunteer,
        &json!({"kind": "queries", "files": [], "extra": 1}),
    );
    expect_error(response, 400, "invalid-json", &store);
    let response = http
        .post(&contributions)
        .bearer_auth(&volunteer)
        .body("{}")
        .send()
        .unwrap();
    expect_error(response, 415, "unsupported-media-type", &store);
    // Paths that leave the folder or hide: 400 invalid-path.
    for path in [
        "v01/sighted/../../../etc/passwd",
        "/v01/sighted/prd001/a.jpg",
        "v01\\sighted\\prd001\\a.jpg",
        "v01//sighted/prd001/a.jpg",
        "v01/sighted/prd001/.hidden.jpg",
    ] {
        let response = post_json(&http, &contributions, &volunteer, &submission(path, &sha));
        expect_error(response, 400, "invalid-path", &store);
    }
    // Another volunteer's folder, model views from a volunteer: 403.
    let response = post_json(
        &http,
        &contributions,
        &volunteer,
        &submission("v02/sighted/prd001/a.jpg", &sha),
    );
    expect_error(response, 403, "forbidden", &store);
    let response = post_json(
        &http,
        &contributions,
        &volunteer,
        &json!({"kind": "model_views", "files": [{"path": "prd001/prd001_e1_r00.jpg", "sha256": sha}]}),
    );
    expect_error(response, 403, "forbidden", &store);
    // Review and release are a maintainer's.
    let response = http
        .post(format!("{}/api/v1/contributions/1/accept", server.url))
        .bearer_auth(&volunteer)
        .send()
        .unwrap();
    expect_error(response, 403, "forbidden", &store);
    let response = post_json(
        &http,
        format!("{}/api/v1/releases", server.url),
        &volunteer,
        &json!({"dataset": "short", "version": "1.0.0", "notes": "x"}),
    );
    expect_error(response, 403, "forbidden", &store);
    // Unknown things: 404 with a code.
    let response = http
        .get(format!("{}/api/v1/contributions/999", server.url))
        .bearer_auth(&maintainer)
        .send()
        .unwrap();
    expect_error(response, 404, "not-found", &store);
    let response = http
        .get(format!("{}/api/v1/releases/short-9.9.9", server.url))
        .send()
        .unwrap();
    expect_error(response, 404, "release-not-found", &store);
    let response = http.get(format!("{}/nowhere", server.url)).send().unwrap();
    expect_error(response, 404, "not-found", &store);
    let response = http
        .get(format!("{}/nowhere", server.url))
        .header("Accept", "text/html,application/xhtml+xml")
        .send()
        .unwrap();
    assert_eq!(response.status(), StatusCode::NOT_FOUND);
    assert!(response.text().unwrap().contains("<h1>Not found</h1>"));

    // The client abandons its half upload (tus termination); nothing is left.
    let response = tus(http.delete(&url), &volunteer).send().unwrap();
    assert_eq!(response.status(), StatusCode::NO_CONTENT);
    assert_eq!(trace(&store), before, "the bad requests left a trace");

    // The same photo, uploaded whole, is accepted: the checks above refused only what was bad.
    let url = create_upload(&http, &server, &volunteer, photo.len(), &sha);
    let response = patch(&http, &url, &volunteer, 0, &photo, Some(&photo));
    assert_eq!(response.status(), StatusCode::NO_CONTENT);
    let response = post_json(
        &http,
        &contributions,
        &volunteer,
        &submission("v01/sighted/prd001/a.jpg", &sha),
    );
    assert_eq!(response.status(), StatusCode::CREATED);
    let body: Value = response.json().unwrap();
    assert_eq!(body["accepted"], 1, "{body}");
    assert_eq!(body["contribution"]["kind"], "queries");
    assert_eq!(body["contribution"]["state"], "pending");
    // The SHORT checks run on what was submitted: a still below the published resolutions is
    // stored, with the finding that says so.
    let tiny = curator_testdata::jpeg_with_exif(64, 48, 10, 80, None);
    let tiny_sha = hex(&tiny);
    let url = create_upload(&http, &server, &volunteer, tiny.len(), &tiny_sha);
    let response = patch(&http, &url, &volunteer, 0, &tiny, Some(&tiny));
    assert_eq!(response.status(), StatusCode::NO_CONTENT);
    let body: Value = post_json(
        &http,
        &contributions,
        &volunteer,
        &submission("v01/sighted/prd002/tiny.jpg", &tiny_sha),
    )
    .json()
    .unwrap();
    assert_eq!(body["files"][0]["verdict"], "accepted", "{body}");
    let codes: Vec<&str> = body["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["path"] == "v01/sighted/prd002/tiny.jpg")
        .map(|f| f["code"].as_str().unwrap())
        .collect();
    assert!(codes.contains(&"query-resolution-out-of-range"), "{body}");
    // Once stored, the upload is consumed and the content is reported present.
    assert_eq!(std::fs::read_dir(store.join("uploads")).unwrap().count(), 0);
    let response = post_json(
        &http,
        format!("{}/api/v1/blobs/missing", server.url),
        &volunteer,
        &json!({"sha256": [sha, hex(b"absent")]}),
    );
    let body: Value = response.json().unwrap();
    assert_eq!(body["missing"].as_array().unwrap().len(), 1, "{body}");
    assert_eq!(body["missing"][0]["sha256"], hex(b"absent"));

    // The OpenAPI document names every route the tests used.
    let document: Value = http
        .get(format!("{}/api/v1/openapi.json", server.url))
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert_eq!(document["openapi"], "3.1.0");
    for path in [
        "/api/v1/uploads",
        "/api/v1/uploads/{id}",
        "/api/v1/blobs/missing",
        "/api/v1/contributions",
        "/api/v1/contributions/{id}",
        "/api/v1/contributions/{id}/accept",
        "/api/v1/contributions/{id}/reject",
        "/api/v1/releases",
        "/api/v1/releases/{name}/diff/{other}",
        "/api/v1/releases/{name}/exports/{benchmark}",
        "/api/v1/tokens",
        "/api/v1/tokens/{name}",
        "/api/v1/invitations",
        "/api/v1/invitations/{id}",
        "/api/v1/consent-forms",
        "/api/v1/me",
    ] {
        assert!(
            document["paths"][path].is_object(),
            "{path} is not described"
        );
    }
    // Health and readiness, with a request id on every answer.
    let response = http.get(format!("{}/readyz", server.url)).send().unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    assert!(!header(&response, "x-request-id").is_empty());
}

/// One submission of the load test: when it was sent (from the start), how long its answer
/// took, the stills it named and the answer.
struct Submitted {
    begun: Duration,
    latency: Duration,
    paths: Vec<String>,
    body: Value,
}

/// Percentile of sorted durations.
fn percentile(sorted: &[Duration], p: f64) -> Duration {
    let index = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[index.min(sorted.len() - 1)]
}

/// A count from the environment, for the load benchmark (`bench/service.sh` runs this test
/// with 20 volunteers × 1,000 stills); the test command runs a size that cannot time out on a
/// busy machine, since its assertions are about correctness, not speed.
fn load_size(variable: &str, default: usize) -> usize {
    std::env::var(variable)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
fn concurrent_volunteers_upload_and_submit_stills() {
    let volunteers = load_size("CURATOR_LOAD_VOLUNTEERS", 4);
    let stills = load_size("CURATOR_LOAD_STILLS", 50);
    // Stills per submission: by default each volunteer submits all at once.
    let batch = load_size("CURATOR_LOAD_BATCH", stills).clamp(1, stills.max(1));
    let dir = tempfile::tempdir().unwrap();
    let products: Vec<u32> = (1..=30).collect();
    let store = store_with_products(dir.path(), &products);
    let tokens: Vec<(String, String)> = (0..volunteers)
        .map(|v| {
            let name = format!("load{v:02}");
            let token = token(&store, "volunteer", &name);
            (name, token)
        })
        .collect();
    let maintainer = token(&store, "maintainer", "boss");
    let server = Server::start(&store, &[]);
    let started = Instant::now();
    let results: Vec<(Vec<Duration>, Vec<Submitted>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = tokens
            .iter()
            .enumerate()
            .map(|(v, (name, token))| {
                let url = server.url.clone();
                let products = &products;
                scope.spawn(move || {
                    let http = client();
                    let mut latencies = Vec::with_capacity(stills);
                    let mut submitted = Vec::new();
                    let declaration = "consent = \"short-consent-2014-v1\"\nphone_make = \"LG\"\nphone_model = \"Nexus 4\"\n".to_string();
                    let all: Vec<(String, Vec<u8>)> = (0..stills)
                        .map(|i| {
                            let seed = (v * stills + i) as u64;
                            let product = products[i % products.len()];
                            (
                                format!("sighted/prd{product:03}/IMG_{i:04}.jpg"),
                                curator_testdata::jpeg_with_exif(64, 48, seed, 70, None),
                            )
                        })
                        .collect();
                    for chunk in all.chunks(batch) {
                        let mut files = vec![];
                        let declared = ("volunteer.toml".to_string(), declaration.clone().into_bytes());
                        for (path, bytes) in std::iter::once(&declared).chain(chunk) {
                            let sha = hex(bytes);
                            let begun = Instant::now();
                            // creation-with-upload: one request per still.
                            let response = tus(http.post(format!("{url}/api/v1/uploads")), token)
                                .header("Upload-Length", bytes.len().to_string())
                                .header(
                                    "Upload-Metadata",
                                    format!("filename {},sha256 {}", b64(path), b64(&sha)),
                                )
                                .header("Content-Type", "application/offset+octet-stream")
                                .header(
                                    "Upload-Checksum",
                                    format!("sha256 {}", BASE64.encode(sha2::Sha256::digest(bytes))),
                                )
                                .body(bytes.clone())
                                .send()
                                .expect("the upload request is answered");
                            assert_eq!(response.status(), StatusCode::CREATED, "{path}");
                            assert_eq!(header(&response, "upload-offset"), bytes.len().to_string());
                            latencies.push(begun.elapsed());
                            files.push(json!({"path": format!("{name}/{path}"), "sha256": sha}));
                        }
                        let begun = Instant::now();
                        let response = http
                            .post(format!("{url}/api/v1/contributions"))
                            .bearer_auth(token)
                            .json(&json!({"kind": "queries", "files": files}))
                            .send()
                            .expect("the submission is answered");
                        assert_eq!(response.status(), StatusCode::CREATED);
                        submitted.push(Submitted {
                            begun: begun - started,
                            latency: begun.elapsed(),
                            paths: chunk.iter().map(|(p, _)| format!("{name}/{p}")).collect(),
                            body: response.json::<Value>().unwrap(),
                        });
                    }
                    (latencies, submitted)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let elapsed = started.elapsed();
    let mut latencies: Vec<Duration> = results.iter().flat_map(|(l, _)| l.clone()).collect();
    latencies.sort();
    let mut submissions: Vec<&Submitted> = results.iter().flat_map(|(_, s)| s).collect();
    for (_, theirs) in &results {
        for (k, submitted) in theirs.iter().enumerate() {
            let body = &submitted.body;
            // The declaration is new only in a volunteer's first submission.
            let declaration = usize::from(k == 0);
            assert_eq!(
                body["accepted"],
                submitted.paths.len() + declaration,
                "{}",
                body["files"]
            );
            assert_eq!(body["rejected"], 0);
            assert_eq!(
                body["contribution"]["counts"]["stills"],
                (k * batch + submitted.paths.len())
            );
            // Each answer holds the checks of its own stills (too small for the published
            // range), however many other submissions ran at the same time, and no others.
            let small: BTreeSet<&str> = body["findings"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|f| f["code"] == "query-resolution-out-of-range")
                .filter_map(|f| f["path"].as_str())
                .collect();
            let own: BTreeSet<&str> = submitted.paths.iter().map(String::as_str).collect();
            assert_eq!(small, own);
        }
    }
    let uploads = latencies.len();
    println!(
        "load: {volunteers} volunteers × {stills} stills: {uploads} uploads in {:.1} s ({:.0} uploads/s including the ingest of {} submissions); upload latency p50 {:.1} ms, p99 {:.1} ms; server peak RSS {:.0} MB",
        elapsed.as_secs_f64(),
        uploads as f64 / elapsed.as_secs_f64(),
        submissions.len(),
        percentile(&latencies, 0.5).as_secs_f64() * 1e3,
        percentile(&latencies, 0.99).as_secs_f64() * 1e3,
        server.peak_rss_mb().unwrap_or(f64::NAN),
    );
    // Whether a submission's answer waits longer as the store fills: the first and the last
    // submissions (in the order they were sent) side by side.
    submissions.sort_by_key(|s| s.begun);
    let shown = (submissions.len() / 2).min(100);
    if shown > 0 {
        let figures = |part: &[&Submitted]| {
            let mut sorted: Vec<Duration> = part.iter().map(|s| s.latency).collect();
            sorted.sort();
            format!(
                "median {:.1} ms, p95 {:.1} ms",
                percentile(&sorted, 0.5).as_secs_f64() * 1e3,
                percentile(&sorted, 0.95).as_secs_f64() * 1e3
            )
        };
        println!(
            "load: submission latency ({batch} stills each): first {shown} {}; last {shown} {}",
            figures(&submissions[..shown]),
            figures(&submissions[submissions.len() - shown..]),
        );
    }
    // Nothing lost or duplicated: every volunteer's stills are stored once, under their name.
    let all: Value = client()
        .get(format!("{}/api/v1/contributions", server.url))
        .bearer_auth(&maintainer)
        .send()
        .unwrap()
        .json()
        .unwrap();
    let contributions = all["contributions"].as_array().unwrap();
    assert_eq!(contributions.len(), volunteers);
    drop(server);
    let records = super::support::json_lines(&stdout(&run_expecting(
        curator(&store).args(["list", "assets", "--json"]),
        0,
    )));
    assert_eq!(records.len(), volunteers * stills);
    let distinct: BTreeSet<(String, String)> = records
        .iter()
        .map(|r| {
            (
                r["source_path"].as_str().unwrap_or_default().to_string(),
                r["sha256"].as_str().unwrap_or_default().to_string(),
            )
        })
        .collect();
    assert_eq!(distinct.len(), volunteers * stills);
    for (name, _) in &tokens {
        let theirs = records
            .iter()
            .filter(|r| r["volunteer"].as_str() == Some(name.as_str()))
            .count();
        assert_eq!(theirs, stills, "{name}");
    }
    super::support::verified_blobs(&store);
}

#[test]
fn limits_on_concurrent_uploads_and_request_time_answer_4xx() {
    use std::io::{Read, Write};
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let volunteer = token(&store, "volunteer", "v01");
    let server = Server::start(
        &store,
        &["--max-concurrent-uploads", "1", "--request-timeout-s", "2"],
    );
    let http = client();
    let photo = curator_testdata::jpeg_with_exif(320, 240, 9, 80, None);
    let sha = hex(&photo);
    let url = create_upload(&http, &server, &volunteer, photo.len(), &sha);
    let path = url.strip_prefix(&server.url).unwrap();
    // A PATCH that sends its headers and 100 bytes, then stalls: it holds the token's one slot.
    let address = server.url.strip_prefix("http://").unwrap();
    let mut slow = std::net::TcpStream::connect(address).unwrap();
    write!(
        slow,
        "PATCH {path} HTTP/1.1\r\nHost: {address}\r\nAuthorization: Bearer {volunteer}\r\nTus-Resumable: 1.0.0\r\nContent-Type: application/offset+octet-stream\r\nUpload-Offset: 0\r\nContent-Length: {}\r\n\r\n",
        photo.len()
    )
    .unwrap();
    slow.write_all(&photo[..100]).unwrap();
    slow.flush().unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let response = tus(
        http.post(format!("{}/api/v1/uploads", server.url)),
        &volunteer,
    )
    .header("Upload-Length", photo.len().to_string())
    .header("Content-Type", "application/offset+octet-stream")
    .body(photo.clone())
    .send()
    .unwrap();
    expect_error(response, 429, "too-many-uploads", &store);
    // The stalled request outlives the request time limit: 408 with a JSON error.
    slow.set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let mut answer = Vec::new();
    let mut buffer = [0u8; 4096];
    while let Ok(n) = slow.read(&mut buffer) {
        if n == 0 {
            break;
        }
        answer.extend_from_slice(&buffer[..n]);
        if String::from_utf8_lossy(&answer).contains("request-timeout") {
            break;
        }
    }
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("\"code\":\"request-timeout\""), "{answer}");
    drop(slow);
    // The bytes that arrived before the stall were not vouched for by a finished request, or
    // were kept (no checksum was sent); either way the upload resumes from the server's offset.
    let head = tus(http.head(&url), &volunteer).send().unwrap();
    let offset: usize = header(&head, "upload-offset").parse().unwrap();
    assert!(offset <= 100, "offset {offset}");
    let response = patch(&http, &url, &volunteer, offset, &photo[offset..], None);
    assert_eq!(response.status(), StatusCode::NO_CONTENT);
    assert_eq!(header(&response, "upload-offset"), photo.len().to_string());
}

/// POSTs the sign-in form `body` (URL-encoded) to `/login` from the service's own origin, and
/// returns the answer without following its redirect.
fn post_login(server: &Server, body: String) -> Response {
    reqwest::blocking::Client::builder()
        .redirect(reqwest::redirect::Policy::none())
        .build()
        .unwrap()
        .post(format!("{}/login", server.url))
        .header("Origin", &server.url)
        .header("Content-Type", "application/x-www-form-urlencoded")
        .body(body)
        .send()
        .unwrap()
}

/// Signs in at `/login` with `token` and returns the session cookie (`curator_session=…`)
/// the service set.
fn sign_in(server: &Server, token: &str) -> String {
    let response = post_login(server, format!("token={token}"));
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    let set = header(&response, "set-cookie");
    let cookie = set.split(';').next().unwrap().to_string();
    assert!(
        cookie.starts_with("curator_session=") && !cookie.contains(token),
        "{set}"
    );
    cookie
}

#[test]
fn maintainers_enrol_and_revoke_tokens_while_the_service_runs() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let maintainer = token(&store, "maintainer", "boss");
    let volunteer = token(&store, "volunteer", "v01");
    let server = Server::start(&store, &[]);
    let http = client();
    let tokens = format!("{}/api/v1/tokens", server.url);
    let response = post_json(
        &http,
        &tokens,
        &volunteer,
        &json!({"name": "v42", "role": "volunteer"}),
    );
    expect_error(response, 403, "forbidden", &store);

    let response = post_json(
        &http,
        &tokens,
        &maintainer,
        &json!({"name": "v42", "role": "volunteer"}),
    );
    assert_eq!(response.status(), StatusCode::CREATED);
    let created: Value = response.json().unwrap();
    let new = created["token"].as_str().unwrap().to_string();
    assert!(new.starts_with("cur_"), "{created}");
    let me: Value = http
        .get(format!("{}/api/v1/me", server.url))
        .bearer_auth(&new)
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert_eq!(me, json!({"name": "v42", "role": "volunteer"}));
    // The list names tokens but never holds one.
    let listed = http
        .get(&tokens)
        .bearer_auth(&maintainer)
        .send()
        .unwrap()
        .text()
        .unwrap();
    assert!(
        listed.contains("\"v42\"") && !listed.contains("cur_"),
        "{listed}"
    );
    for (body, status, code) in [
        (
            json!({"name": "v42", "role": "volunteer"}),
            409,
            "token-name-taken",
        ),
        (
            json!({"name": "has space", "role": "volunteer"}),
            400,
            "invalid-token-name",
        ),
        (json!({"name": "v43", "role": "admin"}), 400, "invalid-role"),
    ] {
        let response = post_json(&http, &tokens, &maintainer, &body);
        expect_error(response, status, code, &store);
    }
    // Revoked, it stops working at once, and so do the sign-in sessions opened with it.
    let cookie = sign_in(&server, &new);
    let me = |http: &Client| {
        http.get(format!("{}/api/v1/me", server.url))
            .header("Cookie", &cookie)
            .send()
            .unwrap()
    };
    assert_eq!(me(&http).status(), StatusCode::OK);
    let response = http
        .delete(format!("{tokens}/v42"))
        .bearer_auth(&maintainer)
        .send()
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let response = http
        .get(format!("{}/api/v1/me", server.url))
        .bearer_auth(&new)
        .send()
        .unwrap();
    expect_error(response, 401, "invalid-token", &store);
    expect_error(me(&http), 401, "invalid-session", &store);
    let response = http
        .delete(format!("{tokens}/nobody"))
        .bearer_auth(&maintainer)
        .send()
        .unwrap();
    expect_error(response, 404, "token-not-found", &store);
}

#[test]
fn the_api_takes_state_changes_only_from_bearer_tokens_and_request_ids_are_kept_safe() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let maintainer = token(&store, "maintainer", "boss");
    let server = Server::start(&store, &[]);
    let http = client();
    let cookie = sign_in(&server, &maintainer);

    // A page on another port of the same host can make the browser send the cookie: the API
    // does not change state for it.
    let response = http
        .post(format!("{}/api/v1/contributions/1/reject", server.url))
        .header("Cookie", &cookie)
        .header("Origin", "http://evil.example")
        .header("Content-Type", "text/plain")
        .body(r#"{"reason": "spam"}"#)
        .send()
        .unwrap();
    expect_error(response, 403, "bearer-token-required", &store);
    let response = http
        .post(format!("{}/api/v1/tokens", server.url))
        .header("Cookie", &cookie)
        .json(&json!({"name": "v42", "role": "volunteer"}))
        .send()
        .unwrap();
    expect_error(response, 403, "bearer-token-required", &store);
    // Reading with the cookie still works, as the pages' links do.
    let me = http
        .get(format!("{}/api/v1/me", server.url))
        .header("Cookie", &cookie)
        .send()
        .unwrap();
    assert_eq!(me.status(), StatusCode::OK);
    // Two different session cookies name no one.
    let response = http
        .get(format!("{}/api/v1/me", server.url))
        .header("Cookie", format!("{cookie}; curator_session=cur_planted"))
        .send()
        .unwrap();
    expect_error(response, 401, "unauthenticated", &store);
    // The token itself in the cookie is no session.
    let response = http
        .get(format!("{}/api/v1/me", server.url))
        .header("Cookie", format!("curator_session={maintainer}"))
        .send()
        .unwrap();
    expect_error(response, 401, "invalid-session", &store);

    // The framework's own refusals answer the API's JSON error too.
    let response = http
        .delete(format!("{}/api/v1/me", server.url))
        .bearer_auth(&maintainer)
        .send()
        .unwrap();
    expect_error(response, 405, "method-not-allowed", &store);
    let response = http
        .get(format!(
            "{}/api/v1/contributions?state=pending&state=accepted",
            server.url
        ))
        .bearer_auth(&maintainer)
        .send()
        .unwrap();
    assert_eq!(response.status().as_u16(), 400);
    assert!(
        header(&response, "content-type").starts_with("application/json"),
        "a repeated ?state= is a JSON error"
    );
    // A file and a folder of the same name cannot both be laid out.
    let sha = hex(b"x");
    let response = post_json(
        &http,
        format!("{}/api/v1/contributions", server.url),
        &maintainer,
        &json!({"kind": "queries", "files": [
            {"path": "v01/sighted/prd001/a.jpg", "sha256": sha},
            {"path": "v01/sighted/prd001/a.jpg/b.jpg", "sha256": sha},
        ]}),
    );
    let message = expect_error(response, 400, "invalid-path", &store);
    assert!(message.contains("also the folder of"), "{message}");
    // A sign-in whose return address is not ASCII goes to the default page, not a 500.
    let response = post_login(
        &server,
        format!("token={maintainer}&next=%2Freview%2F%C3%BC"),
    );
    assert!(response.status().is_redirection(), "{}", response.status());

    // A client's request id is echoed only when it is short and plain.
    let echoed = |id: &str| {
        let response = http
            .get(format!("{}/healthz", server.url))
            .header("X-Request-Id", id)
            .send()
            .unwrap();
        header(&response, "x-request-id")
    };
    assert_eq!(echoed("trace-42:a.b_c"), "trace-42:a.b_c");
    for unsafe_id in [
        "contribution decided id=1 by=boss".to_string(),
        "\"quoted\"".to_string(),
        "x".repeat(5000),
    ] {
        let got = echoed(&unsafe_id);
        assert_ne!(got, unsafe_id);
        assert!(!got.is_empty() && got.len() <= 64, "{got}");
    }
}

/// `OPTIONS /api/v1/uploads`: what the server's tus offers.
fn options(http: &Client, server: &Server, token: &str) -> Response {
    let url = format!("{}/api/v1/uploads", server.url);
    tus(http.request(reqwest::Method::OPTIONS, url), token)
        .send()
        .unwrap()
}

/// The `Upload-Expires` date of a response, in Unix seconds.
fn expires_s(response: &Response) -> i64 {
    let text = header(response, "upload-expires");
    jiff::fmt::rfc2822::parse(&text)
        .unwrap_or_else(|e| panic!("Upload-Expires {text:?}: {e}"))
        .timestamp()
        .as_second()
}

#[test]
fn uploads_say_when_they_expire_unless_they_never_do() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let volunteer = token(&store, "volunteer", "v01");
    let http = client();
    let sha = hex(b"abcd");
    let expiry_s = 72 * 3600;
    {
        let server = Server::start(&store, &[]);
        let extensions = header(&options(&http, &server, &volunteer), "tus-extension");
        assert!(
            extensions.split(',').any(|e| e == "expiration"),
            "{extensions}"
        );

        let before = jiff::Timestamp::now().as_second();
        let response = tus(
            http.post(format!("{}/api/v1/uploads", server.url)),
            &volunteer,
        )
        .header("Upload-Length", "4")
        .header("Upload-Metadata", format!("sha256 {}", b64(&sha)))
        .send()
        .unwrap();
        assert_eq!(response.status(), StatusCode::CREATED);
        let created = expires_s(&response);
        // An HTTP date has whole seconds: the expiry is 72 hours after the upload was made.
        assert!(
            (before - 1 + expiry_s..=jiff::Timestamp::now().as_second() + expiry_s)
                .contains(&created),
            "{created} for an upload made at {before}"
        );
        let url = format!("{}{}", server.url, header(&response, "location"));
        let response = patch(&http, &url, &volunteer, 0, b"ab", None);
        assert_eq!(response.status(), StatusCode::NO_CONTENT);
        assert!(
            expires_s(&response) >= created,
            "each append moves the expiry on"
        );
        let response = tus(http.head(&url), &volunteer).send().unwrap();
        assert!(expires_s(&response) >= created);
    }

    // With upload_expiry_hours = 0 uploads are kept until submitted or removed: no date, and
    // the extension is not offered.
    let settings = dir.path().join("serve.toml");
    std::fs::write(&settings, "upload_expiry_hours = 0\n").unwrap();
    let server = Server::start(&store, &["--config", settings.to_str().unwrap()]);
    let response = options(&http, &server, &volunteer);
    assert!(!header(&response, "tus-extension").contains("expiration"));
    let url = create_upload(&http, &server, &volunteer, 4, &sha);
    let response = tus(http.head(&url), &volunteer).send().unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(header(&response, "upload-expires"), "");
}

#[test]
fn pending_uploads_metadata_and_reasons_have_limits() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let volunteer = token(&store, "volunteer", "v01");
    let maintainer = token(&store, "maintainer", "boss");
    let settings = dir.path().join("serve.toml");
    std::fs::write(
        &settings,
        "max_pending_uploads = 3\nmax_pending_bytes = 1000\nmax_json_bytes = 4096\n",
    )
    .unwrap();
    let server = Server::start(&store, &["--config", settings.to_str().unwrap()]);
    let http = client();
    let sha = hex(b"x");

    // Declaring more than the token may make the server keep is refused at creation.
    let response = tus(
        http.post(format!("{}/api/v1/uploads", server.url)),
        &volunteer,
    )
    .header("Upload-Length", "4000000000")
    .send()
    .unwrap();
    let message = expect_error(response, 429, "upload-quota", &store);
    assert!(message.contains("max_pending_bytes"), "{message}");
    for _ in 0..3 {
        create_upload(&http, &server, &volunteer, 100, &sha);
    }
    let response = tus(
        http.post(format!("{}/api/v1/uploads", server.url)),
        &volunteer,
    )
    .header("Upload-Length", "100")
    .send()
    .unwrap();
    let message = expect_error(response, 429, "upload-quota", &store);
    assert!(message.contains("3 uploads"), "{message}");
    // Another token's quota is its own.
    create_upload(&http, &server, &maintainer, 100, &sha);

    // A creation with bytes that fail their checksum is refused without a Location to
    // resume or remove it from, so it leaves no upload behind.
    let uploads_before = std::fs::read_dir(store.join("uploads")).unwrap().count();
    let response = tus(
        http.post(format!("{}/api/v1/uploads", server.url)),
        &maintainer,
    )
    .header("Upload-Length", "5")
    .header("Content-Type", "application/offset+octet-stream")
    .header(
        "Upload-Checksum",
        format!("sha256 {}", BASE64.encode(sha2::Sha256::digest(b"other"))),
    )
    .body("bytes")
    .send()
    .unwrap();
    assert_eq!(response.status().as_u16(), 460);
    assert!(response.headers().get("location").is_none());
    assert_eq!(
        std::fs::read_dir(store.join("uploads")).unwrap().count(),
        uploads_before
    );

    // Metadata is a file name and a hash, not a place to store things.
    let response = tus(
        http.post(format!("{}/api/v1/uploads", server.url)),
        &maintainer,
    )
    .header("Upload-Length", "10")
    .header(
        "Upload-Metadata",
        format!("filename {}", b64(&"a".repeat(5000))),
    )
    .send()
    .unwrap();
    expect_error(response, 400, "invalid-metadata", &store);

    // A rejection reason is as long as the review form takes.
    let response = post_json(
        &http,
        format!("{}/api/v1/contributions/1/reject", server.url),
        &maintainer,
        &json!({"reason": "x".repeat(2001)}),
    );
    let message = expect_error(response, 422, "reason-too-long", &store);
    assert!(message.contains("2001 characters"), "{message}");
    // A body over max_json_bytes is refused with the API's JSON error, not plain text.
    let response = post_json(
        &http,
        format!("{}/api/v1/contributions/1/reject", server.url),
        &maintainer,
        &json!({"reason": "x".repeat(5000)}),
    );
    expect_error(response, 413, "body-too-large", &store);
}

#[test]
fn submissions_per_hour_are_limited_per_token() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let volunteer = token(&store, "volunteer", "v01");
    let other = token(&store, "volunteer", "v02");
    let settings = dir.path().join("serve.toml");
    std::fs::write(&settings, "max_submissions_per_hour = 2\n").unwrap();
    let server = Server::start(&store, &["--config", settings.to_str().unwrap()]);
    let http = client();
    let contributions = format!("{}/api/v1/contributions", server.url);

    // One submission that stores a still, one refused for a content never uploaded: both
    // ran, both count.
    let photo = curator_testdata::jpeg_with_exif(64, 48, 3, 70, None);
    let sha = hex(&photo);
    let url = create_upload(&http, &server, &volunteer, photo.len(), &sha);
    let response = patch(&http, &url, &volunteer, 0, &photo, None);
    assert_eq!(response.status(), StatusCode::NO_CONTENT);
    let declaration =
        "consent = \"short-consent-2014-v1\"\nphone_make = \"LG\"\nphone_model = \"Nexus 4\"\n";
    let declaration_sha = hex(declaration.as_bytes());
    let url = create_upload(
        &http,
        &server,
        &volunteer,
        declaration.len(),
        &declaration_sha,
    );
    let response = patch(&http, &url, &volunteer, 0, declaration.as_bytes(), None);
    assert_eq!(response.status(), StatusCode::NO_CONTENT);
    let response = post_json(
        &http,
        &contributions,
        &volunteer,
        &json!({"kind": "queries", "files": [
            {"path": "v01/volunteer.toml", "sha256": declaration_sha},
            {"path": "v01/sighted/prd001/IMG_0001.jpg", "sha256": sha},
        ]}),
    );
    assert_eq!(response.status(), StatusCode::CREATED);
    let missing = json!({"kind": "queries", "files": [
        {"path": "v01/sighted/prd001/IMG_0002.jpg", "sha256": hex(b"never uploaded")},
    ]});
    let response = post_json(&http, &contributions, &volunteer, &missing);
    expect_error(response, 422, "blob-missing", &store);

    // The third within the hour is refused before any work, with when to come back.
    let response = post_json(&http, &contributions, &volunteer, &missing);
    let retry_after: u64 = header(&response, "retry-after").parse().unwrap();
    assert!(
        (1..=3600).contains(&retry_after),
        "Retry-After {retry_after}"
    );
    let message = expect_error(response, 429, "submission-quota", &store);
    assert!(
        message.contains("at most 2 submissions an hour")
            && message.contains("max_submissions_per_hour"),
        "{message}"
    );
    // Another token's hour is its own.
    let theirs = json!({"kind": "queries", "files": [
        {"path": "v02/sighted/prd001/IMG_0002.jpg", "sha256": hex(b"never uploaded")},
    ]});
    let response = post_json(&http, &contributions, &other, &theirs);
    expect_error(response, 422, "blob-missing", &store);
}

#[test]
fn silent_sockets_are_closed_and_connections_are_capped() {
    use std::io::Read;
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let server = Server::start(
        &store,
        &["--header-read-timeout-s", "1", "--max-connections", "8"],
    );
    let address = server.url.trim_start_matches("http://").to_string();
    // Eight sockets that never send a byte fill the server's connections.
    let mut silent: Vec<std::net::TcpStream> = (0..8)
        .map(|_| std::net::TcpStream::connect(&address).unwrap())
        .collect();
    // The server closes each of them once the header read timeout passes: a read sees the end.
    // The bound only keeps a broken server from hanging the test.
    for socket in &mut silent {
        socket
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        let mut buffer = [0u8; 64];
        let read = socket
            .read(&mut buffer)
            .expect("the server closes the socket");
        assert_eq!(read, 0, "the server sent bytes to a silent socket");
    }
    // With them gone, the service answers again.
    let response = client()
        .get(format!("{}/healthz", server.url))
        .send()
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    drop(server);

    // Past the cap a new connection is closed at once, while those it holds stay open.
    let server = Server::start(
        &store,
        &["--header-read-timeout-s", "300", "--max-connections", "2"],
    );
    let address = server.url.trim_start_matches("http://").to_string();
    let held: Vec<std::net::TcpStream> = (0..2)
        .map(|_| std::net::TcpStream::connect(&address).unwrap())
        .collect();
    // The server counts a connection once it accepted it; a request on each makes sure.
    for mut socket in &held {
        std::io::Write::write_all(&mut socket, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
            .unwrap();
        socket
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        let mut buffer = [0u8; 512];
        let read = socket.read(&mut buffer).unwrap();
        assert!(buffer[..read].starts_with(b"HTTP/1.1 200"), "{read} bytes");
    }
    let mut extra = std::net::TcpStream::connect(&address).unwrap();
    extra
        .set_read_timeout(Some(Duration::from_secs(60)))
        .unwrap();
    let mut buffer = [0u8; 64];
    // Closed by the server without an answer (a reset also counts as closed).
    assert!(matches!(extra.read(&mut buffer), Ok(0) | Err(_)));
    for socket in &held {
        socket.set_nonblocking(true).unwrap();
        let mut socket = socket;
        let still_open = matches!(
            socket.read(&mut buffer),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock
        );
        assert!(still_open, "a held connection was closed");
    }
}
