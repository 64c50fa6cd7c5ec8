//! The surveyor-wheel log (`wheel.csv`, SPEC §4): a strict parser.
//!
//! The SPEC leaves some shapes open; this parser decides them strictly, so that a log is either
//! read exactly as written or rejected with the file, the line and the reason:
//!
//! - The file must be UTF-8 without a byte-order mark. Lines end in `\n` or `\r\n`.
//! - `#` lines come first, before the header, and each must be `# key: value` with a key of
//!   ASCII letters, digits, `_`, `-` or `.` and a non-empty value. A `#` line of any other form,
//!   or one after the header, is an error rather than a comment: a stray note in the middle of
//!   the rows is more likely a damaged file than a remark, and guessing is what SPEC §4 forbids.
//!   A key may appear once.
//! - Known keys are checked: `metres_per_tick` (a positive decimal, required when the data column
//!   is `ticks`) and `mode` (`per-sample` or `per-tick`, see [`WheelMode`]). Other keys are kept
//!   as they are. Without a `mode` line the form is inferred: a log whose count changes by
//!   exactly one tick every row, at irregular intervals, is per-tick; any other is per-sample.
//! - The header has exactly two columns, one time column (`t_unix_ns` or `t_unix_s`) and one
//!   data column (`ticks` or `distance_m`), in either order: the names say which is which, so
//!   the order carries no information worth rejecting a file over. Names are matched exactly
//!   (no spaces, no quotes, lower case).
//! - Every row has exactly two fields. Integers are `-?[0-9]+`; decimals are `-?[0-9]+` with an
//!   optional `.[0-9]+`, and no exponent, sign `+`, `nan` or `inf`. `t_unix_s` may carry at most
//!   9 decimals and is converted to integer nanoseconds digit by digit, never through a float.
//! - Rows are in non-decreasing time order (equal times are allowed: a per-tick logger may log
//!   two ticks within one clock step).
//! - Blank lines (empty or only spaces) are allowed only at the end of the file, where editors
//!   and loggers leave them; a blank line followed by more text is an error.
//! - A log without rows is an error (line 0: the file as a whole).

use std::fmt;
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

/// The time column of a log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeColumn {
    TUnixNs,
    TUnixS,
}

/// The data column of a log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DataColumn {
    Ticks,
    DistanceM,
}

/// How the logger wrote rows, from the optional `# mode:` metadata line, or inferred from the
/// rows where it is absent.
///
/// It matters only to gap detection: a per-sample logger writes a row at a fixed rate, so a
/// long interval between rows means lost data; a per-tick logger writes a row only when the
/// wheel turns, so a long interval between rows may just mean the wheel stood still.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WheelMode {
    /// One row per sample at a fixed rate.
    #[default]
    PerSample,
    /// One row per encoder tick (`# mode: per-tick`).
    PerTick,
}

/// A parsed wheel log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WheelLog {
    /// The `# key: value` lines, in file order.
    pub metadata: Vec<(String, String)>,
    pub metres_per_tick: Option<f64>,
    pub samples: Vec<WheelSample>,
    pub time_column: TimeColumn,
    pub data_column: DataColumn,
    pub mode: WheelMode,
    /// Whether `mode` was inferred from the rows because the log has no `# mode:` line.
    pub mode_inferred: bool,
}

impl WheelLog {
    /// The value of a metadata key, when present.
    pub fn metadata_value(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(found, _)| found == key)
            .map(|(_, value)| value.as_str())
    }
}

/// A wheel log that does not follow SPEC §4.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {}", .path.display(), LineSuffix(*.line), .message)]
pub struct WheelLogError {
    pub path: PathBuf,
    /// 1-based line; 0 when the problem is the file as a whole (empty, unreadable).
    pub line: u64,
    pub message: String,
}

/// `:N` after the path, or nothing for a problem of the whole file (line 0).
struct LineSuffix(u64);

impl fmt::Display for LineSuffix {
    fn fmt(&self, formatter: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            0 => Ok(()),
            line => write!(formatter, ":{line}"),
        }
    }
}

/// The largest step of one encoder tick a log may declare, metres.
const MAX_METRES_PER_TICK: f64 = 100.0;
/// The largest distance a row may reach, metres (a thousand kilometres): beyond it the numbers
/// are nonsense, and far beyond it they are no longer finite.
const MAX_DISTANCE_M: f64 = 1e6;

