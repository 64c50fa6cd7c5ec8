//! The RSM corridors catalogue, `corridors.csv` (SPEC §4): one surveyed length per corridor,
//! read strictly so that a typo in a length is refused with its line rather than stored.

use std::path::{Path, PathBuf};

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

/// Parses the text of a `corridors.csv`; `path` only names it in errors.
pub fn parse_corridors_csv(path: &Path, text: &str) -> Result<Vec<(String, f64)>, CorridorsError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, header))
            if header.trim().trim_start_matches('\u{feff}') == "corridor,length_m" => {}
        found => {
            return Err(CorridorsError::Header {
                path: path.to_path_buf(),
                found: found.map_or("", |(_, l)| l).to_string(),
            });
        }
    }
    let mut corridors = Vec::new();
    for (number, line) in lines {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let Some((corridor, length)) = line.split_once(',') else {
            return Err(CorridorsError::Row {
                path: path.to_path_buf(),
                line: number + 1,
                found: line.to_string(),
            });
        };
        let length_m = length
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|l| l.is_finite() && *l > 0.0)
            .ok_or_else(|| CorridorsError::Length {
                path: path.to_path_buf(),
                line: number + 1,
                found: length.to_string(),
            })?;
        corridors.push((corridor.trim().to_string(), length_m));
    }
    Ok(corridors)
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
    fn refuses_a_missing_header() {
        let error = parse_corridors_csv(Path::new("c.csv"), "C1,52.5\n").unwrap_err();
        assert_eq!(
            error.to_string(),
            "c.csv:1: expected the header \"corridor,length_m\", found \"C1,52.5\""
        );
    }
}
