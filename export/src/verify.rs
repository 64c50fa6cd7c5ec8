//! `curator verify DIR`: re-checks an export folder against its `SHA256SUMS`, naming every file
//! that changed, is missing, or is there without being listed.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Component, Path, PathBuf};

use curator_schema::Sha256;
use serde::Serialize;

#[derive(Debug, Clone, Default, Serialize)]
pub struct VerifyReport {
    pub dir: PathBuf,
    /// Files listed and checked.
    pub checked: usize,
    pub ok: usize,
    pub changed: Vec<Changed>,
    pub missing: Vec<String>,
    /// Files in the folder that `SHA256SUMS` does not list.
    pub unlisted: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Changed {
    pub path: String,
    pub expected: Sha256,
    pub found: Sha256,
}

impl VerifyReport {
    pub fn is_clean(&self) -> bool {
        self.changed.is_empty() && self.missing.is_empty() && self.unlisted.is_empty()
    }
}

#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    #[error("{0}: not an export folder (no SHA256SUMS in it)")]
    NoSums(PathBuf),
    #[error("{path}:{line}: {message}")]
    BadLine {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
}

/// Parses `SHA256SUMS` strictly: `<64 hex>  <relative path>` per line, escaped as
/// `sha256sum` escapes a path with a backslash or a line break.
fn parse_sums(path: &Path, text: &str) -> Result<Vec<(Sha256, String)>, VerifyError> {
    let mut entries = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let bad = |message: String| VerifyError::BadLine {
            path: path.to_path_buf(),
            line: n + 1,
            message,
        };
        if line.is_empty() {
            continue;
        }
        let (hex, file) = crate::sums::parse_sums_line(line).map_err(bad)?;
        let file = file.as_str();
        let sha: Sha256 = hex
            .parse()
            .map_err(|e| bad(format!("{hex:?} is not a SHA-256: {e}")))?;
        let relative = Path::new(file);
        if file.is_empty()
            || !relative
                .components()
                .all(|c| matches!(c, Component::Normal(_)))
        {
            return Err(bad(format!(
                "{file:?} is not a plain relative path inside the export"
            )));
        }
        entries.push((sha, file.to_string()));
    }
    Ok(entries)
}

fn walk(root: &Path, dir: &Path, out: &mut BTreeSet<String>) -> Result<(), VerifyError> {
    let io = |e: std::io::Error| VerifyError::Io {
        path: dir.to_path_buf(),
        message: e.to_string(),
    };
    let mut entries: Vec<_> = fs::read_dir(dir)
        .map_err(io)?
        .collect::<Result<_, _>>()
        .map_err(io)?;
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let path = entry.path();
        let kind = entry.file_type().map_err(io)?;
        if kind.is_dir() {
            walk(root, &path, out)?;
        } else if let Ok(relative) = path.strip_prefix(root) {
            let text: Vec<String> = relative
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            out.insert(text.join("/"));
        }
    }
    Ok(())
}

/// Checks every listed file's hash and looks for files that are not listed.
pub fn verify(dir: &Path) -> Result<VerifyReport, VerifyError> {
    let sums_path = dir.join("SHA256SUMS");
    let text = match fs::read_to_string(&sums_path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(VerifyError::NoSums(dir.to_path_buf()));
        }
        Err(e) => {
            return Err(VerifyError::Io {
                path: sums_path,
                message: e.to_string(),
            });
        }
    };
    let entries = parse_sums(&sums_path, &text)?;
    let mut report = VerifyReport {
        dir: dir.to_path_buf(),
        checked: entries.len(),
        ..VerifyReport::default()
    };
    let mut listed = BTreeSet::new();
    for (expected, file) in entries {
        listed.insert(file.clone());
        let path = dir.join(&file);
        match fs::File::open(&path) {
            Ok(handle) => {
                let (found, _) = Sha256::of_reader(handle).map_err(|e| VerifyError::Io {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
                if found == expected {
                    report.ok += 1;
                } else {
                    report.changed.push(Changed {
                        path: file,
                        expected,
                        found,
                    });
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => report.missing.push(file),
            Err(e) => {
                return Err(VerifyError::Io {
                    path,
                    message: e.to_string(),
                });
            }
        }
    }
    let mut present = BTreeSet::new();
    walk(dir, dir, &mut present)?;
    report.unlisted = present
        .into_iter()
        .filter(|p| p != "SHA256SUMS" && !listed.contains(p))
        .collect();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_changed_missing_and_unlisted_files() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        fs::create_dir_all(root.join("files")).unwrap();
        fs::write(root.join("files/a.txt"), b"alpha").unwrap();
        fs::write(root.join("files/b.txt"), b"beta").unwrap();
        let sums = format!(
            "{}  files/a.txt\n{}  files/b.txt\n{}  files/c.txt\n",
            Sha256::of_bytes(b"alpha"),
            Sha256::of_bytes(b"BETA"),
            Sha256::of_bytes(b"gamma")
        );
        fs::write(root.join("SHA256SUMS"), sums).unwrap();
        fs::write(root.join("extra.txt"), b"x").unwrap();
        let report = verify(root).unwrap();
        assert_eq!(report.checked, 3);
        assert_eq!(report.ok, 1);
        assert_eq!(report.changed.len(), 1);
        assert_eq!(report.changed[0].path, "files/b.txt");
        assert_eq!(report.missing, ["files/c.txt"]);
        assert_eq!(report.unlisted, ["extra.txt"]);
        assert!(!report.is_clean());
    }

    #[test]
    fn refuses_paths_that_leave_the_folder() {
        let error = parse_sums(
            Path::new("SHA256SUMS"),
            &format!("{}  ../etc/passwd\n", Sha256::of_bytes(b"")),
        )
        .unwrap_err();
        assert!(error.to_string().contains("SHA256SUMS:1"), "{error}");
    }
}