/// Parses the bytes of `wheel.csv`; `path` is only used in error messages.
pub fn parse_wheel_log(path: &Path, bytes: &[u8]) -> Result<WheelLog, WheelLogError> {
    let mut parser = WheelParser::new(path);
    if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
        return Err(parser.fail(
            1,
            "the file starts with a UTF-8 byte-order mark; save it as UTF-8 without one".into(),
        ));
    }

    if let Some(at) = bytes.iter().position(|&byte| byte == b'\r')
        && bytes.get(at + 1) != Some(&b'\n')
    {
        let line = 1 + bytes[..at].iter().filter(|&&byte| byte == b'\n').count() as u64;
        return Err(parser.fail(
            line,
            "a line ends in a carriage return alone (old Mac line ends); save the log with \
             \\n or \\r\\n line ends"
                .into(),
        ));
    }

    let mut first_blank: Option<u64> = None;
    let mut raw_lines = bytes.split(|&byte| byte == b'\n').peekable();
    let mut number = 0u64;
    while let Some(raw) = raw_lines.next() {
        number += 1;
        // The piece after a final newline is not a line.
        if raw.is_empty() && raw_lines.peek().is_none() {
            break;
        }
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let line = std::str::from_utf8(raw).map_err(|error| {
            parser.fail(
                number,
                format!(
                    "invalid UTF-8 at byte {} of the line",
                    error.valid_up_to() + 1
                ),
            )
        })?;

        if let Some(at) = line.find('\0') {
            return Err(parser.fail(
                number,
                format!(
                    "a NUL byte at byte {} of the line: the file is binary or damaged",
                    at + 1
                ),
            ));
        }
        if line.trim().is_empty() {
            first_blank.get_or_insert(number);
            continue;
        }
        if let Some(blank) = first_blank {
            return Err(parser.fail(
                blank,
                "blank line inside the log; blank lines are allowed only at the end".into(),
            ));
        }

        if let Some(rest) = line.strip_prefix('#') {
            parser.metadata_line(number, rest)?;
        } else if let Some(columns) = parser.header {
            parser.row(number, line, columns)?;
        } else {
            parser.header_line(number, line)?;
        }
    }
    parser.finish()
}

/// What [`parse_wheel_log`] has read so far, one line at a time.
struct WheelParser<'a> {
    /// The log's path, for error messages only.
    path: &'a Path,
    metadata: Vec<(String, String)>,
    /// The line of each entry of `metadata`, to name the first of a repeated key.
    metadata_lines: Vec<u64>,
    header: Option<Header>,
    samples: Vec<WheelSample>,
    /// The previous row's time, as written and as nanoseconds, for the order check.
    previous: Option<(u64, String, i64)>,
    metres_per_tick: Option<f64>,
    mode: Option<WheelMode>,
}

impl<'a> WheelParser<'a> {
    fn new(path: &'a Path) -> Self {
        WheelParser {
            path,
            metadata: Vec::new(),
            metadata_lines: Vec::new(),
            header: None,
            samples: Vec::new(),
            previous: None,
            metres_per_tick: None,
            mode: None,
        }
    }

    /// The error for `line` of this log.
    fn fail(&self, line: u64, message: String) -> WheelLogError {
        WheelLogError {
            path: self.path.to_path_buf(),
            line,
            message,
        }
    }

    /// Reads a `#` line; `rest` is the text after the `#`.
    fn metadata_line(&mut self, number: u64, rest: &str) -> Result<(), WheelLogError> {
        if self.header.is_some() {
            return Err(self.fail(
                number,
                "`#` line after the header; metadata lines must all come before it".into(),
            ));
        }
        let (key, value) = parse_metadata(rest).map_err(|message| self.fail(number, message))?;
        if let Some(at) = self.metadata.iter().position(|(found, _)| *found == key) {
            return Err(self.fail(
                number,
                format!(
                    "metadata key `{key}` repeated (first on line {})",
                    self.metadata_lines[at]
                ),
            ));
        }
        match key.as_str() {
            "metres_per_tick" => {
                let parsed = parse_decimal(&value)
                    .filter(|scale| *scale > 0.0)
                    .ok_or_else(|| {
                        self.fail(
                            number,
                            format!("metres_per_tick `{value}` is not a positive decimal number"),
                        )
                    })?;
                if parsed > MAX_METRES_PER_TICK {
                    return Err(self.fail(
                        number,
                        format!(
                            "metres_per_tick `{value}` is more than {MAX_METRES_PER_TICK} m: \
                             no surveyor wheel moves that far in one tick"
                        ),
                    ));
                }
                self.metres_per_tick = Some(parsed);
            }
            "mode" => {
                self.mode = Some(match value.as_str() {
                    "per-sample" => WheelMode::PerSample,
                    "per-tick" => WheelMode::PerTick,
                    other => {
                        return Err(self.fail(
                            number,
                            format!("mode `{other}` is not `per-sample` or `per-tick`"),
                        ));
                    }
                })
            }
            _ => {}
        }
        self.metadata.push((key, value));
        self.metadata_lines.push(number);
        Ok(())
    }

