//! A bounded ISO-BMFF box walker: the top level is walked with seeks (so `mdat` is never read),
//! and the `moov` box, which is small, is read into memory and walked as a byte slice.
//!
//! Every size read from the file is checked against the bytes that are really there before
//! anything is sliced or allocated, so damaged input gives an error, never a panic or a hang.

use std::io::{Read, Seek, SeekFrom};

use super::VideoError;

/// The largest `moov` box read into memory. A phone's hour-long video has a `moov` of a few MiB
/// (its sample tables grow by about 20 bytes a frame); anything larger is broken or hostile.
pub(super) const MAX_MOOV_BYTES: u64 = 64 * 1024 * 1024;

/// The most top-level boxes walked before giving up. Real files have fewer than ten; the cap
/// keeps a file made of millions of empty boxes from costing millions of seeks.
const MAX_TOP_LEVEL_BOXES: usize = 100_000;

/// Prints a four-character code the way people write it (`©xyz`), with unprintable bytes as `?`.
pub(super) fn fourcc(kind: [u8; 4]) -> String {
    kind.iter()
        .map(|&b| match b {
            0x20..=0x7e | 0xa0..=0xff => char::from(b),
            _ => '?',
        })
        .collect()
}

/// What the top level of the file holds, as far as this module cares.
#[derive(Debug)]
pub(super) struct TopLevel {
    pub moov: Vec<u8>,
    /// Whether a `moof` box was seen: a fragmented file, whose samples are not in the `moov`.
    pub fragmented: bool,
}

/// Walks the top-level boxes of the file behind `reader` and returns the first `moov`'s body.
pub(super) fn read_top_level<R: Read + Seek>(
    reader: &mut R,
    len: u64,
) -> Result<TopLevel, VideoError> {
    let mut pos = 0u64;
    let mut moov = None;
    let mut fragmented = false;
    for _ in 0..MAX_TOP_LEVEL_BOXES {
        // Fewer than 8 bytes left cannot hold a box header; some writers pad the end of the
        // file, so the rest is ignored rather than refused.
        if len.saturating_sub(pos) < 8 {
            break;
        }
        reader.seek(SeekFrom::Start(pos))?;
        let mut header = [0u8; 8];
        reader.read_exact(&mut header)?;
        let kind = [header[4], header[5], header[6], header[7]];
        let mut header_len = 8u64;
        let mut size = u64::from(u32::from_be_bytes([
            header[0], header[1], header[2], header[3],
        ]));
        if size == 1 {
            if len - pos < 16 {
                return Err(VideoError::Malformed(format!(
                    "box `{}` at offset {pos} declares a 64-bit size, but the file ends first",
                    fourcc(kind)
                )));
            }
            let mut large = [0u8; 8];
            reader.read_exact(&mut large)?;
            size = u64::from_be_bytes(large);
            header_len = 16;
        } else if size == 0 {
            // Size 0 means "to the end of the file".
            size = len - pos;
        }
        if size < header_len {
            return Err(VideoError::Malformed(format!(
                "box `{}` at offset {pos} declares {size} bytes, less than its {header_len}-byte header",
                fourcc(kind)
            )));
        }
        let available = len - pos;
        match &kind {
            b"moov" => {
                if size > available {
                    return Err(VideoError::Malformed(format!(
                        "truncated moov box at offset {pos}: it declares {size} bytes, the file has {available} left"
                    )));
                }
                let body_len = size - header_len;
                if body_len > MAX_MOOV_BYTES {
                    return Err(VideoError::Malformed(format!(
                        "moov box at offset {pos} holds {body_len} bytes, more than the {MAX_MOOV_BYTES} read into memory"
                    )));
                }
                // Bounded by the file's length and by MAX_MOOV_BYTES just above.
                let mut body = vec![0u8; body_len as usize];
                reader.read_exact(&mut body)?;
                moov = Some(body);
                // The first moov wins; the rest of the file only matters for `moof`.
                if fragmented {
                    break;
                }
            }
            b"moof" => {
                fragmented = true;
                if moov.is_some() {
                    break;
                }
            }
            _ => {}
        }
        if size > available {
            // A box running past the end (typically an `mdat` cut short): nothing after it.
            break;
        }
        pos += size;
    }
    match moov {
        Some(moov) => Ok(TopLevel { moov, fragmented }),
        None => Err(VideoError::Malformed(
            "no moov box: expected the movie header box at the top level of the file, found none"
                .into(),
        )),
    }
}

/// A box inside a byte slice: its type and its body (after the header).
#[derive(Debug, Clone, Copy)]
pub(super) struct RawBox<'a> {
    pub kind: [u8; 4],
    pub body: &'a [u8],
}

/// Iterates the boxes packed in `data`. After the first error it yields nothing more.
#[derive(Debug)]
pub(super) struct Boxes<'a> {
    data: &'a [u8],
    pos: usize,
    failed: bool,
}

pub(super) fn boxes(data: &[u8]) -> Boxes<'_> {
    Boxes {
        data,
        pos: 0,
        failed: false,
    }
}

