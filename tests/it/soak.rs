//! The soak of `bench/soak.sh`, ignored in the suite (it runs for minutes): volunteers upload
//! and submit stills over tus for `CURATOR_SOAK_SECONDS` (600) while slow-header sockets,
//! oversize uploads and clients that hang up half-way through a PATCH are mixed in; then the
//! server stops and `curator check --blobs` must find the store whole, with every accepted
//! still stored once. Prints the figures the README quotes, on lines starting `soak:`.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use reqwest::StatusCode;
use serde_json::{Value, json};

use super::server::{Server, client, token};
use super::service::{b64, hex, tus};
use super::support::{curator, json_lines, run_expecting, stdout, store_with_products};

/// Tallies shared by the load's threads.
#[derive(Default)]
struct Tally {
    requests: AtomicUsize,
    uploads: AtomicUsize,
    resumed: AtomicUsize,
    submissions: AtomicUsize,
    stills: AtomicUsize,
    slow_closed: AtomicUsize,
    oversize_refused: AtomicUsize,
    unexpected: AtomicUsize,
}

fn count(counter: &AtomicUsize) {
    counter.fetch_add(1, Ordering::Relaxed);
}

fn env_number(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// One volunteer: batches of stills, each uploaded by creation-with-upload, or (one in twenty)
/// created empty, half sent on a socket that is then dropped, and resumed from the offset the
/// server reports; then the batch is submitted.
fn volunteer(url: &str, name: &str, token: &str, seed: u64, stop: &AtomicBool, tally: &Tally) {
    let http = client();
    let declaration =
        "consent = \"short-consent-2014-v1\"\nphone_make = \"LG\"\nphone_model = \"Nexus 4\"\n";
    let mut batch_number = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let mut files = vec![];
        let mut contents = vec![(
            "volunteer.toml".to_string(),
            declaration.as_bytes().to_vec(),
        )];
        for i in 0..50u64 {
            let n = seed * 1_000_000 + batch_number * 50 + i;
            contents.push((
                format!(
                    "sighted/prd{:03}/IMG_{batch_number:05}_{i:02}.jpg",
                    n % 30 + 1
                ),
                curator_testdata::jpeg_with_exif(64, 48, n, 70, None),
            ));
        }
        for (k, (path, bytes)) in contents.iter().enumerate() {
            let sha = hex(bytes);
            let metadata = format!("filename {},sha256 {}", b64(path), b64(&sha));
            let whole = if k % 20 == 7 {
                upload_with_a_dropped_patch(&http, url, token, bytes, &metadata, tally)
            } else {
                count(&tally.requests);
                let response = tus(http.post(format!("{url}/api/v1/uploads")), token)
                    .header("Upload-Length", bytes.len().to_string())
                    .header("Upload-Metadata", metadata)
                    .header("Content-Type", "application/offset+octet-stream")
                    .body(bytes.clone())
                    .send();
                matches!(response, Ok(r) if r.status() == StatusCode::CREATED)
            };
            if whole {
                count(&tally.uploads);
                files.push(json!({"path": format!("{name}/{path}"), "sha256": sha}));
            } else {
                count(&tally.unexpected);
            }
        }
        count(&tally.requests);
        let response = http
            .post(format!("{url}/api/v1/contributions"))
            .bearer_auth(token)
            .json(&json!({"kind": "queries", "files": files}))
            .send();
        match response {
            Ok(r) if r.status() == StatusCode::CREATED => {
                let body: Value = r.json().unwrap_or_default();
                count(&tally.submissions);
                // Stills this submission stored (its declaration is a file, not a record).
                let stills = body["files"].as_array().map_or(0, |files| {
                    files
                        .iter()
                        .filter(|f| f["verdict"] == "accepted")
                        .filter(|f| f["path"].as_str().is_some_and(|p| p.ends_with(".jpg")))
                        .count()
                });
                tally.stills.fetch_add(stills, Ordering::Relaxed);
            }
            other => {
                eprintln!("soak: {name}: submission answered {other:?}");
                count(&tally.unexpected);
            }
        }
        batch_number += 1;
    }
}

