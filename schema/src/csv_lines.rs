//! Line numbers of CSV records. The `csv` reader's own positions count from where it started
//! looking for a record, before the blank lines and the `\n` of a CRLF it then skips, so a
//! record after a blank line, or any record of a CRLF file, is given a line before its own.
//! [`Lines`] finds the line the record's first field is on. Every CSV that curator reads
//! strictly (`frames.csv`, `corridors.csv`, `products.csv`, predictions files) numbers its
//! records with it.

/// A reader of `text` as headerless, flexible CSV with trimmed fields (a byte-order mark
/// before the first line dropped), and the [`Lines`] that number its records.
pub fn reader(text: &str) -> (csv::Reader<&[u8]>, Lines<'_>) {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text).as_bytes();
    let reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text);
    (reader, Lines::new(text))
}

/// Finds the line of each record of one text, in order (a cursor: each look-up scans only
/// from the previous one, so a whole file costs one pass).
#[derive(Debug)]
pub struct Lines<'a> {
    text: &'a [u8],
    /// Byte offset scanned up to, and the line it is on.
    at: usize,
    line: u64,
}

impl<'a> Lines<'a> {
    pub fn new(text: &'a [u8]) -> Self {
        Self {
            text,
            at: 0,
            line: 1,
        }
    }

    /// The 1-based line of the record the reader placed at `position`.
    pub fn of(&mut self, position: Option<&csv::Position>) -> u64 {
        let Some(position) = position else {
            return self.line;
        };
        let mut start = usize::try_from(position.byte()).unwrap_or(usize::MAX);
        while matches!(self.text.get(start), Some(b'\r' | b'\n')) {
            start += 1;
        }
        let start = start.min(self.text.len());
        if start < self.at {
            // Not in order: count from the beginning again.
            (self.at, self.line) = (0, 1);
        }
        let newlines = self.text[self.at..start]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.line += u64::try_from(newlines).unwrap_or(u64::MAX);
        self.at = start;
        self.line
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(text: &[u8]) -> Vec<u64> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(text);
        let mut lines = Lines::new(text);
        reader
            .records()
            .map(|r| lines.of(r.unwrap().position()))
            .collect()
    }

    #[test]
    fn records_after_blank_lines_and_in_crlf_files_get_their_own_line() {
        assert_eq!(lines(b"a,b\n0,0\n1,1\n"), [1, 2, 3]);
        assert_eq!(lines(b"a,b\r\n0,0\r\n1,1\r\n"), [1, 2, 3]);
        assert_eq!(lines(b"a,b\n\n\n0,0\n\"x\ny\",1\n4,5\n"), [1, 4, 5, 7]);
        assert_eq!(lines(b"a,b\r\n\r\n0,0\r\n"), [1, 3]);
    }
}
