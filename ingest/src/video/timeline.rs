//! Per-frame presentation times from a track's sample tables and edit list, computed the way
//! FFmpeg's mov demuxer (libavformat/mov.c, 5.1: `mov_build_index` and `mov_fix_index`) does,
//! because SPEC §5 requires the times to agree with `ffprobe -show_frames` frame for frame.
//!
//! Without an edit list a frame's time is its composition time: decode time (running sum of
//! `stts` deltas) plus its `ctts` offset. With an edit list FFmpeg rebuilds the index:
//!
//! - Empty edits (`media_time == -1`) delay the presentation by their duration, rescaled from
//!   the movie timescale to the track's.
//! - For each non-empty edit it starts at the last key frame whose composition time is at or
//!   before the edit's `media_time`, and walks forward. A frame whose composition time falls
//!   outside `[media_time, media_time + duration)` is still decoded but flagged "discard", and
//!   the decoder drops it: ffprobe never shows it, so neither do we.
//! - The kept frames get new decode times that count up from the edit's start on the
//!   presentation timeline, from the first kept frame in decode order.
//! - Finally, for video, if the earliest kept presentation time (less the empty edits) is
//!   positive, every time is moved down by it, so the first shown frame is at exactly the empty
//!   edits' duration (usually 0). So an edit whose `media_time` falls between two frames
//!   does not leave a gap before the first frame, and the common B-frame edit (`media_time`
//!   equal to the first frame's composition offset) puts the first frame at 0.
//!
//! For the usual single edit the result is the textbook formula (composition − `media_time` +
//! empty edits); the port keeps FFmpeg's behaviour in the unusual cases too.

use super::VideoError;
use super::boxes::Bytes;

/// The most samples a track may declare. 4 million frames is 37 hours at 30 fps; the cap (and
/// the check against the file's length) keeps a damaged count from allocating gigabytes.
pub(super) const MAX_SAMPLES: usize = 4_000_000;

/// The most edit list entries applied (real files have one to three).
const MAX_EDITS: usize = 64;

/// FFmpeg ignores a whole `ctts` box when an entry (other than the last two) has an offset of
/// more than 2^28 ticks, taking it for garbage.
const CTTS_INVALID_OFFSET: i64 = 1 << 28;

/// One edit list entry, as stored: `media_time` -1 is an empty edit; `duration` is in the movie
/// timescale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Edit {
    pub media_time: i64,
    pub duration: u64,
}

/// The sample tables needed for timing, expanded to one entry per sample.
#[derive(Debug, Default)]
pub(super) struct Samples {
    /// Decode time of each sample, track ticks.
    pub dts: Vec<i64>,
    /// Composition offset of each sample covered by `ctts` (FFmpeg reads them as signed in both
    /// versions of the box); shorter than `dts` when `ctts` covers fewer samples.
    pub ctts: Vec<i64>,
    pub keyframe: Vec<bool>,
    /// Whether a `ctts` box with entries was found (FFmpeg's edit-list walk waits for a second
    /// key frame after an edit's end only then).
    pub has_ctts: bool,
    /// The decode time after the last sample: the sum of all its deltas.
    pub end_dts: i64,
}

impl Samples {
    fn ctts_at(&self, i: usize) -> i64 {
        self.ctts.get(i).copied().unwrap_or(0)
    }

    fn cts(&self, i: usize) -> i64 {
        self.dts[i].saturating_add(self.ctts_at(i))
    }

    pub fn len(&self) -> usize {
        self.dts.len()
    }
}

/// The raw boxes of a sample table that timing needs.
#[derive(Debug, Default)]
pub(super) struct Tables<'a> {
    pub stts: Option<&'a [u8]>,
    pub ctts: Option<&'a [u8]>,
    pub stss: Option<&'a [u8]>,
    pub stsz: Option<&'a [u8]>,
    pub stz2: Option<&'a [u8]>,
    pub stsc: Option<&'a [u8]>,
    pub stco: Option<&'a [u8]>,
    pub co64: Option<&'a [u8]>,
}

