//! Writers of whole trees in the layouts of SPEC §4: catalogues, model views, queries.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};

use crate::images::{PHONES, View, model_view_jpeg, model_view_mask_png, phone_jpeg};

/// Names for the first products; the rest are `Product NNN`. One has a comma, so that every
/// reader of `products.csv` has to handle CSV quoting.
const PRODUCT_NAMES: [&str; 36] = [
    "Heinz Baked Beans 415g",
    "Tomatoes, chopped 400g",
    "Kellogg's Corn Flakes 500g",
    "Weetabix 24 pack",
    "PG Tips 80 tea bags",
    "Nescafe Gold Blend 100g",
    "Walkers Ready Salted crisps",
    "McVitie's Digestives 400g",
    "Hovis Granary loaf",
    "Lurpak Spreadable 500g",
    "Cathedral City Mature Cheddar",
    "Warburtons Crumpets",
    "Colgate Total toothpaste",
    "Fairy Liquid 433ml",
    "Andrex toilet tissue 4 rolls",
    "Ambrosia Devon Custard",
    "Branston Pickle 360g",
    "Marmite 250g",
    "Hellmann's Real Mayonnaise",
    "Robinsons Orange Squash",
    "Ribena Blackcurrant 850ml",
    "Quaker Oats 1kg",
    "Sharwood's Mango Chutney",
    "Bisto Gravy Granules",
    "Dolmio Bolognese Sauce",
    "Uncle Ben's Long Grain Rice",
    "Heinz Cream of Tomato Soup",
    "Cadbury Dairy Milk 200g",
    "Twinings Earl Grey",
    "Kenco Smooth Roast",
    "Birds Eye Garden Peas",
    "John West Tuna Chunks",
    "Napolina Passata",
    "Oxo Beef Stock Cubes",
    "Tetley Decaf 80 tea bags",
    "Jacob's Cream Crackers",
];

/// Products 1..=30 came with the first release.
fn first_release(product: u32) -> &'static str {
    if product <= 30 {
        "SHORT-30"
    } else {
        "SHORT-100"
    }
}

fn product_name(product: u32) -> String {
    match PRODUCT_NAMES.get(product as usize - 1) {
        Some(name) => (*name).to_owned(),
        None => format!("Product {product:03}"),
    }
}

/// RFC 4180 quoting, only where a field needs it.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

fn create_parent(path: &Path) -> Result<()> {
    if let Some(parent) = path
        .parent()
        .filter(|parent| !parent.as_os_str().is_empty())
    {
        fs::create_dir_all(parent)
            .with_context(|| format!("creating folder {}", parent.display()))?;
    }
    Ok(())
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Writes `products.csv` for products `prd001`..`prd{count}`.
pub fn write_products_csv(path: &Path, count: usize) -> Result<()> {
    let products: Vec<u32> = (1..=count as u32).collect();
    write_products_csv_for(path, &products)
}

/// Writes `products.csv` listing exactly `products` (1 is `prd001`), in the order given.
pub fn write_products_csv_for(path: &Path, products: &[u32]) -> Result<()> {
    let mut csv = String::from("product_id,name,first_release\n");
    for &product in products {
        check_product(product)?;
        let name = csv_field(&product_name(product));
        csv.push_str(&format!(
            "prd{product:03},{name},{}\n",
            first_release(product)
        ));
    }
    create_parent(path)?;
    write_file(path, csv.as_bytes())
}

fn check_product(product: u32) -> Result<()> {
    if !(1..=999).contains(&product) {
        bail!("product number {product} is outside 1..=999, so it has no prdNNN id");
    }
    Ok(())
}

/// Runs `job(i)` for every `i` in `0..count` on all cores and returns the first error.
fn parallel_for(count: usize, job: impl Fn(usize) -> Result<()> + Sync) -> Result<()> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(count.max(1));
    let next = AtomicUsize::new(0);
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    if index >= count {
                        break;
                    }
                    if let Err(error) = job(index) {
                        failure.lock().unwrap().get_or_insert(error);
                        // Make every thread stop at its next claim.
                        next.store(count, Ordering::Relaxed);
                        break;
                    }
                }
            });
        }
    });
    match failure.into_inner().unwrap() {
        Some(error) => Err(error),
        None => Ok(()),
    }
}

/// Every view of SPEC §4 for `products`: elevations 1..=3, rotations 0..=11.
fn all_views(products: &[u32]) -> Vec<View> {
    let mut views = Vec::with_capacity(products.len() * 36);
    for &product in products {
        for elevation in 1..=3 {
            for rotation in 0..12 {
                views.push(View {
                    product,
                    elevation,
                    rotation,
                });
            }
        }
    }
    views
}