/// Creates an upload, sends half of it in a PATCH whose connection is then dropped, asks the
/// server where it stands and sends the rest from there. Whether it ends whole.
fn upload_with_a_dropped_patch(
    http: &reqwest::blocking::Client,
    url: &str,
    token: &str,
    bytes: &[u8],
    metadata: &str,
    tally: &Tally,
) -> bool {
    count(&tally.requests);
    let Ok(created) = tus(http.post(format!("{url}/api/v1/uploads")), token)
        .header("Upload-Length", bytes.len().to_string())
        .header("Upload-Metadata", metadata)
        .send()
    else {
        return false;
    };
    let location = created
        .headers()
        .get("location")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    let address = url.trim_start_matches("http://");
    if let Ok(mut socket) = TcpStream::connect(address) {
        count(&tally.requests);
        let half = bytes.len() / 2;
        let head = format!(
            "PATCH {location} HTTP/1.1\r\nHost: {address}\r\nAuthorization: Bearer {token}\r\n\
             Tus-Resumable: 1.0.0\r\nUpload-Offset: 0\r\n\
             Content-Type: application/offset+octet-stream\r\nContent-Length: {}\r\n\r\n",
            bytes.len()
        );
        let _ = socket.write_all(head.as_bytes());
        let _ = socket.write_all(&bytes[..half]);
        let _ = socket.flush();
        // Hang up without the rest.
    }
    let target = format!("{url}{location}");
    // The server answers HEAD with the bytes it has synced; the dropped PATCH may still be
    // running, so ask again until it is over (423 while busy).
    for _ in 0..200 {
        count(&tally.requests);
        let Ok(head) = tus(http.head(&target), token).send() else {
            return false;
        };
        if head.status() == StatusCode::LOCKED {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        let offset: usize = head
            .headers()
            .get("upload-offset")
            .and_then(|v| v.to_str().ok()?.parse().ok())
            .unwrap_or(0);
        count(&tally.requests);
        let Ok(rest) = tus(http.patch(&target), token)
            .header("Content-Type", "application/offset+octet-stream")
            .header("Upload-Offset", offset.to_string())
            .body(bytes[offset..].to_vec())
            .send()
        else {
            return false;
        };
        match rest.status() {
            StatusCode::NO_CONTENT => {
                count(&tally.resumed);
                return true;
            }
            StatusCode::LOCKED | StatusCode::CONFLICT => {
                std::thread::sleep(Duration::from_millis(20));
            }
            _ => return false,
        }
    }
    false
}

/// Keeps `sockets` connections sending one header line every few seconds and never finishing
/// the request; a connection the server closes is counted and opened again.
fn slow_headers(address: &str, sockets: usize, stop: &AtomicBool, tally: &Tally) {
    let open = || {
        let mut socket = TcpStream::connect(address).ok()?;
        socket
            .set_write_timeout(Some(Duration::from_secs(1)))
            .ok()?;
        socket
            .write_all(b"POST /api/v1/uploads HTTP/1.1\r\n")
            .ok()?;
        Some(socket)
    };
    let mut open_sockets: Vec<Option<TcpStream>> = (0..sockets).map(|_| open()).collect();
    while !stop.load(Ordering::Relaxed) {
        for slot in &mut open_sockets {
            let alive = slot.as_mut().is_some_and(|socket| {
                socket.write_all(b"X-Slow: 1\r\n").is_ok() && still_open(socket)
            });
            if !alive {
                if slot.is_some() {
                    count(&tally.slow_closed);
                }
                *slot = open();
            }
        }
        std::thread::sleep(Duration::from_secs(5));
    }
}

/// Whether the server has not closed the socket: a read that would block means open.
fn still_open(socket: &mut TcpStream) -> bool {
    socket.set_nonblocking(true).ok();
    let mut byte = [0u8; 1];
    let open = match socket.read(&mut byte) {
        Ok(0) => false,
        Ok(_) => false,
        Err(error) => error.kind() == std::io::ErrorKind::WouldBlock,
    };
    socket.set_nonblocking(false).ok();
    open
}

/// Declares uploads beyond the size limit, and sends a creation-with-upload body longer than
/// its declared length: each must be refused with 413.
fn oversize(url: &str, token: &str, stop: &AtomicBool, tally: &Tally) {
    let http = client();
    while !stop.load(Ordering::Relaxed) {
        count(&tally.requests);
        let declared = tus(http.post(format!("{url}/api/v1/uploads")), token)
            .header("Upload-Length", (64u64 << 20).to_string())
            .send();
        count(&tally.requests);
        let beyond = tus(http.post(format!("{url}/api/v1/uploads")), token)
            .header("Upload-Length", "10")
            .header("Content-Type", "application/offset+octet-stream")
            .body(vec![0u8; 4096])
            .send();
        for answer in [declared, beyond] {
            match answer {
                Ok(r) if r.status() == StatusCode::PAYLOAD_TOO_LARGE => {
                    count(&tally.oversize_refused);
                }
                other => {
                    eprintln!("soak: an oversize upload was answered {other:?}");
                    count(&tally.unexpected);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
#[ignore = "runs for minutes: bench/soak.sh"]
fn soak() {
    let seconds = env_number("CURATOR_SOAK_SECONDS", 600);
    let volunteers = env_number("CURATOR_SOAK_VOLUNTEERS", 20);
    let slow_sockets = env_number("CURATOR_SOAK_SLOW_SOCKETS", 200);
    let dir = tempfile::tempdir().unwrap();
    let products: Vec<u32> = (1..=30).collect();
    let store = store_with_products(dir.path(), &products);
    let tokens: Vec<(String, String)> = (0..volunteers)
        .map(|v| {
            let name = format!("soak{v:02}");
            let token = token(&store, "volunteer", &name);
            (name, token)
        })
        .collect();
    let attacker = token(&store, "volunteer", "attacker");
    let server = Server::start(
        &store,
        &[
            "--max-upload-bytes",
            "33554432",
            "--header-read-timeout-s",
            "20",
            // The soak's volunteers submit far more often than people do.
            "--max-submissions-per-hour",
            "0",
        ],
    );
    let address = server.url.trim_start_matches("http://").to_string();
    let tally = Tally::default();
    let stop = AtomicBool::new(false);
    let started = Instant::now();
    let mut samples: Vec<(f64, f64)> = vec![(0.0, server.rss_mb().unwrap_or(f64::NAN))];
    std::thread::scope(|scope| {
        for (v, (name, token)) in tokens.iter().enumerate() {
            let (url, tally, stop) = (&server.url, &tally, &stop);
            scope.spawn(move || volunteer(url, name, token, v as u64, stop, tally));
        }
        scope.spawn(|| slow_headers(&address, slow_sockets as usize, &stop, &tally));
        scope.spawn(|| oversize(&server.url, &attacker, &stop, &tally));
        while started.elapsed() < Duration::from_secs(seconds) {
            std::thread::sleep(Duration::from_secs(10).min(Duration::from_secs(seconds)));
            samples.push((
                started.elapsed().as_secs_f64(),
                server.rss_mb().unwrap_or(f64::NAN),
            ));
        }
        stop.store(true, Ordering::Relaxed);
    });
    let elapsed = started.elapsed().as_secs_f64();
    let peak = server.peak_rss_mb().unwrap_or(f64::NAN);
    drop(server);

    let load = |c: &AtomicUsize| c.load(Ordering::Relaxed);
    // Memory once the service is warm (the first minute fills its caches and pools) against
    // its last reading.
    let warm = samples
        .iter()
        .find(|(t, _)| *t >= 60.0_f64.min(seconds as f64 / 2.0))
        .map_or(f64::NAN, |s| s.1);
    let end = samples.last().map_or(f64::NAN, |s| s.1);
    println!(
        "soak: {elapsed:.0} s, {volunteers} volunteers: {} requests, {} uploads ({} resumed after a dropped PATCH), {} submissions of {} stills",
        load(&tally.requests),
        load(&tally.uploads),
        load(&tally.resumed),
        load(&tally.submissions),
        load(&tally.stills),
    );
    println!(
        "soak: attacks: {} slow-header sockets closed by the server ({slow_sockets} kept open), {} oversize uploads refused with 413; {} unexpected answers",
        load(&tally.slow_closed),
        load(&tally.oversize_refused),
        load(&tally.unexpected),
    );
    println!(
        "soak: server RSS {:.0} MB at start, {warm:.0} MB warm, {end:.0} MB at the end, peak {peak:.0} MB",
        samples[0].1
    );

    // Nothing lost: every still a submission took is stored once, and every blob is whole.
    let records = json_lines(&stdout(&run_expecting(
        curator(&store).args(["list", "assets", "--json"]),
        0,
    )));
    println!(
        "soak: {} records stored for {} stills accepted",
        records.len(),
        load(&tally.stills)
    );
    assert_eq!(records.len(), load(&tally.stills));
    let check = run_expecting(curator(&store).args(["check", "--blobs", "--json"]), 0);
    let report: Value = serde_json::from_str(stdout(&check).trim()).unwrap();
    println!(
        "soak: curator check --blobs: {} blobs hashed, {} missing, {} damaged, {} orphans",
        report["hashed"],
        report["missing"].as_array().map_or(0, Vec::len),
        report["damaged"].as_array().map_or(0, Vec::len),
        report["orphans"].as_array().map_or(0, Vec::len),
    );
    assert_eq!(
        load(&tally.unexpected),
        0,
        "every answer was the expected one"
    );
    assert!(load(&tally.slow_closed) > 0, "slow sockets were closed");
}
