//! Where a JPEG's primary picture ends: the one rule that the metadata reader (`ingest`) and
//! the privacy stripper (`export`) share. The reader accepts a file only when its primary
//! picture is whole, and the stripper drops what follows that picture; when the two placed the
//! end in different places, a file the reader accepted could be released cut short.
//!
//! The walk starts at the first byte of the first scan's entropy-coded data and follows the
//! picture as a decoder reads it. In entropy-coded data an `FF` is a stuffed zero (`FF 00`), a
//! restart marker (`FF D0` to `FF D7`), fill before a marker, or the marker that ends the data.
//! That marker may start the next scan (SOS, in progressive and multi-scan files) or a segment
//! allowed between scans (tables, the restart interval, DNL, comments, APPn), whose length is
//! followed. The end-of-image marker (EOI) that comes next ends the primary picture; what
//! follows it (a phone's MPF preview or depth map, a motion-photo video) belongs to no picture
//! a decoder shows. Any other marker (the SOI of a second picture, a frame header, a reserved
//! code) cannot continue a picture, and libjpeg stops there with an error: the primary picture
//! is cut short where it appears, whatever follows it.
//!
//! The walk is fed the file in pieces, so that a reader working through seeks and one holding
//! the whole file in memory run the same code.

const SOS: u8 = 0xDA;

/// How a JPEG's primary picture ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PrimaryEnd {
    /// The end-of-image marker starts at byte `at`: the picture is everything before it and the
    /// marker's two bytes. `scan_bytes` counts the entropy-coded data of all its scans (not the
    /// headers and tables between them, nor fill bytes before a marker).
    Eoi { at: u64, scan_bytes: u64 },
    /// A marker that cannot continue a picture starts at byte `at`, where scan data or the
    /// segments between scans should go on: the picture is cut short there.
    Interrupted { marker: u8, at: u64 },
    /// The segment between scans whose marker starts at byte `at` declares a length below its
    /// own two bytes: the picture cannot be followed past it.
    BadLength { marker: u8, at: u64, length: u16 },
    /// The file ends inside the picture, before its end-of-image marker.
    EndOfFile,
}

impl PrimaryEnd {
    /// The first byte that is not part of the primary picture, in a file of `len` bytes.
    pub fn boundary(&self, len: u64) -> u64 {
        match *self {
            PrimaryEnd::Eoi { at, .. } => at + 2,
            PrimaryEnd::Interrupted { at, .. } | PrimaryEnd::BadLength { at, .. } => at,
            PrimaryEnd::EndOfFile => len,
        }
        .min(len)
    }
}

/// Where the primary picture of `file` ends, its first scan's entropy-coded data starting at
/// byte `data_start`.
pub fn primary_end(file: &[u8], data_start: u64) -> PrimaryEnd {
    let mut walk = ScanWalk::new(data_start);
    loop {
        let rest = usize::try_from(walk.position())
            .ok()
            .and_then(|at| file.get(at..))
            .unwrap_or_default();
        if rest.is_empty() {
            return PrimaryEnd::EndOfFile;
        }
        if let Some(end) = walk.feed(rest) {
            return end;
        }
    }
}

/// The walk over the scans of a primary picture, fed the file in pieces of any size: feed it
/// the bytes from [`ScanWalk::position`] on until it answers; when the file ends first, the
/// picture ends with it ([`PrimaryEnd::EndOfFile`]).
#[derive(Debug, Clone)]
pub struct ScanWalk {
    position: u64,
    state: State,
    scan_bytes: u64,
}

#[derive(Debug, Clone, Copy)]
enum State {
    /// In entropy-coded data.
    Entropy,
    /// Right after an `FF` in entropy-coded data.
    EntropyFf,
    /// After a segment between scans, where a marker should come.
    Between,
    /// Right after an `FF` between segments.
    BetweenFf,
    /// At the first byte of the length of the segment whose marker starts at `at`.
    LengthHigh { marker: u8, at: u64 },
    /// At its second byte.
    LengthLow { marker: u8, at: u64, high: u8 },
    /// Inside the payload of a segment, which ends before byte `end`.
    Payload { marker: u8, end: u64 },
}

impl ScanWalk {
    /// A walk from the first byte of the first scan's entropy-coded data.
    pub fn new(data_start: u64) -> Self {
        ScanWalk {
            position: data_start,
            state: State::Entropy,
            scan_bytes: 0,
        }
    }

    /// The offset of the next byte the walk needs. After a segment is skipped it may lie past
    /// the end of the bytes fed so far, or past the end of the file.
    pub fn position(&self) -> u64 {
        self.position
    }