    /// Reads the header, the first line that is not a `#` line.
    fn header_line(&mut self, number: u64, line: &str) -> Result<(), WheelLogError> {
        let parsed = parse_header(line).map_err(|message| self.fail(number, message))?;
        if parsed.data == DataColumn::Ticks && self.metres_per_tick.is_none() {
            return Err(self.fail(
                number,
                "the data column is `ticks` but no `# metres_per_tick: <metres>` line \
                 before the header gives the scale"
                    .into(),
            ));
        }
        self.header = Some(parsed);
        Ok(())
    }

    /// Reads one row after the header.
    fn row(&mut self, number: u64, line: &str, columns: Header) -> Result<(), WheelLogError> {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != 2 {
            return Err(self.fail(
                number,
                format!(
                    "expected 2 fields ({}), found {}",
                    columns.names(),
                    fields.len()
                ),
            ));
        }
        let (time_text, data_text) = if columns.time_first {
            (fields[0], fields[1])
        } else {
            (fields[1], fields[0])
        };
        let t_unix_ns = match columns.time {
            TimeColumn::TUnixNs => parse_integer(time_text),
            TimeColumn::TUnixS => seconds_to_ns(time_text),
        }
        .ok_or_else(|| {
            let expected = match columns.time {
                TimeColumn::TUnixNs => "an integer number of nanoseconds",
                TimeColumn::TUnixS => "a decimal number of seconds with at most 9 decimals",
            };
            self.fail(
                number,
                format!("{} `{time_text}` is not {expected}", columns.time_name()),
            )
        })?;
        let (ticks, distance_m) = match columns.data {
            DataColumn::Ticks => {
                let ticks = parse_integer(data_text).ok_or_else(|| {
                    self.fail(number, format!("ticks `{data_text}` is not an integer"))
                })?;
                // The header check guarantees the scale is known here.
                let scale = self.metres_per_tick.unwrap_or(1.0);
                (Some(ticks), ticks as f64 * scale)
            }
            DataColumn::DistanceM => {
                let distance = parse_decimal(data_text).ok_or_else(|| {
                    self.fail(
                        number,
                        format!("distance_m `{data_text}` is not a decimal number"),
                    )
                })?;
                (None, distance)
            }
        };
        if distance_m.is_nan() || distance_m.abs() > MAX_DISTANCE_M {
            return Err(self.fail(
                number,
                format!(
                    "{} `{data_text}` is a distance of more than {MAX_DISTANCE_M} m; a journey \
                     along a corridor is far shorter",
                    columns.data_name()
                ),
            ));
        }
        if let Some((previous_line, previous_text, previous_ns)) = &self.previous
            && t_unix_ns < *previous_ns
        {
            return Err(self.fail(
                number,
                format!(
                    "time goes back from {previous_text} (line {previous_line}) to {time_text}"
                ),
            ));
        }
        self.previous = Some((number, time_text.to_owned(), t_unix_ns));
        self.samples.push(WheelSample {
            line: number,
            t_unix_ns,
            ticks,
            distance_m,
        });
        Ok(())
    }

    /// The checks on the log as a whole, once every line is read.
    fn finish(self) -> Result<WheelLog, WheelLogError> {
        let Some(columns) = self.header else {
            return Err(self.fail(0, "empty log: no header line".into()));
        };
        if self.samples.is_empty() {
            return Err(self.fail(0, "empty log: a header but no rows".into()));
        }
        let mode_inferred = self.mode.is_none();
        let mode = self.mode.unwrap_or_else(|| infer_mode(&self.samples));
        Ok(WheelLog {
            metadata: self.metadata,
            metres_per_tick: self.metres_per_tick,
            samples: self.samples,
            time_column: columns.time,
            data_column: columns.data,
            mode,
            mode_inferred,
        })
    }
}

/// Rows needed before a log without `# mode:` can be taken for a per-tick log.
const INFER_MIN_ROWS: usize = 10;
/// Coefficient of variation of the row intervals above which rows are irregularly spaced.
const INFER_IRREGULAR_CV: f64 = 0.5;

