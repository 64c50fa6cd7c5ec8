//! Heap held by the service's incremental SHORT checks per stored record: a catalogue of
//! 100 products with full grids of views and masks, then query stills like a volunteer's
//! phone photos, added in submissions of 50. Prints the bytes held after each step, read
//! from a counting allocator, so the figure is exact and does not depend on the machine.
//!
//! usage: cargo bench -p curator-validate --bench short_state_memory [-- STILLS]

// A global allocator is unsafe to implement; this one only counts and passes every call on.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use curator_schema::random::splitmix64;
use curator_schema::{
    AnalysisKind, AssetRecord, AssetRole, BlobAnalysis, Condition, DeviceSource, Elevation,
    FirstRelease, MaskStats, MediaMetadata, Product, ProductId, QueryGroup, Sha256,
};
use curator_validate::short::ShortConfig;
use curator_validate::short::checks::ShortState;

/// The system allocator, counting the bytes currently allocated.
struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is passed on to the system allocator unchanged; only a counter is kept.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        HELD.fetch_add(layout.size(), Ordering::Relaxed);
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        HELD.fetch_add(new_size, Ordering::Relaxed);
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn held() -> usize {
    HELD.load(Ordering::Relaxed)
}

fn product(id: u16) -> Product {
    Product {
        product_id: ProductId::new(id).expect("1..=100"),
        name: format!("Product {id}"),
        first_release: if id <= 30 {
            FirstRelease::Short30
        } else {
            FirstRelease::Short100
        },
    }
}

fn sha(kind: &str, n: u64) -> Sha256 {
    Sha256::of_bytes(format!("{kind} {n}").as_bytes())
}

fn record(
    asset_id: i64,
    role: AssetRole,
    product: u16,
    path: String,
    sha256: Sha256,
) -> AssetRecord {
    let blob_path = format!("blobs/{}/{}", &sha256.to_string()[..2], sha256);
    AssetRecord {
        asset_id,
        path,
        sha256,
        bytes: 100_000,
        metadata: MediaMetadata::default(),
        role,
        product_id: ProductId::new(product).expect("1..=100"),
        elevation_cm: None,
        rotation_deg: None,
        group: None,
        volunteer: None,
        condition: None,
        device_make: None,
        device_model: None,
        device_source: None,
        frames_state: None,
        frames: None,
        blob_path,
        contribution_id: None,
    }
}

fn picture(sha256: Sha256, size: (u32, u32), dhash: u64) -> BlobAnalysis {
    BlobAnalysis {
        sha256,
        version: 1,
        kind: AnalysisKind::Picture,
        decoded: true,
        error: None,
        width: Some(size.0),
        height: Some(size.1),
        dhash: Some(dhash),
        thumbnail: Some((0..=255).collect()),
        mask: None,
    }
}

/// The model views and masks of every product's grid.
fn models(next_id: &mut i64) -> (Vec<AssetRecord>, HashMap<Sha256, BlobAnalysis>) {
    let (mut records, mut analyses) = (Vec::new(), HashMap::new());
    for id in 1..=100u16 {
        for (e, cm) in Elevation::HEIGHTS_CM.iter().enumerate() {
            for r in 0..12u16 {
                let n = u64::from(id) * 100 + e as u64 * 12 + u64::from(r);
                for role in [AssetRole::ModelView, AssetRole::ModelMask] {
                    let (kind, ext) = if role == AssetRole::ModelView {
                        ("view", "jpg")
                    } else {
                        ("mask", "png")
                    };
                    let sha256 = sha(kind, n);
                    *next_id += 1;
                    let path = format!("prd{id:03}/prd{id:03}_e{e}_r{:02}.{ext}", r);
                    let mut rec = record(*next_id, role, id, path, sha256);
                    rec.elevation_cm = Some(*cm);
                    rec.rotation_deg = Some(r * 30);
                    rec.metadata = MediaMetadata {
                        media_type: Some(format!(
                            "image/{}",
                            if ext == "jpg" { "jpeg" } else { "png" }
                        )),
                        width: Some(986),
                        height: Some(653),
                        camera_make: Some("Canon".into()),
                        camera_model: Some("EOS 600D".into()),
                        ..MediaMetadata::default()
                    };
                    records.push(rec);
                    let analysis = if role == AssetRole::ModelView {
                        picture(sha256, (986, 653), splitmix64(n))
                    } else {
                        BlobAnalysis {
                            kind: AnalysisKind::Mask,
                            dhash: None,
                            thumbnail: None,
                            mask: Some(MaskStats {
                                levels: vec![0, 255],
                                object_pixels: 200_000,
                                bbox: Some((100, 80, 880, 600)),
                                edges: String::new(),
                            }),
                            ..picture(sha256, (986, 653), 0)
                        }
                    };
                    analyses.insert(sha256, analysis);
                }
            }
        }
    }
    (records, analyses)
}

