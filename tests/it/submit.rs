//! `curator submit` against a real `curator serve`: resumable uploads through a connection that
//! is cut, a server killed mid-upload, rejected files, duplicates, and who may see, accept and
//! release what.

use std::fs;
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use curator_testdata::journey::{JourneySpec, write_journey_folder};
use serde_json::{Value, json};
use sha2::Digest;

use crate::server::{Server, client, token};
use crate::support::*;

/// Small chunks, so that the half-megabyte video takes dozens of them.
const CHUNK: u64 = 16 * 1024;
/// What one request's line and headers may take, for the byte accounting through the proxy.
const HEADER_ALLOWANCE: u64 = 600;

/// A TCP proxy on 127.0.0.1 that counts the bytes going to the server and, when given a limit,
/// forwards exactly that many, then drops every connection and stops accepting.
struct Proxy {
    url: String,
    forwarded: Arc<AtomicU64>,
    shared: Arc<ProxyShared>,
}

struct ProxyShared {
    stopped: AtomicBool,
    connections: Mutex<Vec<TcpStream>>,
}

impl ProxyShared {
    fn cut(&self) {
        self.stopped.store(true, Ordering::SeqCst);
        for stream in self.connections.lock().unwrap().drain(..) {
            let _ = stream.shutdown(Shutdown::Both);
        }
    }
}

impl Proxy {
    fn start(upstream: SocketAddr, limit: Option<u64>) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        listener.set_nonblocking(true).unwrap();
        let url = format!("http://{}", listener.local_addr().unwrap());
        let forwarded = Arc::new(AtomicU64::new(0));
        let shared = Arc::new(ProxyShared {
            stopped: AtomicBool::new(false),
            connections: Mutex::new(Vec::new()),
        });
        let (counter, state) = (forwarded.clone(), shared.clone());
        std::thread::spawn(move || {
            while !state.stopped.load(Ordering::SeqCst) {
                let client = match listener.accept() {
                    Ok((client, _)) => client,
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        std::thread::sleep(Duration::from_millis(1));
                        continue;
                    }
                    Err(_) => break,
                };
                client.set_nonblocking(false).unwrap();
                let Ok(server) = TcpStream::connect(upstream) else {
                    // The server is gone: the client sees its connection closed.
                    continue;
                };
                {
                    let mut connections = state.connections.lock().unwrap();
                    connections.push(client.try_clone().unwrap());
                    connections.push(server.try_clone().unwrap());
                }
                let (up_from, up_to) = (client.try_clone().unwrap(), server.try_clone().unwrap());
                let (up_counter, up_state) = (counter.clone(), state.clone());
                std::thread::spawn(move || pump_up(up_from, up_to, &up_counter, limit, &up_state));
                std::thread::spawn(move || pump_down(server, client));
            }
            // Dropping the listener refuses every later connection.
        });
        Self {
            url,
            forwarded,
            shared,
        }
    }

    fn forwarded(&self) -> u64 {
        self.forwarded.load(Ordering::SeqCst)
    }

    fn is_cut(&self) -> bool {
        self.shared.stopped.load(Ordering::SeqCst)
    }
}

impl Drop for Proxy {
    fn drop(&mut self) {
        self.shared.cut();
    }
}

/// Client to server, counted, up to `limit` bytes in all.
fn pump_up(
    mut from: TcpStream,
    mut to: TcpStream,
    counter: &AtomicU64,
    limit: Option<u64>,
    state: &ProxyShared,
) {
    let mut buffer = vec![0u8; 16 * 1024];
    loop {
        let n = match from.read(&mut buffer) {
            Ok(0) | Err(_) => break,
            Ok(n) => n as u64,
        };
        let allowed = match limit {
            Some(limit) => n.min(limit.saturating_sub(counter.load(Ordering::SeqCst))),
            None => n,
        };
        if to.write_all(&buffer[..allowed as usize]).is_err() {
            break;
        }
        let total = counter.fetch_add(allowed, Ordering::SeqCst) + allowed;
        if limit.is_some_and(|limit| total >= limit) {
            state.cut();
            return;
        }
    }
    let _ = to.shutdown(Shutdown::Write);
}