/// Writes `views` as `<root>/prdNNN/prdNNN_eE_rRR.jpg` and `..._mask.png`; returns files written.
pub fn write_views(root: &Path, views: &[View], width: u32, height: u32) -> Result<usize> {
    if width == 0 || height == 0 {
        bail!("view size {width}x{height} has a zero side");
    }
    let mut products: Vec<u32> = views.iter().map(|view| view.product).collect();
    products.dedup();
    for &product in &products {
        check_product(product)?;
        let folder = root.join(format!("prd{product:03}"));
        fs::create_dir_all(&folder)
            .with_context(|| format!("creating folder {}", folder.display()))?;
    }
    parallel_for(views.len(), |index| {
        let view = views[index];
        let folder = root.join(format!("prd{:03}", view.product));
        let stem = view.stem();
        write_file(
            &folder.join(format!("{stem}.jpg")),
            &model_view_jpeg(view, width, height),
        )?;
        write_file(
            &folder.join(format!("{stem}_mask.png")),
            &model_view_mask_png(view, width, height),
        )
    })?;
    Ok(views.len() * 2)
}

/// Writes all 36 model views and masks of each of `products` (1 is `prd001`) under `root`;
/// returns the number of files written.
pub fn write_model_tree(root: &Path, products: &[u32], width: u32, height: u32) -> Result<usize> {
    write_views(root, &all_views(products), width, height)
}

const SESSIONS: [&str; 2] = ["sighted", "blindfolded"];

/// One still of a query tree and the phone_jpeg index that makes it.
struct Still {
    path: PathBuf,
    index: u64,
}

fn write_stills(stills: &[Still]) -> Result<usize> {
    let mut folders: Vec<&Path> = stills
        .iter()
        .filter_map(|still| still.path.parent())
        .collect();
    folders.dedup();
    for folder in folders {
        fs::create_dir_all(folder)
            .with_context(|| format!("creating folder {}", folder.display()))?;
    }
    parallel_for(stills.len(), |index| {
        write_file(&stills[index].path, &phone_jpeg(stills[index].index))
    })?;
    Ok(stills.len())
}

/// Volunteer pseudonyms `v01`, `v02`, …, 1-based.
fn volunteer_name(volunteer: usize) -> String {
    format!("v{:02}", volunteer + 1)
}

/// Writes `<root>/vNN/<sighted|blindfolded>/prdNNN/IMG_NNNN.jpg`: for each volunteer, session
/// and product, `stills_per_product` phone JPEGs. A volunteer keeps one phone throughout, and
/// file names count up per volunteer as a phone's camera would. Returns the number of files.
pub fn write_query_tree(
    root: &Path,
    volunteers: usize,
    products: &[u32],
    stills_per_product: usize,
) -> Result<usize> {
    for &product in products {
        check_product(product)?;
    }
    // phone_jpeg picks the phone from index % 30, so index = ordinal × stride + volunteer keeps
    // each volunteer on one phone while keeping indices (and so bytes) distinct across volunteers.
    let slots = PHONES.len();
    let stride = (volunteers.div_ceil(slots) * slots) as u64;
    let mut stills =
        Vec::with_capacity(volunteers * SESSIONS.len() * products.len() * stills_per_product);
    for volunteer in 0..volunteers {
        let mut ordinal = 0u64;
        for session in SESSIONS {
            for &product in products {
                let folder = root
                    .join(volunteer_name(volunteer))
                    .join(session)
                    .join(format!("prd{product:03}"));
                for _ in 0..stills_per_product {
                    let path = folder.join(format!("IMG_{:04}.jpg", ordinal + 1));
                    stills.push(Still {
                        path,
                        index: ordinal * stride + volunteer as u64,
                    });
                    ordinal += 1;
                }
            }
        }
    }
    write_stills(&stills)
}

/// Writes `phone_jpeg(0)`..`phone_jpeg(count - 1)` into a query tree that `curator ingest
/// queries` accepts: index `i` goes to volunteer `v{i % 30 + 1}` (whose phone it is), to
/// products prd001..prd030 in turn, two thirds in the sighted session, as
/// `IMG_NNNN.jpg` numbered per volunteer.
pub fn write_phone_jpegs(dir: &Path, count: usize) -> Result<()> {
    let slots = PHONES.len() as u64;
    let stills: Vec<Still> = (0..count as u64)
        .map(|index| {
            let (volunteer, ordinal) = (index % slots, index / slots);
            let product = ordinal % 30 + 1;
            let session = if (ordinal / 30) % 3 == 2 {
                "blindfolded"
            } else {
                "sighted"
            };
            let path = dir
                .join(volunteer_name(volunteer as usize))
                .join(session)
                .join(format!("prd{product:03}"))
                .join(format!("IMG_{:04}.jpg", ordinal + 1));
            Still { path, index }
        })
        .collect();
    write_stills(&stills)?;
    Ok(())
}

/// Product numbers of the built-in sample: two SHORT-30 products and one SHORT-100 distractor.
pub const SAMPLE_PRODUCTS: [u32; 3] = [1, 2, 31];

/// The view left out of the sample, so that coverage checks have something to find.
pub const SAMPLE_MISSING_VIEW: View = View {
    product: 2,
    elevation: 2,
    rotation: 7,
};

/// Size of the sample's model views: a tenth of the 986×653 rendition.
pub const SAMPLE_VIEW_SIZE: (u32, u32) = (99, 65);

