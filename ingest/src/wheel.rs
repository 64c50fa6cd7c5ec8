//! The surveyor-wheel log (`wheel.csv`, SPEC §4): a strict parser.

use std::path::{Path, PathBuf};

use serde::Serialize;

/// One sample of the wheel log, on the wheel's (NTP) clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WheelSample {
    /// 1-based line of the file the sample came from.
    pub line: u64,
    pub t_unix_ns: i64,
    /// The cumulative encoder count, when the log has a `ticks` column.
    pub ticks: Option<i64>,
    /// Distance along the path, metres (ticks × metres_per_tick for tick logs).
    pub distance_m: f64,
}

/// A parsed wheel log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WheelLog {
    /// The `# key: value` lines, in file order.
    pub metadata: Vec<(String, String)>,
    pub metres_per_tick: Option<f64>,
    pub samples: Vec<WheelSample>,
}

/// A wheel log that does not follow SPEC §4.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}:{line}: {message}")]
pub struct WheelLogError {
    pub path: PathBuf,
    /// 1-based line; 0 when the problem is the file as a whole (empty, unreadable).
    pub line: u64,
    pub message: String,
}

/// Parses the bytes of `wheel.csv`; `path` is only used in error messages.
pub fn parse_wheel_log(path: &Path, _bytes: &[u8]) -> Result<WheelLog, WheelLogError> {
    Err(WheelLogError {
        path: path.to_path_buf(),
        line: 0,
        message: "wheel logs are not read yet".into(),
    })
}