impl<'a> Iterator for Boxes<'a> {
    type Item = Result<RawBox<'a>, VideoError>;

    fn next(&mut self) -> Option<Self::Item> {
        let rest = self.data.get(self.pos..)?;
        // Fewer than 8 bytes cannot hold a box header; QuickTime ends some lists with four zero
        // bytes, so a short tail ends the list rather than failing it.
        if self.failed || rest.len() < 8 {
            return None;
        }
        let kind = [rest[4], rest[5], rest[6], rest[7]];
        let mut header_len = 8usize;
        let mut size = u64::from(u32::from_be_bytes([rest[0], rest[1], rest[2], rest[3]]));
        if size == 1 {
            let Some(large) = rest.get(8..16) else {
                self.failed = true;
                return Some(Err(VideoError::Malformed(format!(
                    "box `{}` declares a 64-bit size, but its parent ends first",
                    fourcc(kind)
                ))));
            };
            let mut bytes = [0u8; 8];
            bytes.copy_from_slice(large);
            size = u64::from_be_bytes(bytes);
            header_len = 16;
        } else if size == 0 {
            size = rest.len() as u64;
        }
        if size < header_len as u64 || size > rest.len() as u64 {
            self.failed = true;
            return Some(Err(VideoError::Malformed(format!(
                "box `{}` declares {size} bytes, but its parent has {} left (a box needs at least {header_len})",
                fourcc(kind),
                rest.len()
            ))));
        }
        // `size` fits in usize: it is at most rest.len().
        let size = size as usize;
        self.pos += size;
        Some(Ok(RawBox {
            kind,
            body: &rest[header_len..size],
        }))
    }
}

/// The body of the first child of `data` of type `kind`, if any. Children after a damaged one
/// cannot be found, so a damaged list gives the error.
pub(super) fn child<'a>(data: &'a [u8], kind: &[u8; 4]) -> Result<Option<&'a [u8]>, VideoError> {
    for b in boxes(data) {
        let b = b?;
        if &b.kind == kind {
            return Ok(Some(b.body));
        }
    }
    Ok(None)
}

/// Follows a path of child types from `data`, e.g. `[b"mdia", b"minf", b"stbl"]`.
pub(super) fn descend<'a>(
    data: &'a [u8],
    path: &[&[u8; 4]],
) -> Result<Option<&'a [u8]>, VideoError> {
    let mut here = data;
    for kind in path {
        match child(here, kind)? {
            Some(body) => here = body,
            None => return Ok(None),
        }
    }
    Ok(Some(here))
}

/// Big-endian reads from a box body, each checked against the bytes left.
#[derive(Debug)]
pub(super) struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
    what: &'static str,
}

impl<'a> Bytes<'a> {
    /// `what` names the box in error messages.
    pub fn new(data: &'a [u8], what: &'static str) -> Self {
        Bytes { data, pos: 0, what }
    }

    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    pub fn take(&mut self, n: usize) -> Result<&'a [u8], VideoError> {
        if n > self.remaining() {
            return Err(VideoError::Malformed(format!(
                "truncated {} box: expected {n} more bytes at offset {}, found {}",
                self.what,
                self.pos,
                self.remaining()
            )));
        }
        let out = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    pub fn skip(&mut self, n: usize) -> Result<(), VideoError> {
        self.take(n).map(|_| ())
    }

    pub fn rest(&mut self) -> &'a [u8] {
        let out = &self.data[self.pos..];
        self.pos = self.data.len();
        out
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], VideoError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    pub fn u8(&mut self) -> Result<u8, VideoError> {
        Ok(self.array::<1>()?[0])
    }

    pub fn u16(&mut self) -> Result<u16, VideoError> {
        Ok(u16::from_be_bytes(self.array()?))
    }

    pub fn u32(&mut self) -> Result<u32, VideoError> {
        Ok(u32::from_be_bytes(self.array()?))
    }

    pub fn i32(&mut self) -> Result<i32, VideoError> {
        Ok(i32::from_be_bytes(self.array()?))
    }

    pub fn u64(&mut self) -> Result<u64, VideoError> {
        Ok(u64::from_be_bytes(self.array()?))
    }

    pub fn i64(&mut self) -> Result<i64, VideoError> {
        Ok(i64::from_be_bytes(self.array()?))
    }

    pub fn fourcc(&mut self) -> Result<[u8; 4], VideoError> {
        self.array()
    }

    /// Checks that `count` entries of `entry_len` bytes fit in what is left, before anything is
    /// allocated for them; returns the count as usize.
    pub fn entries(&mut self, count: u32, entry_len: usize) -> Result<usize, VideoError> {
        let count = count as usize;
        if count.saturating_mul(entry_len) > self.remaining() {
            return Err(VideoError::Malformed(format!(
                "{} box declares {count} entries of {entry_len} bytes, but holds only {} bytes",
                self.what,
                self.remaining()
            )));
        }
        Ok(count)
    }
}