/// Writes the built-in sample used by `curator demo`: `products.csv` and `models/` (all views
/// of prd001 and prd031, all but [`SAMPLE_MISSING_VIEW`] of prd002). Queries are not generated:
/// the sample's queries are real phone photos. Returns the number of files written.
pub fn write_sample(out: &Path) -> Result<usize> {
    write_products_csv_for(&out.join("products.csv"), &SAMPLE_PRODUCTS)?;
    let views: Vec<View> = all_views(&SAMPLE_PRODUCTS)
        .into_iter()
        .filter(|view| *view != SAMPLE_MISSING_VIEW)
        .collect();
    let (width, height) = SAMPLE_VIEW_SIZE;
    Ok(1 + write_views(&out.join("models"), &views, width, height)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files_under(root: &Path) -> Vec<PathBuf> {
        let mut files = Vec::new();
        let mut pending = vec![root.to_path_buf()];
        while let Some(folder) = pending.pop() {
            for entry in fs::read_dir(&folder).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    pending.push(path)
                } else {
                    files.push(path)
                }
            }
        }
        files.sort();
        files
    }

    #[test]
    fn products_csv_quotes_the_name_with_a_comma() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/products.csv");
        write_products_csv(&path, 100).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 101);
        assert_eq!(lines[0], "product_id,name,first_release");
        assert_eq!(lines[2], "prd002,\"Tomatoes, chopped 400g\",SHORT-30");
        assert!(lines[30].starts_with("prd030,") && lines[30].ends_with(",SHORT-30"));
        assert!(lines[31].starts_with("prd031,") && lines[31].ends_with(",SHORT-100"));
        assert_eq!(lines[100], "prd100,Product 100,SHORT-100");
    }

    #[test]
    fn model_tree_has_every_view_and_mask() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(write_model_tree(dir.path(), &[3], 20, 14).unwrap(), 72);
        let files = files_under(dir.path());
        assert_eq!(files.len(), 72);
        assert!(dir.path().join("prd003/prd003_e1_r00.jpg").is_file());
        assert!(dir.path().join("prd003/prd003_e3_r11_mask.png").is_file());
        assert!(!dir.path().join("prd003/prd003_e4_r00.jpg").exists());
    }

    #[test]
    fn query_tree_keeps_one_phone_per_volunteer_and_distinct_files() {
        let dir = tempfile::tempdir().unwrap();
        let written = write_query_tree(dir.path(), 2, &[1, 5], 2).unwrap();
        assert_eq!(written, 2 * 2 * 2 * 2);
        let files = files_under(dir.path());
        assert_eq!(files.len(), written);
        let first = dir.path().join("v01/sighted/prd001/IMG_0001.jpg");
        let last = dir.path().join("v02/blindfolded/prd005/IMG_0008.jpg");
        assert!(first.is_file() && last.is_file());
        let mut contents: Vec<Vec<u8>> = files.iter().map(|file| fs::read(file).unwrap()).collect();
        contents.sort();
        contents.dedup();
        assert_eq!(contents.len(), written, "two stills have the same bytes");
    }

    #[test]
    fn phone_jpegs_land_in_the_query_layout() {
        let dir = tempfile::tempdir().unwrap();
        write_phone_jpegs(dir.path(), 61).unwrap();
        assert_eq!(files_under(dir.path()).len(), 61);
        assert_eq!(
            fs::read(dir.path().join("v01/sighted/prd001/IMG_0001.jpg")).unwrap(),
            phone_jpeg(0)
        );
        assert_eq!(
            fs::read(dir.path().join("v30/sighted/prd002/IMG_0002.jpg")).unwrap(),
            phone_jpeg(59)
        );
        assert_eq!(
            fs::read(dir.path().join("v01/sighted/prd003/IMG_0003.jpg")).unwrap(),
            phone_jpeg(60)
        );
    }

    #[test]
    fn sample_has_one_view_missing() {
        let dir = tempfile::tempdir().unwrap();
        let written = write_sample(dir.path()).unwrap();
        assert_eq!(written, 1 + 2 * (36 + 35 + 36));
        assert_eq!(files_under(dir.path()).len(), written);
        assert!(!dir.path().join("models/prd002/prd002_e2_r07.jpg").exists());
        assert!(
            !dir.path()
                .join("models/prd002/prd002_e2_r07_mask.png")
                .exists()
        );
        assert!(dir.path().join("models/prd031/prd031_e2_r07.jpg").is_file());
        let csv = fs::read_to_string(dir.path().join("products.csv")).unwrap();
        assert_eq!(csv.lines().count(), 4);
        assert!(csv.contains("prd031,") && csv.contains("SHORT-100"));
        let total: u64 = files_under(dir.path())
            .iter()
            .map(|file| fs::metadata(file).unwrap().len())
            .sum();
        assert!(total < 400_000, "sample is {total} bytes");
    }

    #[test]
    fn bad_product_numbers_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let error = write_model_tree(dir.path(), &[0], 10, 10).unwrap_err();
        assert!(error.to_string().contains("outside 1..=999"), "{error}");
    }
}