    /// Walks `bytes`, the bytes of the file from [`ScanWalk::position`] on. Answers how the
    /// primary picture ends when that is within them; otherwise the walk goes on from the new
    /// position.
    pub fn feed(&mut self, bytes: &[u8]) -> Option<PrimaryEnd> {
        let start = self.position;
        let mut i = 0;
        while i < bytes.len() {
            let at = start + i as u64;
            match self.state {
                State::Entropy => match bytes[i..].iter().position(|&b| b == 0xFF) {
                    Some(ff) => {
                        i += ff + 1;
                        self.scan_bytes += ff as u64 + 1;
                        self.state = State::EntropyFf;
                    }
                    None => {
                        self.scan_bytes += (bytes.len() - i) as u64;
                        i = bytes.len();
                    }
                },
                State::EntropyFf => {
                    let code = bytes[i];
                    i += 1;
                    match code {
                        // A stuffed zero or a restart marker: the data goes on.
                        0x00 | 0xD0..=0xD7 => {
                            self.scan_bytes += 1;
                            self.state = State::Entropy;
                        }
                        // Fill before a marker, not data: the stripper drops it with a
                        // segment it drops.
                        0xFF => {}
                        _ => {
                            // The first FF of the run was the marker's, not data.
                            self.scan_bytes -= 1;
                            if let Some(end) = self.marker(code, at - 1) {
                                return Some(end);
                            }
                        }
                    }
                }
                // Stray bytes between segments are skipped to the next FF, as decoders do.
                State::Between => match bytes[i..].iter().position(|&b| b == 0xFF) {
                    Some(ff) => {
                        i += ff + 1;
                        self.state = State::BetweenFf;
                    }
                    None => i = bytes.len(),
                },
                State::BetweenFf => {
                    let code = bytes[i];
                    i += 1;
                    match code {
                        0xFF => {}
                        // A stuffed zero out of place is skipped too.
                        0x00 => self.state = State::Between,
                        _ => {
                            if let Some(end) = self.marker(code, at - 1) {
                                return Some(end);
                            }
                        }
                    }
                }
                State::LengthHigh { marker, at } => {
                    self.state = State::LengthLow {
                        marker,
                        at,
                        high: bytes[i],
                    };
                    i += 1;
                }
                State::LengthLow { marker, at, high } => {
                    let length = u16::from_be_bytes([high, bytes[i]]);
                    i += 1;
                    if length < 2 {
                        return Some(PrimaryEnd::BadLength { marker, at, length });
                    }
                    // The length counts its own two bytes, which follow the marker's two.
                    self.state = State::Payload {
                        marker,
                        end: at + 2 + u64::from(length),
                    };
                }
                State::Payload { marker, end } => {
                    self.state = if marker == SOS {
                        State::Entropy
                    } else {
                        State::Between
                    };
                    let remaining = end - at;
                    if remaining > (bytes.len() - i) as u64 {
                        self.position = end;
                        return None;
                    }
                    i += remaining as usize;
                }
            }
        }
        self.position = start + bytes.len() as u64;
        None
    }