/// The form of a log that does not declare it (SPEC §4): a per-tick logger writes a row each
/// time the encoder moves, so its count changes by exactly one tick every row (but for a row
/// at start and stop), never repeats, and the rows come at irregular intervals (close together at speed, far apart when the
/// wheel stands still). Anything else is read as one row per sample at a fixed rate.
fn infer_mode(samples: &[WheelSample]) -> WheelMode {
    if samples.len() < INFER_MIN_ROWS {
        return WheelMode::PerSample;
    }
    // Loggers often write a row when they start and when they stop, at the count of the
    // moment: the first and the last step may stand still.
    let steps: Vec<Option<u64>> = samples
        .windows(2)
        .map(|pair| Some(pair[0].ticks?.abs_diff(pair[1].ticks?)))
        .collect();
    let last = steps.len() - 1;
    let one_tick_steps = steps.iter().enumerate().all(|(k, step)| match step {
        Some(1) => true,
        Some(0) => k == 0 || k == last,
        _ => false,
    });
    if !one_tick_steps {
        return WheelMode::PerSample;
    }
    let intervals: Vec<f64> = samples
        .windows(2)
        .map(|pair| (i128::from(pair[1].t_unix_ns) - i128::from(pair[0].t_unix_ns)) as f64)
        .collect();
    let mean = intervals.iter().sum::<f64>() / intervals.len() as f64;
    let variance =
        intervals.iter().map(|i| (i - mean).powi(2)).sum::<f64>() / intervals.len() as f64;
    if mean > 0.0 && variance.sqrt() / mean > INFER_IRREGULAR_CV {
        WheelMode::PerTick
    } else {
        WheelMode::PerSample
    }
}

#[derive(Debug, Clone, Copy)]
struct Header {
    time: TimeColumn,
    data: DataColumn,
    time_first: bool,
}

impl Header {
    fn time_name(&self) -> &'static str {
        match self.time {
            TimeColumn::TUnixNs => "t_unix_ns",
            TimeColumn::TUnixS => "t_unix_s",
        }
    }

    fn data_name(&self) -> &'static str {
        match self.data {
            DataColumn::Ticks => "ticks",
            DataColumn::DistanceM => "distance_m",
        }
    }

    fn names(&self) -> String {
        if self.time_first {
            format!("{},{}", self.time_name(), self.data_name())
        } else {
            format!("{},{}", self.data_name(), self.time_name())
        }
    }
}

const EXPECTED_COLUMNS: &str =
    "expected a time column (t_unix_ns or t_unix_s) and a data column (ticks or distance_m)";

fn parse_header(line: &str) -> Result<Header, String> {
    let names: Vec<&str> = line.split(',').collect();
    let mut time: Option<(usize, TimeColumn)> = None;
    let mut data: Option<(usize, DataColumn)> = None;
    for (position, name) in names.iter().enumerate() {
        match *name {
            "t_unix_ns" | "t_unix_s" => {
                if time.is_some() {
                    return Err(format!(
                        "header `{line}` has two time columns; {EXPECTED_COLUMNS}"
                    ));
                }
                let column = if *name == "t_unix_ns" {
                    TimeColumn::TUnixNs
                } else {
                    TimeColumn::TUnixS
                };
                time = Some((position, column));
            }
            "ticks" | "distance_m" => {
                if data.is_some() {
                    return Err(format!(
                        "header `{line}` has two data columns; {EXPECTED_COLUMNS}"
                    ));
                }
                let column = if *name == "ticks" {
                    DataColumn::Ticks
                } else {
                    DataColumn::DistanceM
                };
                data = Some((position, column));
            }
            other => {
                return Err(format!(
                    "unknown column `{other}` in header `{line}`; {EXPECTED_COLUMNS}"
                ));
            }
        }
    }
    match (time, data) {
        (Some((time_at, time)), Some((_, data))) => Ok(Header {
            time,
            data,
            time_first: time_at == 0,
        }),
        (None, _) => Err(format!(
            "header `{line}` has no time column; {EXPECTED_COLUMNS}"
        )),
        (_, None) => Err(format!(
            "header `{line}` has no data column; {EXPECTED_COLUMNS}"
        )),
    }
}

/// Splits the text after `#` into key and value.
fn parse_metadata(rest: &str) -> Result<(String, String), String> {
    let form = "a `#` line must be metadata in the form `# key: value`";
    let Some((key, value)) = rest.split_once(':') else {
        return Err(format!("{form}; found `#{rest}`"));
    };
    let key = key.trim();
    let value = value.trim();
    let key_ok = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if !key_ok {
        return Err(format!(
            "{form}, with a key of letters, digits, `_`, `-` or `.`; found key `{key}`"
        ));
    }
    if value.is_empty() {
        return Err(format!("{form}; the value of `{key}` is empty"));
    }
    Ok((key.to_owned(), value.to_owned()))
}

/// `-?[0-9]+`, within `i64`.
fn parse_integer(text: &str) -> Option<i64> {
    let digits = text.strip_prefix('-').unwrap_or(text);
    if digits.is_empty() || !digits.bytes().all(|byte| byte.is_ascii_digit()) {
        return None;
    }
    text.parse().ok()
}