fn pump_down(mut from: TcpStream, mut to: TcpStream) {
    let _ = std::io::copy(&mut from, &mut to);
    let _ = to.shutdown(Shutdown::Both);
    let _ = from.shutdown(Shutdown::Both);
}

/// `curator submit KIND DIR --server URL` as the holder of `token`.
fn submit(kind: &str, dir: &Path, server: &str, token: &str) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_curator"));
    command
        .args(["submit", kind])
        .arg(dir)
        .args(["--server", server])
        .env("CURATOR_TOKEN", token)
        .env_remove("CURATOR_SERVER")
        .env_remove("CURATOR_STORE")
        .env("RUST_LOG", "warn");
    command
}

fn has_ffmpeg() -> bool {
    let found = Command::new("ffmpeg").arg("-version").output().is_ok();
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have ffmpeg installed"
        );
        eprintln!("skipping: ffmpeg is not installed (apt-get install ffmpeg)");
    }
    found
}

/// A journey folder with a video large enough for many chunks; returns the video's path.
fn video_journey(folder: &Path, seed: u64, volunteer: &str) -> PathBuf {
    let spec = JourneySpec {
        seed,
        corridor: "C2".into(),
        pass: 3,
        corridor_length_m: 14.0,
        volunteer: volunteer.into(),
        width: 832,
        height: 468,
        ..JourneySpec::default()
    };
    write_journey_folder(folder, &spec).unwrap();
    curator_testdata::video::frames_folder_to_video(folder, 90_000).unwrap();
    let video = folder.join("video.mp4");
    let bytes = fs::metadata(&video).unwrap().len();
    assert!(
        bytes > 16 * CHUNK,
        "the video ({bytes} bytes) should need many chunks"
    );
    video
}

