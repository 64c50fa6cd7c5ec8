//! The MP4/MOV/3GP reader (`curator_ingest::video::read_video`: the box walker, the sample
//! tables, the edit list and the container metadata) on arbitrary bytes. Nothing may panic,
//! hang or allocate beyond what the file's boxes can hold, and a video it accepts must agree
//! with itself: one presentation time per frame counted, in both units.

#![no_main]

use std::io::Cursor;

use curator_ingest::video::read_video;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(info) = read_video(&mut Cursor::new(data), data.len() as u64) else {
        return;
    };
    assert_eq!(info.frame_count, info.frames_pts_s.len());
    assert_eq!(info.frame_count, info.frames_pts_ticks.len());
    assert!(info.frame_count <= info.sample_count, "{info:?}");
    assert!(info.frames_pts_s.iter().all(|t| t.is_finite()));
    assert!(info.duration_s.is_finite(), "duration {}", info.duration_s);
});
