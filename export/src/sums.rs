//! The lines of `SHA256SUMS`, exactly as GNU coreutils' `sha256sum` writes and `sha256sum -c`
//! reads them: `<64 hex>  <path>`, and for a path holding a backslash, a newline or a
//! carriage return, a leading `\` with those written `\\`, `\n` and `\r`.

use curator_schema::Sha256;

/// One line of `SHA256SUMS`, with its newline.
pub fn sums_line(sha: &Sha256, path: &str) -> String {
    if !path.contains(['\\', '\n', '\r']) {
        return format!("{sha}  {path}\n");
    }
    let mut escaped = String::with_capacity(path.len() + 8);
    for c in path.chars() {
        match c {
            '\\' => escaped.push_str("\\\\"),
            '\n' => escaped.push_str("\\n"),
            '\r' => escaped.push_str("\\r"),
            other => escaped.push(other),
        }
    }
    format!("\\{sha}  {escaped}\n")
}

/// The hash and path of one line (without its newline), or why it is not one.
pub fn parse_sums_line(line: &str) -> Result<(&str, String), String> {
    let (escaped, line) = match line.strip_prefix('\\') {
        Some(rest) => (true, rest),
        None => (false, line),
    };
    let (hex, file) = line
        .split_once("  ")
        .ok_or_else(|| format!("expected `<sha256>  <path>`, found {line:?}"))?;
    if !escaped {
        return Ok((hex, file.to_owned()));
    }
    let mut path = String::with_capacity(file.len());
    let mut chars = file.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            path.push(c);
            continue;
        }
        match chars.next() {
            Some('\\') => path.push('\\'),
            Some('n') => path.push('\n'),
            Some('r') => path.push('\r'),
            other => {
                return Err(format!(
                    "{file:?} has `\\{}`, which is not an escape sha256sum writes",
                    other.map(String::from).unwrap_or_default()
                ));
            }
        }
    }
    Ok((hex, path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_with_newlines_round_trip_as_sha256sum_writes_them() {
        let sha = Sha256::of_bytes(b"x");
        assert_eq!(sums_line(&sha, "a/b.jpg"), format!("{sha}  a/b.jpg\n"));
        let odd = "v01/sighted/prd001/two\nlines\\and\rreturn.jpg";
        let line = sums_line(&sha, odd);
        assert_eq!(
            line,
            format!("\\{sha}  v01/sighted/prd001/two\\nlines\\\\and\\rreturn.jpg\n")
        );
        assert_eq!(line.matches('\n').count(), 1);
        let (hex, path) = parse_sums_line(line.trim_end_matches('\n')).unwrap();
        assert_eq!((hex, path.as_str()), (sha.to_string().as_str(), odd));
        assert!(parse_sums_line(&format!("\\{sha}  bad\\q")).is_err());
    }

    #[test]
    fn sha256sum_checks_an_escaped_line() {
        let dir = tempfile::tempdir().unwrap();
        let name = "two\nlines.txt";
        std::fs::write(dir.path().join(name), b"x").unwrap();
        let sums = sums_line(&Sha256::of_bytes(b"x"), name);
        std::fs::write(dir.path().join("SHA256SUMS"), sums).unwrap();
        let output = std::process::Command::new("sha256sum")
            .args(["-c", "--strict", "SHA256SUMS"])
            .current_dir(dir.path())
            .output()
            .expect("sha256sum runs");
        assert!(
            output.status.success(),
            "{}{}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
    }
}