fn sha256_hex(bytes: &[u8]) -> String {
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn blob_path(store: &Path, hex: &str) -> PathBuf {
    store.join("blobs/sha256").join(&hex[..2]).join(&hex[2..])
}

/// The server's socket address, for a proxy in front of it.
fn address(server: &Server) -> SocketAddr {
    let addr: SocketAddr = server.url.strip_prefix("http://").unwrap().parse().unwrap();
    assert!(addr.ip().is_loopback(), "{}", server.url);
    addr
}

/// One call of the JSON API: the status and the body (`null` when empty or not JSON).
fn api(method: &str, url: &str, token: &str, body: Option<Value>) -> (u16, Value) {
    let mut request = client()
        .request(method.parse().unwrap(), url)
        .bearer_auth(token);
    if let Some(body) = body {
        request = request.json(&body);
    }
    let response = request
        .send()
        .unwrap_or_else(|e| panic!("{method} {url}: {e}"));
    let status = response.status().as_u16();
    let text = response.text().unwrap_or_default();
    (status, serde_json::from_str(&text).unwrap_or(Value::Null))
}

/// The `from_offset` of the one resumed upload of `path` in a `--json` report.
fn resumed_from(report: &Value, path: &str) -> u64 {
    let resumed = report["upload"]["resumed"].as_array().unwrap();
    let entry = resumed
        .iter()
        .find(|r| r["path"] == path)
        .unwrap_or_else(|| panic!("{path} was not resumed: {report}"));
    entry["from_offset"].as_u64().unwrap()
}

#[test]
fn a_cut_connection_resumes_from_the_servers_offset_and_roles_hold() {
    if !has_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let owner = token(&store, "volunteer", "v07");
    let other = token(&store, "volunteer", "v08");
    let maintainer = token(&store, "maintainer", "mia");
    let folder = dir.path().join("C2-P03");
    let video = video_journey(&folder, 21, "v07");
    let video_bytes = fs::read(&video).unwrap();
    let video_len = video_bytes.len() as u64;
    let small_files: u64 = ["journey.toml", "wheel.csv"]
        .iter()
        .map(|name| fs::metadata(folder.join(name)).unwrap().len())
        .sum();
    let server = Server::start(&store, &[]);

    // The connection dies about half-way through the video.
    let limit = video_len / 2;
    let proxy = Proxy::start(address(&server), Some(limit));
    let chunk = CHUNK.to_string();
    let cut = run(submit("journey", &folder, &proxy.url, &owner).args([
        "--json",
        "--chunk-size",
        &chunk,
    ]));
    assert_ne!(cut.status.code(), Some(0), "{}", stdout(&cut));
    assert!(proxy.is_cut());
    let pushed = proxy.forwarded();
    assert!(
        stderr(&cut).contains("run the same command again"),
        "{}",
        stderr(&cut)
    );
    assert!(!stderr(&cut).contains(&owner), "the token is never printed");

    // The second run goes straight to the server and continues where it stopped.
    let resumed = json_of(&run_expecting(
        submit("journey", &folder, &server.url, &owner).args(["--json", "--chunk-size", &chunk]),
        0,
    ));
    let from = resumed_from(&resumed, "video.mp4");
    let requests = pushed / CHUNK + 8;
    let resent = pushed.saturating_sub(from);
    eprintln!(
        "video {video_len} bytes in {CHUNK}-byte chunks; the first run pushed {pushed} bytes \
         through the proxy before the cut; the second resumed from byte {from}, so {resent} \
         bytes ({:.2} chunks) went up twice, requests' headers and the small files included; \
         the second run uploaded {} bytes",
        resent as f64 / CHUNK as f64,
        resumed["upload"]["uploaded_bytes"]
    );
    assert!(from > 0 && from < video_len, "{resumed}");
    assert!(
        resent < CHUNK + small_files + requests * HEADER_ALLOWANCE,
        "pushed {pushed}, resumed from {from}"
    );
    // The rest of the video, and whichever small file the cut came before.
    let uploaded = resumed["upload"]["uploaded_bytes"].as_u64().unwrap();
    assert!(
        uploaded >= video_len - from && uploaded <= video_len - from + small_files,
        "{resumed}"
    );
    let contribution = &resumed["contribution"];
    assert_eq!(contribution["state"], "pending", "{resumed}");
    assert_eq!(resumed["rejected"], 0, "{resumed}");
    let id = contribution["id"].as_i64().unwrap();

    // The stored video is the file, byte for byte.
    let hex = sha256_hex(&video_bytes);
    let stored = fs::read(blob_path(&store, &hex)).expect("the video's blob is stored");
    assert_eq!(sha256_hex(&stored), hex);

    // Who may see and decide what.
    let base = &server.url;
    let contribution_url = format!("{base}/api/v1/contributions/{id}");
    let (status, body) = api("GET", &contribution_url, &owner, None);
    assert_eq!(status, 200, "{body}");
    let shown = body.get("contribution").unwrap_or(&body);
    assert_eq!(shown["state"], "pending", "{body}");
    let (status, body) = api("GET", &contribution_url, &other, None);
    assert!(
        status == 403 || status == 404,
        "another volunteer sees it: {status} {body}"
    );
    let accept_url = format!("{contribution_url}/accept");
    let (status, body) = api("POST", &accept_url, &owner, Some(json!({})));
    assert_eq!(status, 403, "a volunteer accepts: {body}");
    assert_eq!(body["error"]["code"], "forbidden", "{body}");
    let releases_url = format!("{base}/api/v1/releases");
    let release = json!({"dataset": "rsm", "version": "1.0.0", "notes": "first RSM release"});
    let (status, body) = api("POST", &releases_url, &owner, Some(release.clone()));
    assert_eq!(status, 403, "a volunteer releases: {body}");

    let (status, body) = api("POST", &accept_url, &maintainer, Some(json!({})));
    assert!((200..300).contains(&status), "{status} {body}");
    let (status, body) = api("GET", &contribution_url, &maintainer, None);
    assert_eq!(status, 200, "{body}");
    assert_eq!(
        body.get("contribution").unwrap_or(&body)["state"],
        "accepted"
    );
    let (status, body) = api("POST", &releases_url, &maintainer, Some(release));
    assert_eq!(status, 201, "{body}");
    let (status, body) = api("GET", &releases_url, &maintainer, None);
    assert_eq!(status, 200, "{body}");
    assert!(body.to_string().contains("\"1.0.0\""), "{body}");
}

#[test]
fn a_server_killed_mid_upload_is_resumed_after_its_restart() {
    if !has_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let owner = token(&store, "volunteer", "v07");
    let folder = dir.path().join("C2-P03");
    let video = video_journey(&folder, 22, "v07");
    let video_len = fs::metadata(&video).unwrap().len();

    let server = Server::start(&store, &[]);
    let proxy = Proxy::start(address(&server), None);
    let chunk = CHUNK.to_string();
    let mut child = submit("journey", &folder, &proxy.url, &owner)
        .args(["--json", "--chunk-size", &chunk])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while proxy.forwarded() < video_len / 2 {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "the upload stalled at {} bytes",
            proxy.forwarded()
        );
        if child.try_wait().unwrap().is_some() {
            panic!("the submit ended before the server was killed");
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    server.kill();
    let killed_at = proxy.forwarded();
    let first = child.wait_with_output().unwrap();
    assert_eq!(first.status.code(), Some(1), "{}", stderr(&first));
    drop(proxy);

    let server = Server::start(&store, &[]);
    let report = json_of(&run_expecting(
        submit("journey", &folder, &server.url, &owner).args(["--json", "--chunk-size", &chunk]),
        0,
    ));
    let from = resumed_from(&report, "video.mp4");
    eprintln!(
        "server killed after {killed_at} bytes had gone through; after the restart the upload \
         resumed from byte {from} of {video_len}"
    );
    assert!(from > 0, "{report}");
    assert_eq!(report["contribution"]["state"], "pending", "{report}");
    let blobs = verified_blobs(&store);
    let video_hex = sha256_hex(&fs::read(&video).unwrap());
    assert!(blobs.contains(&video_hex), "the video is stored");
}

#[test]
fn a_broken_photo_is_rejected_by_name_and_a_second_run_uploads_only_it() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1, 2]);
    let volunteer = token(&store, "volunteer", "v01");
    let queries = dir.path().join("queries");
    let put = |relative: &str, fixture: &str| {
        let target = queries.join(relative);
        fs::create_dir_all(target.parent().unwrap()).unwrap();
        fs::copy(fixtures().join(fixture), target).unwrap();
    };
    put(
        "v01/sighted/prd001/tower.jpg",
        "image-rs-jpeg-decoder/benches/tower.jpg",
    );
    put(
        "v01/sighted/prd001/htc.jpg",
        "drewnoakes-metadata-extractor-images/jpg/HTC_Desire.jpg",
    );
    put(
        "v01/blindfolded/prd002/landscape.jpg",
        "ianare-exif-samples/jpg/orientation/landscape_1.jpg",
    );
    put(
        "v01/sighted/prd002/cut.jpg",
        "python-pillow-Pillow/Tests/images/truncated_jpeg.jpg",
    );
    fs::write(
        queries.join("v01/volunteer.toml"),
        "consent = \"short-consent-v1\"\n",
    )
    .unwrap();
    fs::write(queries.join("v01/sighted/.DS_Store"), [0u8; 16]).unwrap();
    let photos = [
        "v01/sighted/prd001/tower.jpg",
        "v01/sighted/prd001/htc.jpg",
        "v01/blindfolded/prd002/landscape.jpg",
    ];
    let broken = "v01/sighted/prd002/cut.jpg";

    // Without a token, or without a server, nothing is tried for long.
    let unset = run_expecting(
        submit("queries", &queries, "http://127.0.0.1:9", &volunteer).env_remove("CURATOR_TOKEN"),
        1,
    );
    assert!(
        stderr(&unset).contains("CURATOR_TOKEN is not set"),
        "{}",
        stderr(&unset)
    );
    let closed = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let started = Instant::now();
    let nobody = run_expecting(
        &mut submit("queries", &queries, &format!("http://{closed}"), &volunteer),
        1,
    );
    assert!(
        stderr(&nobody).contains("cannot reach the server"),
        "{}",
        stderr(&nobody)
    );
    assert!(
        started.elapsed() < Duration::from_secs(15),
        "{:?}",
        started.elapsed()
    );

    let server = Server::start(&store, &[]);

    // A volunteer's token may not submit model views: refused before anything is read or sent.
    let models = run_expecting(&mut submit("models", &queries, &server.url, &volunteer), 1);
    assert!(
        stderr(&models).contains("only a maintainer submits"),
        "{}",
        stderr(&models)
    );

    let first = run_expecting(&mut submit("queries", &queries, &server.url, &volunteer), 3);
    let text = stdout(&first);
    let line = text
        .lines()
        .find(|l| l.starts_with("rejected "))
        .unwrap_or_else(|| panic!("no rejected line: {text}"));
    assert!(
        line.starts_with(&format!("rejected {broken}: ")) && line.contains("truncated"),
        "{line}"
    );
    assert_eq!(
        text.lines().filter(|l| l.starts_with("rejected ")).count(),
        1
    );
    // `5 files: A accepted, D duplicate, 1 rejected; …`: the three photos are among the accepted.
    let summary = text
        .lines()
        .find(|l| l.starts_with("5 files: "))
        .unwrap_or_else(|| panic!("no summary line: {text}"));
    let count = |word: &str| -> u64 {
        let before = &summary[..summary.find(&format!(" {word}")).unwrap()];
        before.rsplit(' ').next().unwrap().parse().unwrap()
    };
    assert!(count("accepted") >= 3, "{summary}");
    assert_eq!((count("duplicate"), count("rejected")), (0, 1), "{summary}");
    assert!(text.contains("0 already on the server"), "{text}");
    assert!(!text.contains(".DS_Store"), "clutter is not sent: {text}");

    let second = json_of(&run_expecting(
        submit("queries", &queries, &server.url, &volunteer).arg("--json"),
        3,
    ));
    let verdict = |path: &str| -> Value {
        second["files"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["path"] == path)
            .cloned()
            .unwrap_or_else(|| panic!("no verdict for {path}: {second}"))
    };
    for photo in photos {
        assert_eq!(verdict(photo)["verdict"], "duplicate", "{second}");
    }
    assert_eq!(verdict(broken)["verdict"], "rejected", "{second}");
    assert!(
        verdict(broken)["reason"]
            .as_str()
            .unwrap()
            .contains("truncated")
    );
    // The unchanged declaration is a duplicate too: nothing is accepted the second time.
    assert_eq!(
        verdict("v01/volunteer.toml")["verdict"],
        "duplicate",
        "{second}"
    );
    assert_eq!(second["accepted"], 0, "{second}");
    // A submission uses up the uploads it names: stored files are blobs now and are skipped;
    // the rejected photo and the declaration (read into the volunteer's record, not kept as a
    // blob) left nothing behind, so they go up again.
    let again: u64 = [broken, "v01/volunteer.toml"]
        .iter()
        .map(|p| std::fs::metadata(queries.join(p)).unwrap().len())
        .sum();
    assert_eq!(second["upload"]["uploaded_bytes"], again, "{second}");
    assert_eq!(second["upload"]["files"], 2, "{second}");
    assert_eq!(second["upload"]["skipped"], 3, "{second}");
    assert_eq!(second["upload"]["resumed"], json!([]), "{second}");

    // The review shows the maintainer what the volunteer was told: the rejected photo with its
    // reason, and the files the second run found already stored.
    let maintainer = token(&store, "maintainer", "mia");
    let id = second["contributions"][0]["id"]
        .as_i64()
        .unwrap_or_else(|| panic!("no contribution: {second}"));
    let page = reqwest::blocking::Client::new()
        .get(format!("{}/review/{id}", server.url))
        .bearer_auth(&maintainer)
        .send()
        .unwrap()
        .text()
        .unwrap();
    assert!(page.contains("Turned away when submitted"), "{page}");
    let turned = page.split("Turned away when submitted").nth(1).unwrap();
    assert!(
        turned.contains(&format!("<strong>rejected</strong> {broken}: "))
            && turned.contains("truncated"),
        "{turned}"
    );
    for photo in photos {
        assert!(
            turned.contains(&format!("<strong>duplicate</strong> {photo}")),
            "{photo}: {turned}"
        );
    }
    // And the stored ones as tiles, each with its preview.
    assert_eq!(page.matches("<li class=\"tile").count(), 3, "{page}");
    assert_eq!(page.matches("src=\"/thumbs/").count(), 3, "{page}");
}