    /// The marker `code`, whose `FF` is at byte `at`, where a picture's data or the segments
    /// between its scans go on.
    fn marker(&mut self, code: u8, at: u64) -> Option<PrimaryEnd> {
        match code {
            0xD9 => {
                return Some(PrimaryEnd::Eoi {
                    at,
                    scan_bytes: self.scan_bytes,
                });
            }
            // TEM and restart markers carry no length; decoders skip them between segments.
            0x01 | 0xD0..=0xD7 => self.state = State::Between,
            // SOS; DHT, DAC, DQT, DNL, DRI; APPn; COM.
            SOS | 0xC4 | 0xCC | 0xDB | 0xDC | 0xDD | 0xE0..=0xEF | 0xFE => {
                self.state = State::LengthHigh { marker: code, at };
            }
            _ => return Some(PrimaryEnd::Interrupted { marker: code, at }),
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn segment(marker: u8, payload: &[u8]) -> Vec<u8> {
        let mut out = vec![0xFF, marker];
        out.extend_from_slice(&((payload.len() + 2) as u16).to_be_bytes());
        out.extend_from_slice(payload);
        out
    }

    /// Entropy-coded data with a stuffed zero, a restart marker and fill before the next marker.
    const DATA: &[u8] = &[0x12, 0xFF, 0x00, 0x34, 0xFF, 0xD3, 0x56, 0xFF, 0xFF];
    /// Its bytes without the fill.
    const DATA_BYTES: u64 = 7;

    /// Every way of cutting `file` into two pieces gives the same answer as the whole.
    fn end_in_pieces(file: &[u8], data_start: u64) -> PrimaryEnd {
        let whole = primary_end(file, data_start);
        for cut in 0..file.len() {
            let mut walk = ScanWalk::new(data_start);
            let mut answer = None;
            while answer.is_none() {
                let at = walk.position() as usize;
                let Some(rest) = file.get(at..).filter(|rest| !rest.is_empty()) else {
                    break;
                };
                let piece = if at < cut { &rest[..cut - at] } else { rest };
                answer = walk.feed(piece);
            }
            assert_eq!(
                answer.unwrap_or(PrimaryEnd::EndOfFile),
                whole,
                "cut at {cut}"
            );
        }
        whole
    }

    #[test]
    fn the_first_end_of_image_after_the_scans_ends_the_picture() {
        // Two scans with a table and a comment between them, then EOI and a second picture.
        let mut file = DATA.to_vec();
        file.extend_from_slice(&segment(0xC4, &[0xFF; 20]));
        file.extend_from_slice(b"stray");
        file.extend_from_slice(&segment(0xFE, b"\xFF\xD9 not an end"));
        file.extend_from_slice(&segment(SOS, &[1, 1, 0, 0, 63, 0]));
        file.extend_from_slice(DATA);
        let eoi = file.len() as u64;
        file.extend_from_slice(b"\xFF\xD9\xFF\xD8second\xFF\xD9");
        let scan_bytes = 2 * DATA_BYTES;
        assert_eq!(
            end_in_pieces(&file, 0),
            PrimaryEnd::Eoi {
                at: eoi,
                scan_bytes
            }
        );
        assert_eq!(end_in_pieces(&file, 0).boundary(file.len() as u64), eoi + 2);
    }

    #[test]
    fn a_marker_that_cannot_continue_the_picture_cuts_it_short() {
        for (code, name) in [
            (0xD8, "SOI"),
            (0xC0, "SOF0"),
            (0xDE, "DHP"),
            (0x30, "reserved"),
        ] {
            let mut file = DATA.to_vec();
            let at = file.len() as u64 - 1;
            file.extend_from_slice(&[code, 0x00, 0x04, 0x00, 0x00, 0xFF, 0xD9]);
            assert_eq!(
                end_in_pieces(&file, 0),
                PrimaryEnd::Interrupted { marker: code, at },
                "{name}"
            );
        }
        // Between scans as well as inside their data.
        let mut file = DATA.to_vec();
        file.extend_from_slice(&segment(0xDB, &[0; 65]));
        let at = file.len() as u64;
        file.extend_from_slice(b"\xFF\xD8\xFF\xD9");
        assert_eq!(
            end_in_pieces(&file, 0),
            PrimaryEnd::Interrupted { marker: 0xD8, at }
        );
    }

    #[test]
    fn a_file_that_ends_inside_the_picture_ends_it() {
        let mut file = DATA.to_vec();
        assert_eq!(end_in_pieces(&file, 0), PrimaryEnd::EndOfFile);
        // A segment between scans that runs past the end of the file.
        file.extend_from_slice(&[0xFF, 0xFE, 0x40, 0x00, b'a']);
        assert_eq!(end_in_pieces(&file, 0), PrimaryEnd::EndOfFile);
        assert_eq!(PrimaryEnd::EndOfFile.boundary(9), 9);
        let mut file = DATA.to_vec();
        let at = file.len() as u64 - 1;
        file.extend_from_slice(&[0xC4, 0x00, 0x01, 0xFF, 0xD9]);
        assert_eq!(
            end_in_pieces(&file, 0),
            PrimaryEnd::BadLength {
                marker: 0xC4,
                at,
                length: 1
            }
        );
    }

    #[test]
    fn the_walk_starts_where_it_is_told() {
        let mut file = b"\xFF\xD8\xFF\xD9header".to_vec();
        let start = file.len() as u64;
        file.extend_from_slice(DATA);
        let eoi = file.len() as u64;
        file.extend_from_slice(b"\xFF\xD9");
        assert_eq!(
            end_in_pieces(&file, start),
            PrimaryEnd::Eoi {
                at: eoi,
                scan_bytes: DATA_BYTES
            }
        );
        assert_eq!(primary_end(&file, eoi + 10), PrimaryEnd::EndOfFile);
    }
}
