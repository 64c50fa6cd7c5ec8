//! Service settings: defaults, then a TOML file, then `CURATOR_*` environment variables, then
//! command-line flags (the binary applies those last). No setting is a secret: tokens live in
//! the store, hashed.

use std::net::SocketAddr;
use std::path::Path;

use serde::{Deserialize, Serialize};

/// What `curator serve` runs with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServiceConfig {
    /// Address to listen on.
    pub addr: SocketAddr,
    /// Largest upload accepted, bytes (`Tus-Max-Size`).
    pub max_upload_bytes: u64,
    /// Uploads one token may have in flight (PATCH or creation with data) at once.
    pub max_concurrent_uploads: usize,
    /// Longest a request may take, seconds; an upload's PATCH included (a client sends big files
    /// in several PATCHes).
    pub request_timeout_s: u64,
    /// Largest JSON request body, bytes.
    pub max_json_bytes: usize,
    /// Longest a connection may take to send a request's headers, or stay idle between two
    /// requests, seconds: a silent or slow socket is closed after it.
    pub header_read_timeout_s: u64,
    /// Connections served at once; past it a new connection is closed at once (and logged),
    /// so idle sockets cannot use up the process's open files.
    pub max_connections: usize,
    /// Unfinished uploads untouched for this long are removed, hours.
    pub upload_expiry_hours: u64,
    /// Uploads one token may hold at once, finished or not, until a submission uses them up.
    pub max_pending_uploads: usize,
    /// The declared lengths of those uploads added up, bytes.
    pub max_pending_bytes: u64,
    /// Every this many seconds every stored blob is hashed again, and the result shown by
    /// `/readyz` and the log; 0 turns the check off.
    pub blob_check_interval_s: u64,
    /// A sign-in session of the pages ends after this many hours without a request.
    pub session_idle_hours: u64,
    /// A sign-in session ends this many days after it was opened, however much it is used.
    pub session_max_days: u64,
    /// Contributions one token may submit in an hour (a sliding hour); each runs an ingest
    /// and the checks while other submissions wait. 0 means no limit.
    pub max_submissions_per_hour: usize,
    /// Log lines as JSON objects instead of text.
    pub log_json: bool,
    /// Accepted pixel sizes of a SHORT model view, `[width, height]`, for the coverage page
    /// and the checks of submitted views, in place of the store's own (`curator settings`);
    /// empty means the store's, else SPEC §2's full size and rendition.
    pub view_sizes: Vec<(u32, u32)>,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            max_upload_bytes: 4 * 1024 * 1024 * 1024,
            max_concurrent_uploads: 4,
            request_timeout_s: 600,
            max_json_bytes: 16 * 1024 * 1024,
            header_read_timeout_s: 30,
            // Well under the usual limit of 1,024 open files, which uploads and the store share.
            max_connections: 512,
            upload_expiry_hours: 72,
            // A contribution of a few thousand photos, or a handful of long journey videos.
            max_pending_uploads: 5_000,
            max_pending_bytes: 32 * 1024 * 1024 * 1024,
            blob_check_interval_s: 24 * 3600,
            // A working day, and a month before signing in with the token again.
            session_idle_hours: 12,
            session_max_days: 30,
            // Two a minute on average: far more than a person sends, few enough that one
            // token cannot keep the ingest queue busy.
            max_submissions_per_hour: 120,
            log_json: false,
            view_sizes: Vec::new(),
        }
    }
}

impl ServiceConfig {
    /// How long the pages' sign-in sessions last under this configuration.
    pub fn session_lifetime(&self) -> curator_schema::SessionLifetime {
        let hour = 3600u64;
        curator_schema::SessionLifetime::new(
            std::time::Duration::from_secs(self.session_idle_hours.saturating_mul(hour)),
            std::time::Duration::from_secs(self.session_max_days.saturating_mul(24 * hour)),
        )
    }

    /// The SHORT checks' settings under this configuration: the store's (`kept`) with what
    /// this configuration sets in their place.
    pub fn short_config(
        &self,
        kept: curator_validate::short::ShortConfig,
    ) -> curator_validate::short::ShortConfig {
        let mut config = kept;
        if !self.view_sizes.is_empty() {
            config.view_sizes = self.view_sizes.clone();
        }
        config
    }
}

/// A setting that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("reading the configuration file {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("configuration file {path}: {message}")]
    Parse { path: String, message: String },
    #[error("environment variable {name}={value:?}: {message}")]
    Env {
        name: &'static str,
        value: String,
        message: String,
    },
}

/// The environment variables read, with the setting each one sets.
pub const ENV_VARS: &[&str] = &[
    "CURATOR_ADDR",
    "CURATOR_MAX_UPLOAD_BYTES",
    "CURATOR_MAX_CONCURRENT_UPLOADS",
    "CURATOR_REQUEST_TIMEOUT_S",
    "CURATOR_MAX_JSON_BYTES",
    "CURATOR_HEADER_READ_TIMEOUT_S",
    "CURATOR_MAX_CONNECTIONS",
    "CURATOR_UPLOAD_EXPIRY_HOURS",
    "CURATOR_MAX_PENDING_UPLOADS",
    "CURATOR_MAX_PENDING_BYTES",
    "CURATOR_BLOB_CHECK_INTERVAL_S",
    "CURATOR_SESSION_IDLE_HOURS",
    "CURATOR_SESSION_MAX_DAYS",
    "CURATOR_MAX_SUBMISSIONS_PER_HOUR",
    "CURATOR_LOG_JSON",
];