/// Sample count from `stsz` (or `stz2`), the count FFmpeg's index is bounded by.
fn stsz_count(tables: &Tables<'_>) -> Result<usize, VideoError> {
    if let Some(stsz) = tables.stsz {
        let mut b = Bytes::new(stsz, "stsz");
        b.skip(4)?;
        let sample_size = b.u32()?;
        let count = b.u32()?;
        if sample_size == 0 {
            return b.entries(count, 4);
        }
        return Ok(count as usize);
    }
    if let Some(stz2) = tables.stz2 {
        let mut b = Bytes::new(stz2, "stz2");
        b.skip(7)?;
        let field_bits = b.u8()?;
        let count = b.u32()?;
        let bytes = (u64::from(count) * u64::from(field_bits)).div_ceil(8);
        if bytes > b.remaining() as u64 {
            return Err(VideoError::Malformed(format!(
                "stz2 box declares {count} sizes of {field_bits} bits, but holds only {} bytes",
                b.remaining()
            )));
        }
        return Ok(count as usize);
    }
    Err(VideoError::Malformed(
        "the video track has no stsz box: expected the sample sizes, found none".into(),
    ))
}

/// Number of samples the chunk tables (`stsc` with `stco`/`co64`) place; FFmpeg indexes no more
/// samples than this.
fn chunk_sample_count(tables: &Tables<'_>) -> Result<u64, VideoError> {
    let chunk_count = if let Some(stco) = tables.stco {
        let mut b = Bytes::new(stco, "stco");
        b.skip(4)?;
        let n = b.u32()?;
        b.entries(n, 4)? as u64
    } else if let Some(co64) = tables.co64 {
        let mut b = Bytes::new(co64, "co64");
        b.skip(4)?;
        let n = b.u32()?;
        b.entries(n, 8)? as u64
    } else {
        return Err(VideoError::Malformed(
            "the video track has no stco or co64 box: expected chunk offsets, found none".into(),
        ));
    };
    let Some(stsc) = tables.stsc else {
        return Err(VideoError::Malformed(
            "the video track has no stsc box: expected the sample-to-chunk table, found none"
                .into(),
        ));
    };
    let mut b = Bytes::new(stsc, "stsc");
    b.skip(4)?;
    let n = b.u32()?;
    let n = b.entries(n, 12)?;
    let mut entries = Vec::with_capacity(n);
    for _ in 0..n {
        let first = u64::from(b.u32()?);
        let per_chunk = u64::from(b.u32()?);
        b.skip(4)?;
        entries.push((first, per_chunk));
    }
    let mut total = 0u64;
    for (k, &(first, per_chunk)) in entries.iter().enumerate() {
        let start = first.max(1);
        let end = entries
            .get(k + 1)
            .map_or(chunk_count + 1, |&(next, _)| next.min(chunk_count + 1));
        if end > start {
            total = total.saturating_add((end - start).saturating_mul(per_chunk));
        }
    }
    Ok(total)
}

