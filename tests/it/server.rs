//! A `curator serve` child process for tests: started on 127.0.0.1 port 0, its address read
//! from its first line of output, killed when dropped.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::Duration;

use super::support::curator;

pub struct Server {
    child: Child,
    pub url: String,
}

impl Server {
    /// Starts the service on `store` with extra `serve` arguments.
    pub fn start(store: &Path, args: &[&str]) -> Self {
        let mut child = curator(store)
            .args(["serve", "--addr", "127.0.0.1:0"])
            .args(args)
            .env("RUST_LOG", "curator_service=warn,warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("curator serve starts");
        let stdout = child.stdout.take().expect("piped stdout");
        let mut line = String::new();
        BufReader::new(stdout)
            .read_line(&mut line)
            .expect("the server prints its address");
        let url = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .to_string();
        Self { child, url }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGKILL, as a crash would.
    #[allow(dead_code)]
    pub fn kill(mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }

    /// Peak resident memory of the server so far, from /proc (Linux), in MB.
    pub fn peak_rss_mb(&self) -> Option<f64> {
        self.status_mb("VmHWM:")
    }

    /// Resident memory of the server now, from /proc (Linux), in MB.
    pub fn rss_mb(&self) -> Option<f64> {
        self.status_mb("VmRSS:")
    }

    fn status_mb(&self, field: &str) -> Option<f64> {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.pid())).ok()?;
        let line = status.lines().find(|l| l.starts_with(field))?;
        let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb / 1024.0)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.child.kill().ok();
        self.child.wait().ok();
    }
}

/// A blocking HTTP client with a token.
pub fn client() -> reqwest::blocking::Client {
    reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(120))
        .build()
        .expect("an HTTP client")
}

/// Creates a token on `store` (before the server starts: it holds the writer lock).
pub fn token(store: &Path, role: &str, name: &str) -> String {
    let output = super::support::run_expecting(
        curator(store).args(["token", "create", "--role", role, "--name", name]),
        0,
    );
    super::support::stdout(&output)
        .lines()
        .last()
        .expect("the token on the last line")
        .trim()
        .to_string()
}