/// One volunteer's phone still, as ingest stores it.
fn still(asset_id: i64, n: u64) -> (AssetRecord, BlobAnalysis) {
    let volunteer = format!("volunteer-{:02}", n % 20);
    let product = 1 + (n % 30) as u16;
    let sha256 = sha("still", n);
    let path = format!("soak/{volunteer}/batch-{:05}/still-{n:08}.jpg", n / 50);
    let mut rec = record(asset_id, AssetRole::QueryStill, product, path, sha256);
    rec.metadata = MediaMetadata {
        media_type: Some("image/jpeg".into()),
        width: Some(640),
        height: Some(480),
        orientation: Some(1),
        camera_make: Some("LG".into()),
        camera_model: Some("Nexus 4".into()),
        captured_at: Some("2013:06:10 09:00:00".into()),
        captured_at_offset: Some("+01:00".into()),
        captured_at_utc: Some("2013-06-10T08:00:00Z".into()),
        ..MediaMetadata::default()
    };
    rec.group = Some(QueryGroup::StSg);
    rec.volunteer = Some(volunteer);
    rec.condition = Some(Condition::Sighted);
    rec.device_make = Some("LG".into());
    rec.device_model = Some("Nexus 4".into());
    rec.device_source = Some(DeviceSource::Metadata);
    rec.contribution_id = Some(1 + (n / 50) as i64);
    (rec, picture(sha256, (640, 480), splitmix64(n ^ 0x5eed)))
}

fn main() {
    let stills: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(100_000);
    let products: Vec<Product> = (1..=100).map(product).collect();
    let config = ShortConfig::default();
    println!(
        "short_state_memory: a record is {} bytes as the checks hold it ({} as stored), an \
         analysis {} bytes and its thumbnail 256",
        std::mem::size_of::<curator_validate::short::checks::CheckRecord>(),
        std::mem::size_of::<AssetRecord>(),
        std::mem::size_of::<BlobAnalysis>(),
    );
    let start = held();
    let mut state = ShortState::new(&products, &config);
    let mut next_id = 0;
    let (records, analyses) = models(&mut next_id);
    let model_count = records.len();
    state.add(records, Vec::new(), analyses);
    let with_models = held();
    println!(
        "short_state_memory: catalogue and {model_count} model files: {:.1} MB held",
        (with_models - start) as f64 / 1e6
    );
    let mut added = 0u64;
    let mut report_at = 10_000u64;
    while added < stills {
        let (mut records, mut analyses) = (Vec::new(), HashMap::new());
        for _ in 0..50 {
            next_id += 1;
            let (rec, analysis) = still(next_id, added);
            analyses.insert(rec.sha256, analysis);
            records.push(rec);
            added += 1;
        }
        state.add(records, Vec::new(), analyses);
        if added >= report_at || added >= stills {
            let now = held();
            println!(
                "short_state_memory: {added} stills: {:.1} MB held, {:.0} bytes per still",
                (now - start) as f64 / 1e6,
                (now - with_models) as f64 / added as f64
            );
            report_at *= 2;
        }
    }
    std::hint::black_box(&state);
}