/// Splits `-?[0-9]+(\.[0-9]+)?` into sign, integer digits and fraction digits.
fn split_decimal(text: &str) -> Option<(bool, &str, &str)> {
    let (negative, unsigned) = match text.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, text),
    };
    let (whole, fraction) = match unsigned.split_once('.') {
        Some((whole, fraction)) => {
            if fraction.is_empty() {
                return None;
            }
            (whole, fraction)
        }
        None => (unsigned, ""),
    };
    let digits = |part: &str| part.bytes().all(|byte| byte.is_ascii_digit());
    if whole.is_empty() || !digits(whole) || !digits(fraction) {
        return None;
    }
    Some((negative, whole, fraction))
}

/// A decimal in the strict form of [`split_decimal`], as `f64`.
fn parse_decimal(text: &str) -> Option<f64> {
    split_decimal(text)?;
    text.parse().ok().filter(|value: &f64| value.is_finite())
}

/// Decimal seconds to integer nanoseconds, exactly: digits are combined as integers, so
/// `1305031098.6659` becomes `1305031098665900000` and not the nearest double times 1e9.
fn seconds_to_ns(text: &str) -> Option<i64> {
    let (negative, whole, fraction) = split_decimal(text)?;
    if fraction.len() > 9 {
        return None;
    }
    let seconds: i64 = whole.parse().ok()?;
    let mut nanos: i64 = if fraction.is_empty() {
        0
    } else {
        fraction.parse().ok()?
    };
    for _ in fraction.len()..9 {
        nanos *= 10;
    }
    let magnitude = seconds.checked_mul(1_000_000_000)?.checked_add(nanos)?;
    Some(if negative { -magnitude } else { magnitude })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<WheelLog, WheelLogError> {
        parse_wheel_log(Path::new("j/wheel.csv"), text.as_bytes())
    }

    #[test]
    fn the_form_is_inferred_only_where_it_is_not_declared() {
        // One tick a row at irregular intervals: per-tick.
        let mut rows = String::from("# metres_per_tick: 0.1\nt_unix_ns,ticks\n");
        let mut t = 1_000_000_000i64;
        for k in 0..20 {
            t += if k % 5 == 0 {
                3_000_000_000
            } else {
                90_000_000
            };
            rows.push_str(&format!("{t},{k}\n"));
        }
        let log = parse(&rows).unwrap();
        assert_eq!((log.mode, log.mode_inferred), (WheelMode::PerTick, true));
        // Declared, the declaration wins.
        let declared = rows.replacen("t_unix_ns", "# mode: per-sample\nt_unix_ns", 1);
        let log = parse(&declared).unwrap();
        assert_eq!((log.mode, log.mode_inferred), (WheelMode::PerSample, false));
        // A repeated count between moves is a periodic sampler's standing still.
        let repeated = rows.replacen(",5\n", ",4\n", 1);
        assert_eq!(parse(&repeated).unwrap().mode, WheelMode::PerSample);
        // Evenly spaced single ticks are a fixed-rate sampler at walking pace.
        let mut even = String::from("# metres_per_tick: 0.1\nt_unix_ns,ticks\n");
        for k in 0..20i64 {
            even.push_str(&format!("{},{k}\n", 1_000_000_000 + k * 100_000_000));
        }
        assert_eq!(parse(&even).unwrap().mode, WheelMode::PerSample);
    }

    #[test]
    fn reads_the_spec_example() {
        let log = parse(
            "# source: surveyor wheel on Raspberry Pi, clock NTP\n\
             # metres_per_tick: 0.1\n\
             t_unix_ns,ticks\n\
             1426000589539769088,0\n\
             1426000589559769088,0\n\
             1426000589579769088,1\n",
        )
        .unwrap();
        assert_eq!(log.metres_per_tick, Some(0.1));
        assert_eq!(
            log.metadata_value("source"),
            Some("surveyor wheel on Raspberry Pi, clock NTP")
        );
        assert_eq!(log.time_column, TimeColumn::TUnixNs);
        assert_eq!(log.data_column, DataColumn::Ticks);
        assert_eq!(log.mode, WheelMode::PerSample);
        assert_eq!(log.samples.len(), 3);
        assert_eq!(
            log.samples[2],
            WheelSample {
                line: 6,
                t_unix_ns: 1_426_000_589_579_769_088,
                ticks: Some(1),
                distance_m: 0.1,
            }
        );
    }

    #[test]
    fn reads_seconds_exactly_crlf_either_column_order_and_trailing_blank_lines() {
        let log = parse(
            "# mode: per-tick\r\ndistance_m,t_unix_s\r\n0.0,1305031098.6659\r\n\
             0.25,1305031098.6659\r\n-0.5,1305031098.000000001\r\n\r\n\n",
        );
        // The third row goes back in time: equal times are fine, earlier ones are not.
        let error = log.unwrap_err();
        assert_eq!(error.line, 5);
        assert!(
            error
                .message
                .contains("time goes back from 1305031098.6659 (line 4) to 1305031098.000000001"),
            "{error}"
        );

        let log = parse(
            "# mode: per-tick\r\ndistance_m,t_unix_s\r\n0.0,1305031098.6659\r\n\
             0.25,1305031098.6659\r\n-0.5,1305031099.000000001\r\n\r\n\n",
        )
        .unwrap();
        assert_eq!(log.mode, WheelMode::PerTick);
        assert_eq!(log.data_column, DataColumn::DistanceM);
        let times: Vec<i64> = log.samples.iter().map(|s| s.t_unix_ns).collect();
        assert_eq!(
            times,
            [
                1_305_031_098_665_900_000,
                1_305_031_098_665_900_000,
                1_305_031_099_000_000_001
            ]
        );
        assert_eq!(log.samples[2].distance_m, -0.5);
        assert_eq!(log.samples[2].ticks, None);
    }

    #[test]
    fn seconds_convert_without_float_rounding() {
        assert_eq!(seconds_to_ns("0.1"), Some(100_000_000));
        assert_eq!(seconds_to_ns("-1.5"), Some(-1_500_000_000));
        assert_eq!(seconds_to_ns("12"), Some(12_000_000_000));
        assert_eq!(seconds_to_ns("1.123456789"), Some(1_123_456_789));
        assert_eq!(seconds_to_ns("1.1234567891"), None);
        // 0.3 is not a double; through f64 it would come out as 299999999 or 300000000.000001.
        assert_eq!(
            seconds_to_ns("1426000589.3"),
            Some(1_426_000_589_300_000_000)
        );
        assert_eq!(seconds_to_ns("99999999999.0"), None);
    }

    #[test]
    fn error_display_names_file_and_line() {
        let error = parse("t_unix_ns,distance_m\n1,x\n").unwrap_err();
        assert_eq!(
            error.to_string(),
            "j/wheel.csv:2: distance_m `x` is not a decimal number"
        );
        let error = parse("").unwrap_err();
        assert_eq!(error.to_string(), "j/wheel.csv: empty log: no header line");
    }

    /// Malformed logs: (what, bytes, expected line, fragment of the message).
    const MALFORMED: &[(&str, &[u8], u64, &str)] = &[
        ("empty file", b"", 0, "empty log: no header"),
        ("only metadata", b"# metres_per_tick: 0.1\n", 0, "no header"),
        (
            "header only",
            b"t_unix_ns,distance_m\n",
            0,
            "a header but no rows",
        ),
        ("blank lines only", b"\n\n", 0, "no header"),
        (
            "byte-order mark",
            b"\xEF\xBB\xBFt_unix_ns,distance_m\n1,0\n",
            1,
            "byte-order mark",
        ),
        (
            "invalid utf-8 in a row",
            b"t_unix_ns,distance_m\n1,0\n2,\xFF\n",
            3,
            "invalid UTF-8 at byte 3",
        ),
        (
            "invalid utf-8 in metadata",
            b"# source: caf\xE9\nt_unix_ns,distance_m\n1,0\n",
            1,
            "invalid UTF-8",
        ),
        (
            "time goes back",
            b"t_unix_ns,distance_m\n100,0\n200,0.1\n150,0.2\n",
            4,
            "time goes back from 200 (line 3) to 150",
        ),
        (
            "ticks without metres_per_tick",
            b"# source: pi\nt_unix_ns,ticks\n1,0\n",
            2,
            "no `# metres_per_tick",
        ),
        (
            "metres_per_tick zero",
            b"# metres_per_tick: 0\nt_unix_ns,ticks\n1,0\n",
            1,
            "metres_per_tick `0` is not a positive decimal",
        ),
        (
            "metres_per_tick with a unit",
            b"# metres_per_tick: 0.1 m\nt_unix_ns,ticks\n1,0\n",
            1,
            "metres_per_tick `0.1 m`",
        ),
        (
            "unparsable ticks",
            b"# metres_per_tick: 0.1\nt_unix_ns,ticks\n1,0\n2,1.5\n",
            4,
            "ticks `1.5` is not an integer",
        ),
        (
            "unparsable nanoseconds",
            b"t_unix_ns,distance_m\n1426000589.5,0\n",
            2,
            "t_unix_ns `1426000589.5` is not an integer",
        ),
        (
            "nanoseconds beyond i64",
            b"t_unix_ns,distance_m\n99999999999999999999,0\n",
            2,
            "t_unix_ns `99999999999999999999`",
        ),
        (
            "seconds with an exponent",
            b"t_unix_s,distance_m\n1.4e9,0\n",
            2,
            "t_unix_s `1.4e9` is not a decimal number of seconds",
        ),
        (
            "seconds with 10 decimals",
            b"t_unix_s,distance_m\n1.0000000001,0\n",
            2,
            "at most 9 decimals",
        ),
        (
            "distance nan",
            b"t_unix_s,distance_m\n1.0,nan\n",
            2,
            "distance_m `nan` is not a decimal",
        ),
        (
            "distance with a space",
            b"t_unix_s,distance_m\n1.0, 0.5\n",
            2,
            "distance_m ` 0.5`",
        ),
        (
            "empty field",
            b"t_unix_s,distance_m\n1.0,\n",
            2,
            "distance_m `` is not",
        ),
        (
            "three fields",
            b"t_unix_s,distance_m\n1.0,0.5,7\n",
            2,
            "expected 2 fields (t_unix_s,distance_m), found 3",
        ),
        (
            "one field",
            b"t_unix_s,distance_m\n1.0\n",
            2,
            "expected 2 fields",
        ),
        (
            "unknown column",
            b"timestamp,distance_m\n1.0,0\n",
            1,
            "unknown column `timestamp`",
        ),
        (
            "header with spaces",
            b"t_unix_s, distance_m\n1.0,0\n",
            1,
            "unknown column ` distance_m`",
        ),
        (
            "no data column",
            b"t_unix_s\n1.0\n",
            1,
            "has no data column",
        ),
        (
            "no time column",
            b"distance_m\n1.0\n",
            1,
            "has no time column",
        ),
        (
            "two time columns",
            b"t_unix_s,t_unix_ns\n1.0,1\n",
            1,
            "two time columns",
        ),
        (
            "two data columns",
            b"ticks,distance_m,t_unix_s\n",
            1,
            "two data columns",
        ),
        (
            "three columns",
            b"t_unix_s,distance_m,speed\n",
            1,
            "unknown column `speed`",
        ),
        (
            "comment without key",
            b"# ground truth trajectory\nt_unix_s,distance_m\n1.0,0\n",
            1,
            "`# key: value`; found `# ground truth trajectory`",
        ),
        (
            "key with a space",
            b"# file name: x\nt_unix_s,distance_m\n1.0,0\n",
            1,
            "found key `file name`",
        ),
        (
            "empty value",
            b"# source:\nt_unix_s,distance_m\n1.0,0\n",
            1,
            "the value of `source` is empty",
        ),
        (
            "repeated key",
            b"# metres_per_tick: 0.1\n# metres_per_tick: 0.2\nt_unix_ns,ticks\n1,0\n",
            2,
            "metadata key `metres_per_tick` repeated (first on line 1)",
        ),
        (
            "unknown mode",
            b"# mode: sometimes\nt_unix_s,distance_m\n1.0,0\n",
            1,
            "mode `sometimes`",
        ),
        (
            "metadata after the header",
            b"t_unix_s,distance_m\n1.0,0\n# note: x\n2.0,0\n",
            3,
            "after the header",
        ),
        (
            "blank line inside",
            b"t_unix_s,distance_m\n1.0,0\n\n2.0,0\n",
            3,
            "blank line inside the log",
        ),
        (
            "blank line before the header",
            b"# source: x\n   \nt_unix_s,distance_m\n1.0,0\n",
            2,
            "blank line inside the log",
        ),
        (
            "plus sign",
            b"t_unix_s,distance_m\n+1.0,0\n",
            2,
            "t_unix_s `+1.0`",
        ),
        (
            "trailing dot",
            b"t_unix_s,distance_m\n1.,0\n",
            2,
            "t_unix_s `1.`",
        ),
        (
            "lone carriage return as separator",
            b"t_unix_s,distance_m\r1.0,0\n",
            1,
            "carriage return alone",
        ),
        (
            "old Mac line ends throughout",
            b"# metres_per_tick: 0.1\rt_unix_ns,ticks\r1,0\r2,1\r",
            1,
            "carriage return alone",
        ),
        (
            "NUL bytes in a row",
            b"t_unix_ns,distance_m\n1,0\n2\x00\x00,1\n",
            3,
            "NUL byte at byte 2 of the line",
        ),
        (
            "a tick of 10^300 metres",
            b"# metres_per_tick: 1000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\nt_unix_ns,ticks\n1,0\n",
            1,
            "more than 100 m",
        ),
        (
            "a distance beyond any corridor",
            b"t_unix_ns,distance_m\n1,0\n2,123456789012\n",
            3,
            "distance_m `123456789012` is a distance of more than",
        ),
    ];

    #[test]
    fn malformed_logs_are_rejected_with_line_and_reason() {
        for (what, bytes, line, fragment) in MALFORMED {
            let error = parse_wheel_log(Path::new("wheel.csv"), bytes)
                .expect_err(&format!("{what}: should be rejected"));
            assert_eq!(error.line, *line, "{what}: {error}");
            assert!(
                error.message.contains(fragment),
                "{what}: expected `{fragment}` in `{}`",
                error.message
            );
            assert_eq!(error.path, Path::new("wheel.csv"));
            // Messages are lower-case and end without a period (STYLE.md).
            assert!(!error.message.ends_with('.'), "{what}: {error}");
            assert!(
                !error.message.starts_with(|c: char| c.is_uppercase()),
                "{what}: {error}"
            );
        }
    }

    /// Converts a TUM timestamp file (`timestamp ...` per line, `#` comments, header lines) into
    /// a wheel log: the timestamp column becomes `t_unix_s` exactly as written, and the distance
    /// is made up (1.3 m/s × row number × mean interval, quantised to ticks of 0.1 m).
    fn tum_to_wheel_log(text: &str) -> (String, Vec<String>) {
        let stamps: Vec<String> = text
            .lines()
            .filter(|line| line.starts_with(|c: char| c.is_ascii_digit()))
            .map(|line| line.split_whitespace().next().unwrap().to_owned())
            .collect();
        let mut out =
            String::from("# source: TUM RGB-D fr1/xyz timestamps\n# metres_per_tick: 0.1\n");
        out.push_str("t_unix_s,ticks\n");
        for (row, stamp) in stamps.iter().enumerate() {
            out.push_str(&format!("{stamp},{}\n", row * 13 / 30));
        }
        (out, stamps)
    }

    fn third_party(path: &str) -> String {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/third-party");
        std::fs::read_to_string(root.join(path)).unwrap()
    }

    #[test]
    fn real_irregular_timestamps_parse_exactly() {
        for (file, rows, min_dt_ns, max_dt_ns) in [
            (
                "MichaelGrupp-evo/test/data/freiburg1_xyz-groundtruth.txt",
                3000,
                7_700_000,
                110_000_000,
            ),
            (
                "Khashayar-Gh-RGBD_Localization/rgb.txt",
                798,
                27_000_000,
                42_000_000,
            ),
        ] {
            let (csv, stamps) = tum_to_wheel_log(&third_party(file));
            let log = parse(&csv).unwrap_or_else(|error| panic!("{file}: {error}"));
            assert_eq!(log.samples.len(), rows, "{file}");
            // Every time is the written decimal, digit for digit.
            for (sample, stamp) in log.samples.iter().zip(&stamps) {
                let (whole, fraction) = stamp.split_once('.').unwrap();
                let expected: i64 = format!("{whole}{fraction:0<9}").parse().unwrap();
                assert_eq!(sample.t_unix_ns, expected, "{file} line {}", sample.line);
            }
            let steps: Vec<i64> = log
                .samples
                .windows(2)
                .map(|pair| pair[1].t_unix_ns - pair[0].t_unix_ns)
                .collect();
            let (min, max) = (*steps.iter().min().unwrap(), *steps.iter().max().unwrap());
            assert!(
                (min_dt_ns..=min_dt_ns + 1_000_000).contains(&min)
                    && (max_dt_ns - 1_500_000..=max_dt_ns + 1_000_000).contains(&max),
                "{file}: steps {min}..{max} ns"
            );
            assert_eq!(log.samples[0].line, 4);
        }
    }

    #[test]
    fn real_log_with_its_own_header_is_rejected_where_it_departs_from_the_spec() {
        // The TUM file as it is: a comment line without `key: value` is not metadata.
        let text = third_party("MichaelGrupp-evo/test/data/freiburg1_xyz-groundtruth.txt");
        let error = parse(&text).unwrap_err();
        assert_eq!(error.line, 1);
        assert!(error.message.contains("`# key: value`"), "{error}");
        // And with its comments removed, the space-separated header is an unknown column.
        let body: String = text
            .lines()
            .filter(|line| !line.starts_with('#'))
            .map(|line| format!("{line}\n"))
            .collect();
        let error = parse(&body).unwrap_err();
        assert_eq!(error.line, 1);
        assert!(
            error
                .message
                .contains("unknown column `1305031098.6659 1.3563"),
            "{error}"
        );
    }
}
