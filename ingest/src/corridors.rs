//! The RSM corridors catalogue, `corridors.csv` (SPEC §4): one surveyed length per corridor,
//! read strictly so that a typo in a length is refused with its line rather than stored.

use std::path::{Path, PathBuf};

use curator_schema::csv_lines::{self, Lines};

/// A `corridors.csv` that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum CorridorsError {
    #[error("reading {}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}:1: expected the header \"corridor,length_m\", found {found:?}", path.display())]
    Header { path: PathBuf, found: String },
    #[error("{}:{line}: expected corridor,length_m, found {found:?}", path.display())]
    Row {
        path: PathBuf,
        line: usize,
        found: String,
    },
    #[error("{}:{line}: length_m {found:?} is not a positive number of metres", path.display())]
    Length {
        path: PathBuf,
        line: usize,
        found: String,
    },
    /// A row the CSV reader refuses.
    #[error("{}:{line}: not valid CSV: {message}", path.display())]
    Csv {
        path: PathBuf,
        line: u64,
        message: String,
    },
}

/// Reads `corridors.csv` (`corridor,length_m`): every corridor with its surveyed length in
/// metres, in file order.
pub fn read_corridors_csv(path: &Path) -> Result<Vec<(String, f64)>, CorridorsError> {
    let text = std::fs::read_to_string(path).map_err(|source| CorridorsError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_corridors_csv(path, &text)
}

/// Parses the text of a `corridors.csv`; `path` only names it in errors. Fields may be
/// quoted (a corridor named `"C1, east wing"`), lines may end in CRLF, and a byte-order mark
/// before the header is ignored.
pub fn parse_corridors_csv(path: &Path, text: &str) -> Result<Vec<(String, f64)>, CorridorsError> {
    let (mut reader, mut lines) = csv_lines::reader(text);
    let not_csv = |lines: &mut Lines, error: csv::Error| CorridorsError::Csv {
        path: path.to_path_buf(),
        line: lines.of(error.position()),
        message: error.to_string(),
    };
    let mut records = reader.records();
    match records
        .next()
        .transpose()
        .map_err(|e| not_csv(&mut lines, e))?
    {
        Some(header) if header.iter().eq(["corridor", "length_m"]) => {}
        found => {
            return Err(CorridorsError::Header {
                path: path.to_path_buf(),
                found: found.as_ref().map(joined).unwrap_or_default(),
            });
        }
    }
    let mut corridors = Vec::new();
    for record in records {
        let record = record.map_err(|e| not_csv(&mut lines, e))?;
        let line = lines.of(record.position());
        let line = usize::try_from(line).unwrap_or(usize::MAX);
        if record.iter().all(str::is_empty) {
            continue;
        }
        let (Some(corridor), Some(length), 2) = (record.get(0), record.get(1), record.len()) else {
            return Err(CorridorsError::Row {
                path: path.to_path_buf(),
                line,
                found: joined(&record),
            });
        };
        let length_m = length
            .parse::<f64>()
            .ok()
            .filter(|l| l.is_finite() && *l > 0.0)
            .ok_or_else(|| CorridorsError::Length {
                path: path.to_path_buf(),
                line,
                found: length.to_string(),
            })?;
        corridors.push((corridor.to_string(), length_m));
    }
    Ok(corridors)
}

/// A row as it would be written back, for an error message.
fn joined(record: &csv::StringRecord) -> String {
    record.iter().collect::<Vec<_>>().join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_lengths_and_skips_blank_lines() {
        let text = "\u{feff}corridor,length_m\nC1, 52.5\n\nC2,10\n";
        let corridors = parse_corridors_csv(Path::new("corridors.csv"), text).unwrap();
        assert_eq!(corridors, vec![("C1".into(), 52.5), ("C2".into(), 10.0)]);
    }

    #[test]
    fn names_the_line_of_a_bad_length() {
        let text = "corridor,length_m\nC1,52.5\nC2,-3\n";
        let error = parse_corridors_csv(Path::new("corridors.csv"), text).unwrap_err();
        assert_eq!(
            error.to_string(),
            "corridors.csv:3: length_m \"-3\" is not a positive number of metres"
        );
    }

    #[test]
    fn reads_quoted_names_and_crlf_lines() {
        let text = "corridor,length_m\r\n\"C1, east wing\",52.5\r\n\"C2 \"\"old\"\"\",10\r\n";
        let corridors = parse_corridors_csv(Path::new("corridors.csv"), text).unwrap();
        assert_eq!(
            corridors,
            vec![("C1, east wing".into(), 52.5), ("C2 \"old\"".into(), 10.0)]
        );
    }

    #[test]
    fn names_the_line_of_a_row_with_a_third_field() {
        let text = "corridor,length_m\nC1,52.5\nC1, east wing,52.5\n";
        let error = parse_corridors_csv(Path::new("corridors.csv"), text).unwrap_err();
        assert_eq!(
            error.to_string(),
            "corridors.csv:3: expected corridor,length_m, found \"C1,east wing,52.5\""
        );
    }

    #[test]
    fn names_the_line_after_blank_lines_in_a_crlf_file() {
        let text = "corridor,length_m\r\nC1,52.5\r\n\r\n\r\nC2,none\r\n";
        let error = parse_corridors_csv(Path::new("corridors.csv"), text).unwrap_err();
        assert_eq!(
            error.to_string(),
            "corridors.csv:5: length_m \"none\" is not a positive number of metres"
        );
    }

    #[test]
    fn refuses_a_missing_header() {
        let error = parse_corridors_csv(Path::new("c.csv"), "C1,52.5\n").unwrap_err();
        assert_eq!(
            error.to_string(),
            "c.csv:1: expected the header \"corridor,length_m\", found \"C1,52.5\""
        );
    }
}