impl ServiceConfig {
    /// Defaults, overridden by `file` when given, then by the environment.
    pub fn load(
        file: Option<&Path>,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<Self, ConfigError> {
        let mut config = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
                    path: path.display().to_string(),
                    source,
                })?;
                toml::from_str(&text).map_err(|e| ConfigError::Parse {
                    path: path.display().to_string(),
                    message: e.to_string(),
                })?
            }
            None => Self::default(),
        };
        config.apply_env(env)?;
        Ok(config)
    }

    fn apply_env(&mut self, env: impl Fn(&str) -> Option<String>) -> Result<(), ConfigError> {
        fn parse<T: std::str::FromStr>(
            name: &'static str,
            value: String,
            what: &str,
        ) -> Result<T, ConfigError> {
            value.trim().parse().map_err(|_| ConfigError::Env {
                name,
                message: format!("expected {what}"),
                value,
            })
        }
        for &name in ENV_VARS {
            let Some(value) = env(name) else { continue };
            match name {
                "CURATOR_ADDR" => self.addr = parse(name, value, "an address like 127.0.0.1:8080")?,
                "CURATOR_MAX_UPLOAD_BYTES" => {
                    self.max_upload_bytes = parse(name, value, "a number of bytes")?;
                }
                "CURATOR_MAX_CONCURRENT_UPLOADS" => {
                    self.max_concurrent_uploads = parse(name, value, "a whole number")?;
                }
                "CURATOR_REQUEST_TIMEOUT_S" => {
                    self.request_timeout_s = parse(name, value, "seconds")?;
                }
                "CURATOR_MAX_JSON_BYTES" => {
                    self.max_json_bytes = parse(name, value, "a number of bytes")?;
                }
                "CURATOR_HEADER_READ_TIMEOUT_S" => {
                    self.header_read_timeout_s = parse(name, value, "seconds")?;
                }
                "CURATOR_MAX_CONNECTIONS" => {
                    self.max_connections = parse(name, value, "a whole number")?;
                }
                "CURATOR_UPLOAD_EXPIRY_HOURS" => {
                    self.upload_expiry_hours = parse(name, value, "hours")?;
                }
                "CURATOR_MAX_PENDING_UPLOADS" => {
                    self.max_pending_uploads = parse(name, value, "a whole number")?;
                }
                "CURATOR_MAX_PENDING_BYTES" => {
                    self.max_pending_bytes = parse(name, value, "a number of bytes")?;
                }
                "CURATOR_BLOB_CHECK_INTERVAL_S" => {
                    self.blob_check_interval_s = parse(name, value, "seconds")?;
                }
                "CURATOR_SESSION_IDLE_HOURS" => {
                    self.session_idle_hours = parse(name, value, "hours")?;
                }
                "CURATOR_SESSION_MAX_DAYS" => {
                    self.session_max_days = parse(name, value, "days")?;
                }
                "CURATOR_MAX_SUBMISSIONS_PER_HOUR" => {
                    self.max_submissions_per_hour = parse(name, value, "a whole number")?;
                }
                "CURATOR_LOG_JSON" => self.log_json = parse(name, value, "true or false")?,
                _ => {}
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_then_environment() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("serve.toml");
        std::fs::write(
            &path,
            "max_upload_bytes = 1000\nmax_concurrent_uploads = 2\n",
        )
        .unwrap();
        let config = ServiceConfig::load(Some(&path), |name| {
            (name == "CURATOR_MAX_CONCURRENT_UPLOADS").then(|| "7".to_string())
        })
        .unwrap();
        assert_eq!(config.max_upload_bytes, 1000);
        assert_eq!(config.max_concurrent_uploads, 7);
        assert_eq!(config.request_timeout_s, 600);
    }

    #[test]
    fn session_and_submission_limits_come_from_the_file_and_the_environment() {
        let defaults = ServiceConfig::default();
        assert_eq!(
            (defaults.session_idle_hours, defaults.session_max_days),
            (12, 30)
        );
        assert_eq!(defaults.max_submissions_per_hour, 120);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("serve.toml");
        std::fs::write(
            &path,
            "session_idle_hours = 2\nsession_max_days = 7\nmax_submissions_per_hour = 5\n",
        )
        .unwrap();
        let config = ServiceConfig::load(Some(&path), |name| {
            (name == "CURATOR_SESSION_MAX_DAYS").then(|| "3".to_string())
        })
        .unwrap();
        assert_eq!(config.session_idle_hours, 2);
        assert_eq!(config.session_max_days, 3);
        assert_eq!(config.max_submissions_per_hour, 5);
        assert_eq!(
            config.session_lifetime(),
            curator_schema::SessionLifetime::new(
                std::time::Duration::from_secs(2 * 3600),
                std::time::Duration::from_secs(3 * 24 * 3600),
            )
        );
    }

    #[test]
    fn bad_settings_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("serve.toml");
        std::fs::write(&path, "max_upload_byte = 1000\n").unwrap();
        let error = ServiceConfig::load(Some(&path), |_| None).unwrap_err();
        assert!(error.to_string().contains("max_upload_byte"), "{error}");
        let error = ServiceConfig::load(None, |name| {
            (name == "CURATOR_ADDR").then(|| "nowhere".to_string())
        })
        .unwrap_err();
        assert!(error.to_string().contains("CURATOR_ADDR"), "{error}");
    }
}