/// Expands `stts`, `ctts` and `stss` to one entry per sample. `file_len` bounds the count: every
/// sample takes at least a byte of the file.
pub(super) fn read_samples(
    tables: &Tables<'_>,
    file_len: u64,
    warnings: &mut Vec<String>,
) -> Result<Samples, VideoError> {
    let stsz = stsz_count(tables)?;
    let chunked = chunk_sample_count(tables)?;
    let count = (stsz as u64).min(chunked);
    if count as usize != stsz {
        warnings.push(format!(
            "the sample sizes list {stsz} samples, the chunk tables place {chunked}; using {count}"
        ));
    }
    if count > MAX_SAMPLES as u64 || count > file_len {
        return Err(VideoError::Malformed(format!(
            "the video track declares {count} samples, more than the {} a {file_len}-byte file can hold",
            (MAX_SAMPLES as u64).min(file_len)
        )));
    }
    let count = count as usize;

    let mut samples = Samples {
        dts: Vec::with_capacity(count),
        ..Samples::default()
    };

    // Decode times: the running sum of stts deltas. Like FFmpeg, the last delta repeats when the
    // table covers fewer samples than there are, and a delta above i32::MAX (negative as FFmpeg
    // reads it) counts as 1.
    let Some(stts) = tables.stts else {
        return Err(VideoError::Malformed(
            "the video track has no stts box: expected decode time deltas, found none".into(),
        ));
    };
    let mut b = Bytes::new(stts, "stts");
    b.skip(4)?;
    let n = b.u32()?;
    let n = b.entries(n, 8)?;
    let mut dts = 0i64;
    let mut last_delta = 0i64;
    let mut bad_delta = false;
    for _ in 0..n {
        let run = b.u32()? as usize;
        let raw = b.u32()?;
        let delta = if raw > i32::MAX as u32 {
            bad_delta = true;
            1
        } else {
            i64::from(raw)
        };
        last_delta = delta;
        let run = run.min(count - samples.dts.len());
        for _ in 0..run {
            samples.dts.push(dts);
            dts += delta;
        }
    }
    if bad_delta {
        warnings.push("stts holds a delta above 2^31 ticks, read as 1 like FFmpeg".to_owned());
    }
    if samples.dts.len() < count {
        warnings.push(format!(
            "stts covers {} of {count} samples; the last delta ({last_delta}) is repeated",
            samples.dts.len()
        ));
        while samples.dts.len() < count {
            samples.dts.push(dts);
            dts += last_delta;
        }
    }

    samples.end_dts = dts;

    if let Some(ctts) = tables.ctts {
        let mut b = Bytes::new(ctts, "ctts");
        b.skip(4)?;
        let n = b.u32()?;
        let n = b.entries(n, 8)?;
        let mut offsets = Vec::with_capacity(count);
        let mut garbage = false;
        for i in 0..n {
            let run = b.u32()? as usize;
            let offset = i64::from(b.i32()?);
            if offset.abs() > CTTS_INVALID_OFFSET && i + 2 < n {
                garbage = true;
                break;
            }
            let run = run.min(count - offsets.len());
            offsets.extend(std::iter::repeat_n(offset, run));
        }
        if garbage {
            warnings.push(
                "ctts holds an offset above 2^28 ticks; the whole table is ignored, like FFmpeg"
                    .to_owned(),
            );
        } else if n > 0 {
            samples.ctts = offsets;
            samples.has_ctts = true;
        }
    }

    // Key frames: every sample when there is no stss; none when stss is present but empty
    // (FFmpeg's "keyframe_absent").
    match tables.stss {
        None => samples.keyframe = vec![true; count],
        Some(stss) => {
            samples.keyframe = vec![false; count];
            let mut b = Bytes::new(stss, "stss");
            b.skip(4)?;
            let n = b.u32()?;
            let n = b.entries(n, 4)?;
            for _ in 0..n {
                let number = b.u32()? as usize;
                if let Some(k) = number
                    .checked_sub(1)
                    .and_then(|i| samples.keyframe.get_mut(i))
                {
                    *k = true;
                }
            }
        }
    }
    Ok(samples)
}

/// Reads an `elst` body.
pub(super) fn read_edits(elst: &[u8]) -> Result<Vec<Edit>, VideoError> {
    let mut b = Bytes::new(elst, "elst");
    let version = b.u8()?;
    b.skip(3)?;
    let n = b.u32()?;
    let entry_len = if version == 1 { 20 } else { 12 };
    let n = b.entries(n, entry_len)?;
    let mut edits = Vec::with_capacity(n);
    for _ in 0..n {
        let (duration, media_time) = if version == 1 {
            (b.u64()?, b.i64()?)
        } else {
            (u64::from(b.u32()?), i64::from(b.i32()?))
        };
        b.skip(4)?; // media rate
        edits.push(Edit {
            media_time,
            duration,
        });
    }
    Ok(edits)
}

/// `av_rescale(a, b, c)`: a × b / c rounded to nearest, halves away from zero.
fn rescale(a: u64, b: u32, c: u32) -> i64 {
    let c = i128::from(c.max(1));
    let v = (i128::from(a) * i128::from(b) + c / 2) / c;
    i64::try_from(v).unwrap_or(i64::MAX)
}

