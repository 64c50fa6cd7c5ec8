//! Bounded, cached random access to the file being described.
//!
//! Every read is checked against the length the caller gave, so a length field in the file can
//! never make us read (or allocate) past the end. Small reads go through a window cache because
//! the JPEG marker walk and the junk scan read byte by byte.

use std::io::{ErrorKind, Read, Seek, SeekFrom};

/// The size of the cached window. Large enough that a typical header fits in one read.
const WINDOW: usize = 64 * 1024;

pub(super) struct Source<'a, R> {
    reader: &'a mut R,
    len: u64,
    window: Vec<u8>,
    window_start: u64,
}

impl<'a, R: Read + Seek> Source<'a, R> {
    pub(super) fn new(reader: &'a mut R, len: u64) -> Self {
        Source {
            reader,
            len,
            window: Vec::new(),
            window_start: 0,
        }
    }

    /// The file's length as the caller stated it.
    pub(super) fn len(&self) -> u64 {
        self.len
    }

    /// Fills `buf` from `offset`; fails with a message if that would pass the end of the file.
    pub(super) fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> Result<(), String> {
        let want = buf.len() as u64;
        if offset > self.len || self.len - offset < want {
            return Err(format!(
                "truncated file: needed bytes {offset}..{} but the file has {} bytes",
                offset.saturating_add(want),
                self.len
            ));
        }
        if buf.is_empty() {
            return Ok(());
        }
        let window_end = self.window_start + self.window.len() as u64;
        if offset < self.window_start || offset + want > window_end {
            if buf.len() >= WINDOW {
                return self.read_uncached(offset, buf);
            }
            self.fill_window(offset)?;
        }
        let start = (offset - self.window_start) as usize;
        buf.copy_from_slice(&self.window[start..start + buf.len()]);
        Ok(())
    }

    /// Reads one byte, or `None` at or past the end of the file.
    pub(super) fn byte_at(&mut self, offset: u64) -> Result<Option<u8>, String> {
        if offset >= self.len {
            return Ok(None);
        }
        let mut byte = [0u8; 1];
        self.read_at(offset, &mut byte)?;
        Ok(Some(byte[0]))
    }

    /// Reads `count` bytes from `offset` into a new vector, refusing counts that pass the end of
    /// the file or exceed `cap` before allocating anything.
    pub(super) fn read_vec(
        &mut self,
        offset: u64,
        count: u64,
        cap: u64,
    ) -> Result<Vec<u8>, String> {
        if count > cap {
            return Err(format!(
                "a block of {count} bytes at byte {offset} is larger than the {cap} bytes allowed"
            ));
        }
        if offset > self.len || self.len - offset < count {
            return Err(format!(
                "truncated file: needed bytes {offset}..{} but the file has {} bytes",
                offset.saturating_add(count),
                self.len
            ));
        }
        let mut data = vec![0u8; count as usize];
        self.read_at(offset, &mut data)?;
        Ok(data)
    }

    fn fill_window(&mut self, offset: u64) -> Result<(), String> {
        let size = (self.len - offset).min(WINDOW as u64) as usize;
        self.window.resize(size, 0);
        let mut window = std::mem::take(&mut self.window);
        let result = self.read_uncached(offset, &mut window);
        self.window = window;
        match result {
            Ok(()) => {
                self.window_start = offset;
                Ok(())
            }
            Err(message) => {
                self.window.clear();
                Err(message)
            }
        }
    }

    fn read_uncached(&mut self, offset: u64, buf: &mut [u8]) -> Result<(), String> {
        let result = self
            .reader
            .seek(SeekFrom::Start(offset))
            .and_then(|_| self.reader.read_exact(buf));
        result.map_err(|e| {
            if e.kind() == ErrorKind::UnexpectedEof {
                format!(
                    "the file ended before byte {}, expected {} bytes",
                    offset + buf.len() as u64,
                    self.len
                )
            } else {
                format!(
                    "cannot read bytes {offset}..{}: {e}",
                    offset + buf.len() as u64
                )
            }
        })
    }
}
