//! The still-image metadata reader (`curator_ingest::metadata::describe`: format sniffing,
//! then the JPEG, PNG, WebP, GIF, TIFF and HEIF readers and EXIF) on arbitrary bytes. It
//! promises never to panic: damage becomes `error` or `warnings`. Whatever it reads must be
//! well formed, since it is stored and shown as it is.

#![no_main]

use std::io::Cursor;

use curator_ingest::metadata::describe;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let meta = describe(&mut Cursor::new(data), data.len() as u64);
    if let Some(orientation) = meta.orientation {
        assert!((1..=8).contains(&orientation), "orientation {orientation}");
    }
    for degrees in [meta.gps_latitude, meta.gps_longitude, meta.gps_altitude_m]
        .into_iter()
        .flatten()
    {
        assert!(degrees.is_finite(), "{meta:?}");
    }
    if let Some(latitude) = meta.gps_latitude {
        assert!((-90.0..=90.0).contains(&latitude), "latitude {latitude}");
    }
    if let Some(longitude) = meta.gps_longitude {
        assert!(
            (-180.0..=180.0).contains(&longitude),
            "longitude {longitude}"
        );
    }
});