/// The presentation times of the frames ffprobe shows, in track ticks, in presentation order,
/// and the track duration in ticks as FFmpeg reports it when there is an edit list.
pub(super) fn presentation_ticks(
    samples: &Samples,
    edits: &[Edit],
    movie_timescale: u32,
    track_timescale: u32,
    warnings: &mut Vec<String>,
) -> (Vec<i64>, Option<i64>) {
    let n = samples.len();
    if edits.is_empty() || n == 0 {
        let mut pts: Vec<i64> = (0..n).map(|i| samples.cts(i)).collect();
        pts.sort();
        return (pts, None);
    }

    struct Entry {
        dts: i64,
        ctts: i64,
        discard: bool,
    }
    // Multiple edits can repeat frames: each edit walks the samples once more. Real files have
    // one to three edits; the caps keep a damaged list of millions of edits from taking
    // minutes or gigabytes.
    let mut entries: Vec<Entry> = Vec::with_capacity(n);
    let max_entries = n.saturating_mul(16).min(MAX_SAMPLES);
    if edits.len() > MAX_EDITS {
        warnings.push(format!(
            "the edit list has {} entries; only the first {MAX_EDITS} are applied",
            edits.len()
        ));
    }
    let mut entry_end = 0i64;
    let mut empty_sum = 0i64;
    let mut min_corrected: i64 = -1;
    let mut capped = false;

    'edits: for edit in edits.iter().take(MAX_EDITS) {
        let duration = rescale(edit.duration, track_timescale, movie_timescale);
        let mut counter = entry_end;
        entry_end = entry_end.saturating_add(duration);
        if edit.media_time == -1 {
            empty_sum = empty_sum.saturating_add(duration);
            continue;
        }
        let media_time = edit.media_time;
        let start = match prev_closest(samples, media_time, false) {
            Some(i) => i,
            None => {
                warnings.push(format!(
                    "no key frame at or before the edit's media time {media_time}; starting at the nearest frame"
                ));
                prev_closest(samples, media_time, true).unwrap_or(0)
            }
        };
        let edit_end = media_time.saturating_add(duration);
        let mut started = false;
        let mut key_after_edit = false;
        for i in start..n {
            if entries.len() >= max_entries {
                capped = true;
                break 'edits;
            }
            let frame_duration = if i + 1 < n {
                samples.dts[i + 1] - samples.dts[i]
            } else {
                duration
            };
            let cts = samples.cts(i);
            let ctts = samples.ctts_at(i);
            let discard = cts < media_time || cts >= edit_end;
            if !discard {
                let corrected = counter.saturating_add(ctts);
                // FFmpeg's sentinel for "unset" is any negative value.
                min_corrected = if min_corrected < 0 {
                    corrected
                } else {
                    min_corrected.min(corrected)
                };
                started = true;
            }
            entries.push(Entry {
                dts: counter,
                ctts,
                discard,
            });
            if started {
                counter = counter.saturating_add(frame_duration);
            }
            // Stop at the first key frame that reaches the edit's end; with composition
            // offsets, at the second, since B-frames after the first may still belong to it.
            if cts.saturating_add(frame_duration) >= edit_end && samples.keyframe[i] {
                if samples.has_ctts && !key_after_edit {
                    key_after_edit = true;
                    continue;
                }
                break;
            }
        }
    }
    if capped {
        warnings.push(format!(
            "the edit list repeats frames more than {max_entries} times; the rest is ignored"
        ));
    }
    let shift = min_corrected.saturating_sub(empty_sum);
    let shift = if shift > 0 { shift } else { 0 };
    let mut pts: Vec<i64> = entries
        .iter()
        .filter(|e| !e.discard)
        .map(|e| e.dts.saturating_sub(shift).saturating_add(e.ctts))
        .collect();
    pts.sort();
    (pts, Some(entry_end))
}

/// FFmpeg's `find_prev_closest_index`: the last sample whose decode time is at or before
/// `target` (a key frame unless `any`), then, with composition offsets, walked back to a key
/// frame whose composition time is at or before `target` so that its B-frames decode.
fn prev_closest(samples: &Samples, target: i64, any: bool) -> Option<usize> {
    let n = samples.len();
    let below = samples.dts.partition_point(|&d| d <= target);
    let mut index = below.checked_sub(1)?;
    if !any {
        while !samples.keyframe[index] {
            index = index.checked_sub(1)?;
        }
    }
    // Equal decode times: FFmpeg moves to the earliest eligible one.
    let mut i = index;
    while i > 0 && samples.dts[i] == samples.dts[i - 1] {
        if any || samples.keyframe[i - 1] {
            index = i - 1;
        }
        i -= 1;
    }
    if samples.has_ctts {
        let covered = samples.ctts.len().min(n);
        let mut i = index as i64;
        while i >= 0 && (i as usize) < covered {
            let u = i as usize;
            if samples.cts(u) <= target && samples.keyframe[u] {
                break;
            }
            i -= 1;
        }
        if i < 0 {
            return None;
        }
        index = i as usize;
    }
    Some(index)
}
