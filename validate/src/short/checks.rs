//! The SHORT checks (SPEC §2): every catalogue product's 3 × 12 grid of model views and masks,
//! exact and perceptual duplicates, and the query checks. Pure over what the store holds and
//! the cached pixel analyses, so a run costs only hashing comparisons, never decoding.

use std::collections::{BTreeMap, HashMap};

use curator_schema::{
    AssetRecord, AssetRole, BlobAnalysis, Elevation, FirstRelease, Product, ProductId, Sha256,
};

use super::analyse::same_picture;
use super::codes::severity;
use super::{
    CellState, Finding, ProductCoverage, ShortConfig, ShortInventory, ShortReport, Subsets,
};

const ROTATIONS: usize = 12;
const ELEVATIONS: usize = 3;

/// Record indexes per cell, `[elevation][rotation]`.
type Cells = [[Vec<usize>; ROTATIONS]; ELEVATIONS];

#[derive(Default)]
struct Grid {
    views: Cells,
    masks: Cells,
}

/// Collects findings, filling the severity from the code table.
struct Findings(Vec<Finding>);

impl Findings {
    fn push(
        &mut self,
        code: &'static str,
        product: Option<ProductId>,
        cell: Option<(usize, usize)>,
        path: Option<&str>,
        message: String,
    ) {
        self.0.push(Finding {
            code,
            severity: severity(code),
            product_id: product.map(|p| p.to_string()),
            elevation_cm: cell.map(|(e, _)| Elevation::HEIGHTS_CM[e]),
            rotation_deg: cell.map(|(_, r)| rotation_deg(r)),
            path: path.map(str::to_owned),
            message,
        });
    }
}

fn rotation_deg(index: usize) -> u16 {
    // index < 12, so the product fits easily.
    u16::try_from(index * 30).unwrap_or(u16::MAX)
}

/// The grid cell a model record names, if it names a valid one.
fn cell_of(record: &AssetRecord) -> Option<(usize, usize)> {
    let e = Elevation::HEIGHTS_CM
        .iter()
        .position(|&h| Some(h) == record.elevation_cm)?;
    let deg = record.rotation_deg?;
    (deg % 30 == 0 && deg <= 330).then(|| (e, usize::from(deg / 30)))
}

fn cell_text(product: ProductId, (e, r): (usize, usize)) -> String {
    format!(
        "{product} {} cm {}°",
        Elevation::HEIGHTS_CM[e],
        rotation_deg(r)
    )
}

/// A picture's pixel size: the decoded size when the analysis has it, else the header's.
fn pixel_size(record: &AssetRecord, analysis: Option<&BlobAnalysis>) -> Option<(u32, u32)> {
    analysis
        .filter(|a| a.decoded)
        .and_then(|a| a.width.zip(a.height))
        .or_else(|| record.metadata.width.zip(record.metadata.height))
}

fn size_text(size: Option<(u32, u32)>) -> String {
    size.map_or_else(|| "no known size".to_owned(), |(w, h)| format!("{w}x{h}"))
}

type Camera = (Option<String>, Option<String>);

fn camera_of(record: &AssetRecord) -> Camera {
    (
        record.metadata.camera_make.clone(),
        record.metadata.camera_model.clone(),
    )
}

fn camera_text(camera: &Camera) -> String {
    match camera {
        (None, None) => "no camera".to_owned(),
        (make, model) => format!(
            "{} {}",
            make.as_deref().unwrap_or("?"),
            model.as_deref().unwrap_or("?")
        ),
    }
}

/// The most common camera among the views; ties go to the smallest, so runs agree.
fn majority_camera(records: &[AssetRecord], grid: &Grid) -> Option<Camera> {
    let mut counts: BTreeMap<Camera, usize> = BTreeMap::new();
    for &i in grid.views.iter().flatten().flatten() {
        *counts.entry(camera_of(&records[i])).or_default() += 1;
    }
    let mut best: Option<(Camera, usize)> = None;
    for (camera, count) in counts {
        if best.as_ref().is_none_or(|(_, c)| count > *c) {
            best = Some((camera, count));
        }
    }
    best.map(|(camera, _)| camera)
}

/// Runs every SHORT check over the inventory with the cached analyses.
pub fn check_short(
    inventory: &ShortInventory,
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
) -> ShortReport {
    let records = &inventory.records;
    let mut out = Findings(Vec::new());
    let catalogue: BTreeMap<ProductId, &Product> = inventory
        .products
        .iter()
        .map(|p| (p.product_id, p))
        .collect();

    let mut grids: BTreeMap<ProductId, Grid> =
        catalogue.keys().map(|&p| (p, Grid::default())).collect();
    let mut queries: Vec<usize> = Vec::new();
    for (i, record) in records.iter().enumerate() {
        match record.role {
            AssetRole::ModelView | AssetRole::ModelMask => {
                let Some(grid) = grids.get_mut(&record.product_id) else {
                    out.push(
                        "view-product-unknown",
                        Some(record.product_id),
                        None,
                        Some(&record.path),
                        format!("expected a catalogue product, found {}", record.product_id),
                    );
                    continue;
                };
                let Some((e, r)) = cell_of(record) else {
                    out.push(
                        "view-bad-cell",
                        Some(record.product_id),
                        None,
                        Some(&record.path),
                        format!(
                            "expected elevation 17, 47 or 68 cm and rotation 0..330° by 30°, \
                             found elevation {:?} cm and rotation {:?}°",
                            record.elevation_cm, record.rotation_deg
                        ),
                    );
                    continue;
                };
                let cells = if record.role == AssetRole::ModelView {
                    &mut grid.views
                } else {
                    &mut grid.masks
                };
                cells[e][r].push(i);
            }
            AssetRole::QueryStill | AssetRole::QueryVideo => queries.push(i),
        }
    }
    for grid in grids.values_mut() {
        for cell in grid.views.iter_mut().chain(grid.masks.iter_mut()).flatten() {
            cell.sort_by(|&a, &b| records[a].path.cmp(&records[b].path));
        }
    }

    // The model views in a fixed order (product, elevation, rotation, path): of two copies,
    // the later one is reported, naming the earlier, so one problem gives one finding.
    let mut views: Vec<(usize, u32)> = Vec::new();
    for (product, grid) in &grids {
        for (e, row) in grid.views.iter().enumerate() {
            for (r, cell) in row.iter().enumerate() {
                let key = u32::from(product.number()) * 36 + (e * ROTATIONS + r) as u32;
                views.extend(cell.iter().map(|&i| (i, key)));
            }
        }
    }
    let duplicated = find_view_duplicates(records, analyses, config, &views, &mut out);
    check_queries_against_views(records, analyses, config, &views, &queries, &mut out);

    let mut coverage = Vec::with_capacity(grids.len());
    for (product, grid) in &grids {
        let majority = majority_camera(records, grid);
        let mut cells = [[CellState::Missing; ROTATIONS]; ELEVATIONS];
        for (e, row) in cells.iter_mut().enumerate() {
            for (r, state) in row.iter_mut().enumerate() {
                *state = check_cell(
                    records,
                    analyses,
                    config,
                    CellContext {
                        product: *product,
                        cell: (e, r),
                        views: &grid.views[e][r],
                        masks: &grid.masks[e][r],
                        majority: majority.as_ref(),
                        duplicated: &duplicated,
                    },
                    &mut out,
                );
            }
        }
        let sound = |e: usize, r: usize| cells[e][r] == CellState::Sound;
        let ts1 = (0..ELEVATIONS).all(|e| (0..ROTATIONS).all(|r| sound(e, r)));
        let ts2 = (0..ELEVATIONS).all(|e| (0..ROTATIONS).step_by(2).all(|r| sound(e, r)));
        let ts3_elevations_cm = (0..ELEVATIONS)
            .filter(|&e| (0..ROTATIONS).all(|r| sound(e, r)))
            .map(|e| Elevation::HEIGHTS_CM[e])
            .collect();
        coverage.push(ProductCoverage {
            product_id: product.to_string(),
            first_release: catalogue[product].first_release.as_str().to_owned(),
            cells,
            covered: ts1,
            subsets: Subsets {
                ts1,
                ts2,
                ts3_elevations_cm,
            },
        });
    }

    check_queries(records, analyses, config, &catalogue, &queries, &mut out);

    let mut findings = out.0;
    findings.sort_by(|a, b| {
        (
            &a.product_id,
            a.elevation_cm,
            a.rotation_deg,
            a.code,
            &a.path,
            &a.message,
        )
            .cmp(&(
                &b.product_id,
                b.elevation_cm,
                b.rotation_deg,
                b.code,
                &b.path,
                &b.message,
            ))
    });
    ShortReport {
        products: catalogue.len(),
        covered: coverage.iter().filter(|c| c.covered).count(),
        findings,
        coverage,
        config: config.clone(),
    }
}

fn record_cell(record: &AssetRecord) -> Option<(usize, usize)> {
    cell_of(record)
}

fn describe(record: &AssetRecord) -> String {
    match record_cell(record) {
        Some(cell) => format!("{} ({})", record.path, cell_text(record.product_id, cell)),
        None => record.path.clone(),
    }
}

/// Exact and perceptual duplicates among model views of different cells (two files of one
/// cell are already `view-duplicate-cell`). Returns the records reported, whose cells are
/// then unsound.
fn find_view_duplicates(
    records: &[AssetRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    views: &[(usize, u32)],
    out: &mut Findings,
) -> std::collections::HashSet<usize> {
    let mut duplicated = std::collections::HashSet::new();
    let mut first_by_sha: HashMap<Sha256, (usize, u32)> = HashMap::new();
    for &(i, key) in views {
        let record = &records[i];
        match first_by_sha.get(&record.sha256) {
            Some(&(first, first_key)) if first_key != key => {
                out.push(
                    "duplicate-exact",
                    Some(record.product_id),
                    record_cell(record),
                    Some(&record.path),
                    format!(
                        "expected distinct bytes per view, found the same bytes as {}",
                        describe(&records[first])
                    ),
                );
                duplicated.insert(i);
            }
            Some(_) => {}
            None => {
                first_by_sha.insert(record.sha256, (i, key));
            }
        }
    }

    // A tight loop over (analysis, cell key, record): 3,600 views make 6.5 M pairs.
    let hashed: Vec<(&BlobAnalysis, u32, usize)> = views
        .iter()
        .filter_map(|&(i, key)| {
            let analysis = analyses.get(&records[i].sha256)?;
            (analysis.decoded && analysis.dhash.is_some()).then_some((analysis, key, i))
        })
        .collect();
    for (j, &(aj, kj, rj)) in hashed.iter().enumerate() {
        if duplicated.contains(&rj) {
            continue;
        }
        let found = hashed[..j].iter().find_map(|&(ai, ki, ri)| {
            if ki == kj || records[ri].sha256 == records[rj].sha256 {
                return None;
            }
            same_picture(ai, aj, config.dhash_threshold).map(|distance| (distance, ri))
        });
        if let Some((distance, ri)) = found {
            let record = &records[rj];
            out.push(
                "duplicate-perceptual",
                Some(record.product_id),
                record_cell(record),
                Some(&record.path),
                format!(
                    "expected a distinct picture per view, found the same picture as {} \
                     (dhash distance {}, threshold {})",
                    describe(&records[ri]),
                    distance,
                    config.dhash_threshold
                ),
            );
            duplicated.insert(rj);
        }
    }
    duplicated
}

pub use super::analyse::THUMBNAIL_MAX_DIFFERENCE;

/// Query stills equal to a model view, exactly or perceptually: training data in a test.
fn check_queries_against_views(
    records: &[AssetRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    views: &[(usize, u32)],
    queries: &[usize],
    out: &mut Findings,
) {
    let mut by_sha: HashMap<Sha256, usize> = HashMap::new();
    for &(i, _) in views {
        by_sha.entry(records[i].sha256).or_insert(i);
    }
    let hashed: Vec<(&BlobAnalysis, usize)> = views
        .iter()
        .filter_map(|&(i, _)| {
            let analysis = analyses.get(&records[i].sha256)?;
            (analysis.decoded && analysis.dhash.is_some()).then_some((analysis, i))
        })
        .collect();
    for &q in queries {
        let query = &records[q];
        if query.role != AssetRole::QueryStill {
            continue;
        }
        if let Some(&view) = by_sha.get(&query.sha256) {
            out.push(
                "duplicate-exact",
                Some(query.product_id),
                None,
                Some(&query.path),
                format!(
                    "expected a query distinct from every model view, found the same bytes as {}",
                    describe(&records[view])
                ),
            );
            continue;
        }
        let Some(aq) = analyses.get(&query.sha256) else {
            continue;
        };
        let found = hashed.iter().find_map(|&(av, view)| {
            same_picture(av, aq, config.dhash_threshold).map(|distance| (distance, view))
        });
        if let Some((distance, view)) = found {
            out.push(
                "duplicate-perceptual",
                Some(query.product_id),
                None,
                Some(&query.path),
                format!(
                    "expected a query distinct from every model view, found the same picture \
                     as {} (dhash distance {}, threshold {})",
                    describe(&records[view]),
                    distance,
                    config.dhash_threshold
                ),
            );
        }
    }
}

struct CellContext<'a> {
    product: ProductId,
    cell: (usize, usize),
    views: &'a [usize],
    masks: &'a [usize],
    majority: Option<&'a Camera>,
    duplicated: &'a std::collections::HashSet<usize>,
}

/// Checks one cell and reports each of its problems once; returns its state.
fn check_cell(
    records: &[AssetRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    ctx: CellContext<'_>,
    out: &mut Findings,
) -> CellState {
    let product = Some(ctx.product);
    let cell = Some(ctx.cell);
    let here = cell_text(ctx.product, ctx.cell);
    let paths = |list: &[usize]| {
        list.iter()
            .map(|&i| records[i].path.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };

    let view = match ctx.views {
        [] => {
            out.push(
                "view-missing",
                product,
                cell,
                None,
                format!("expected one view for {here}, found none"),
            );
            for &m in ctx.masks {
                out.push(
                    "mask-without-view",
                    product,
                    cell,
                    Some(&records[m].path),
                    format!("expected a view for this mask of {here}, found none"),
                );
            }
            return CellState::Missing;
        }
        [one] => *one,
        many => {
            for &v in many {
                out.push(
                    "view-duplicate-cell",
                    product,
                    cell,
                    Some(&records[v].path),
                    format!(
                        "expected one view for {here}, found {}: {}",
                        many.len(),
                        paths(many)
                    ),
                );
            }
            return CellState::Duplicate;
        }
    };

    let record = &records[view];
    let analysis = analyses.get(&record.sha256);
    let mut unsound = false;
    let mut wrong_size = false;
    let mut readable = true;
    match analysis {
        None => {
            out.push(
                "view-not-analysed",
                product,
                cell,
                Some(&record.path),
                "expected a pixel analysis of the view, found none".to_owned(),
            );
            unsound = true;
        }
        Some(a) if !a.decoded => {
            out.push(
                "view-unreadable",
                product,
                cell,
                Some(&record.path),
                format!(
                    "expected decodable pixels, found {}",
                    a.error.as_deref().unwrap_or("a decoding failure")
                ),
            );
            unsound = true;
            readable = false;
        }
        Some(_) => {}
    }
    let view_size = pixel_size(record, analysis);
    if readable && !view_size.is_some_and(|s| config.view_sizes.contains(&s)) {
        let expected: Vec<String> = config
            .view_sizes
            .iter()
            .map(|&s| size_text(Some(s)))
            .collect();
        out.push(
            "view-wrong-size",
            product,
            cell,
            Some(&record.path),
            format!(
                "expected {}, found {}",
                expected.join(" or "),
                size_text(view_size)
            ),
        );
        wrong_size = true;
    }
    let camera = camera_of(record);
    if let Some(majority) = ctx.majority.filter(|m| **m != camera) {
        out.push(
            "view-camera-mismatch",
            product,
            cell,
            Some(&record.path),
            format!(
                "expected {} like most views of {}, found {}",
                camera_text(majority),
                ctx.product,
                camera_text(&camera)
            ),
        );
        unsound = true;
    }
    if let Some(o) = record.metadata.orientation.filter(|&o| o != 1) {
        out.push(
            "view-orientation",
            product,
            cell,
            Some(&record.path),
            format!("expected exif orientation 1 or none, found {o}"),
        );
    }
    if ctx.duplicated.contains(&view) {
        unsound = true;
    }

    let mut bad_mask = false;
    let mut duplicate_mask = false;
    match ctx.masks {
        [] => {
            out.push(
                "mask-missing",
                product,
                cell,
                Some(&record.path),
                format!("expected a mask for {here}, found none"),
            );
            bad_mask = true;
        }
        [mask] => {
            bad_mask = !check_mask(
                &records[*mask],
                analyses,
                config,
                // A view of the wrong size is reported once, not again through its mask.
                (readable && !wrong_size).then_some(view_size).flatten(),
                (product, cell),
                out,
            );
        }
        many => {
            for &m in many {
                out.push(
                    "view-duplicate-cell",
                    product,
                    cell,
                    Some(&records[m].path),
                    format!(
                        "expected one mask for {here}, found {}: {}",
                        many.len(),
                        paths(many)
                    ),
                );
            }
            duplicate_mask = true;
        }
    }

    if duplicate_mask {
        CellState::Duplicate
    } else if wrong_size {
        CellState::WrongSize
    } else if unsound {
        CellState::Unsound
    } else if bad_mask {
        CellState::BadMask
    } else {
        CellState::Sound
    }
}

/// Checks the one mask of a cell against its view's size; returns whether it is sound.
fn check_mask(
    mask: &AssetRecord,
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    view_size: Option<(u32, u32)>,
    (product, cell): (Option<ProductId>, Option<(usize, usize)>),
    out: &mut Findings,
) -> bool {
    let path = Some(mask.path.as_str());
    let analysis = analyses.get(&mask.sha256);
    let Some(a) = analysis else {
        out.push(
            "mask-not-analysed",
            product,
            cell,
            path,
            "expected a pixel analysis of the mask, found none".to_owned(),
        );
        return false;
    };
    if !a.decoded {
        out.push(
            "mask-unreadable",
            product,
            cell,
            path,
            format!(
                "expected decodable pixels, found {}",
                a.error.as_deref().unwrap_or("a decoding failure")
            ),
        );
        return false;
    }
    let mut sound = true;
    let mask_size = pixel_size(mask, analysis);
    if let Some(view_size) = view_size
        && mask_size != Some(view_size)
    {
        out.push(
            "mask-size-mismatch",
            product,
            cell,
            path,
            format!(
                "expected the view's size {}, found {}",
                size_text(Some(view_size)),
                size_text(mask_size)
            ),
        );
        sound = false;
    }
    let Some(stats) = &a.mask else {
        out.push(
            "mask-not-analysed",
            product,
            cell,
            path,
            "expected mask statistics in the analysis, found none".to_owned(),
        );
        return false;
    };
    if stats.levels.iter().any(|l| !config.mask_levels.contains(l)) {
        out.push(
            "mask-not-binary",
            product,
            cell,
            path,
            format!(
                "expected grey levels among {:?}, found {:?}",
                config.mask_levels, stats.levels
            ),
        );
        sound = false;
    }
    if stats.object_pixels == 0 {
        out.push(
            "mask-empty",
            product,
            cell,
            path,
            "expected object pixels, found none".to_owned(),
        );
        sound = false;
    } else if "tblr".chars().all(|c| stats.edges.contains(c)) {
        out.push(
            "mask-full",
            product,
            cell,
            path,
            match stats.bbox {
                Some((x0, y0, x1, y1)) => format!(
                    "expected an object inside the frame, found one touching all four edges \
                     (bounding box x {x0}–{x1}, y {y0}–{y1})"
                ),
                None => "expected an object inside the frame, found one touching all four \
                         edges"
                    .to_owned(),
            },
        );
        sound = false;
    }
    sound
}

/// Whether a size lies in the published range, comparing smaller with smaller side and larger
/// with larger, so portrait and landscape shots are judged alike.
fn in_range(size: (u32, u32), min: (u32, u32), max: (u32, u32)) -> bool {
    let sorted = |(a, b): (u32, u32)| (a.min(b), a.max(b));
    let (small, large) = sorted(size);
    let (min_small, min_large) = sorted(min);
    let (max_small, max_large) = sorted(max);
    (min_small..=max_small).contains(&small) && (min_large..=max_large).contains(&large)
}

fn check_queries(
    records: &[AssetRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    catalogue: &BTreeMap<ProductId, &Product>,
    queries: &[usize],
    out: &mut Findings,
) {
    // Stills per (volunteer, product, session), only for SHORT-30 products: others are
    // already reported as wrong products, and counting them would only add noise.
    let mut stills: BTreeMap<(String, ProductId, String), usize> = BTreeMap::new();
    for &q in queries {
        let query = &records[q];
        let product = Some(query.product_id);
        let path = Some(query.path.as_str());
        let is_still = query.role == AssetRole::QueryStill;
        let mut short30 = false;
        match catalogue.get(&query.product_id) {
            None => out.push(
                "query-product-unknown",
                product,
                None,
                path,
                format!("expected a catalogue product, found {}", query.product_id),
            ),
            Some(p) if p.first_release != FirstRelease::Short30 => out.push(
                "query-product-not-short30",
                product,
                None,
                path,
                format!(
                    "expected a SHORT-30 product, found {} of {}",
                    query.product_id,
                    p.first_release.as_str()
                ),
            ),
            Some(_) => short30 = true,
        }

        let analysis = analyses.get(&query.sha256);
        let unreadable = query.metadata.error.clone().or_else(|| {
            analysis.filter(|a| is_still && !a.decoded).map(|a| {
                a.error
                    .clone()
                    .unwrap_or_else(|| "a decoding failure".into())
            })
        });
        if let Some(error) = &unreadable {
            out.push(
                "query-unreadable",
                product,
                None,
                path,
                format!("expected a readable file, found {error}"),
            );
        } else {
            let media = query
                .metadata
                .media_type
                .as_deref()
                .unwrap_or("no media type");
            if is_still && !query.metadata.is_still_image() {
                out.push(
                    "query-group-mismatch",
                    product,
                    None,
                    path,
                    format!("expected an image for a still query, found {media}"),
                );
            } else if !is_still && !query.metadata.is_video() {
                out.push(
                    "query-group-mismatch",
                    product,
                    None,
                    path,
                    format!("expected a video for a video query, found {media}"),
                );
            } else if let (Some(group), Some(expected)) = (
                query.group,
                query.condition.and_then(|c| query.role.query_group(c)),
            ) && group != expected
            {
                out.push(
                    "query-group-mismatch",
                    product,
                    None,
                    path,
                    format!("expected group {expected}, found {group}"),
                );
            }
            if let Some(size) = pixel_size(query, analysis)
                && !in_range(size, config.query_min, config.query_max)
            {
                out.push(
                    "query-resolution-out-of-range",
                    product,
                    None,
                    path,
                    format!(
                        "expected between {} and {} in either orientation, found {}",
                        size_text(Some(config.query_min)),
                        size_text(Some(config.query_max)),
                        size_text(Some(size))
                    ),
                );
            }
        }

        let no_phone = query.device_make.is_none()
            && query.device_model.is_none()
            && query.metadata.camera_make.is_none()
            && query.metadata.camera_model.is_none();
        if no_phone {
            out.push(
                "query-phone-unknown",
                product,
                None,
                path,
                "expected a phone make and model from metadata or the volunteer's declaration, \
                 found neither"
                    .to_owned(),
            );
        }
        if !is_still && query.frames_state.as_deref() != Some("extracted") {
            out.push(
                "query-video-frames-pending",
                product,
                None,
                path,
                format!(
                    "expected extracted frames, found frames {}",
                    query.frames_state.as_deref().unwrap_or("not recorded")
                ),
            );
        }
        if is_still && short30 {
            let volunteer = query.volunteer.clone().unwrap_or_else(|| "unknown".into());
            let session = query
                .condition
                .map_or_else(|| "unknown".to_owned(), |c| c.as_str().to_owned());
            *stills
                .entry((volunteer, query.product_id, session))
                .or_default() += 1;
        }
    }
    for ((volunteer, product, session), count) in stills {
        if count < config.min_stills {
            out.push(
                "query-too-few-stills",
                Some(product),
                None,
                None,
                format!(
                    "expected at least {} stills from volunteer {volunteer} of {product} in the \
                     {session} session, found {count}",
                    config.min_stills
                ),
            );
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use curator_schema::{AnalysisKind, Condition, MaskStats, MediaMetadata};

    pub(crate) const FULL: (u32, u32) = (4928, 3264);

    /// A far-from-everything 64-bit value per seed (splitmix64), so that random pairs sit
    /// about 32 bits apart, far above the threshold.
    pub(crate) fn scramble(seed: u64) -> u64 {
        curator_schema::random::splitmix64(seed)
    }

    pub(crate) fn record(role: AssetRole, product: u16, path: &str, sha: Sha256) -> AssetRecord {
        AssetRecord {
            asset_id: 0,
            path: path.to_owned(),
            sha256: sha,
            bytes: 1,
            metadata: MediaMetadata {
                media_type: Some("image/png".into()),
                camera_make: Some("Canon".into()),
                camera_model: Some("EOS 600D".into()),
                ..MediaMetadata::default()
            },
            role,
            product_id: ProductId::new(product).unwrap(),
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
            blob_path: String::new(),
            contribution_id: None,
        }
    }

    pub(crate) fn picture(sha: Sha256, size: (u32, u32), dhash: u64) -> BlobAnalysis {
        BlobAnalysis {
            sha256: sha,
            version: 1,
            kind: AnalysisKind::Picture,
            decoded: true,
            error: None,
            width: Some(size.0),
            height: Some(size.1),
            dhash: Some(dhash),
            thumbnail: None,
            mask: None,
        }
    }

    pub(crate) fn mask_analysis(sha: Sha256, size: (u32, u32), object_pixels: u64) -> BlobAnalysis {
        BlobAnalysis {
            sha256: sha,
            version: 1,
            kind: AnalysisKind::Mask,
            decoded: true,
            error: None,
            width: Some(size.0),
            height: Some(size.1),
            dhash: None,
            thumbnail: None,
            mask: Some(MaskStats {
                levels: if object_pixels == 0 {
                    vec![0]
                } else {
                    vec![0, 255]
                },
                object_pixels,
                bbox: (object_pixels > 0).then_some((10, 10, 100, 100)),
                edges: String::new(),
            }),
        }
    }

    /// The test's store: records plus analyses.
    #[derive(Default)]
    pub(crate) struct Fixture {
        pub inventory: ShortInventory,
        pub analyses: HashMap<Sha256, BlobAnalysis>,
    }

    impl Fixture {
        pub(crate) fn product(&mut self, n: u16, release: FirstRelease) {
            self.inventory.products.push(Product {
                product_id: ProductId::new(n).unwrap(),
                name: format!("product {n}"),
                first_release: release,
            });
        }

        /// Adds a view and its mask to a cell; returns the view's record index.
        pub(crate) fn cell(&mut self, n: u16, e: usize, r: usize, tag: &str) -> usize {
            let (cm, deg) = (Elevation::HEIGHTS_CM[e], rotation_deg(r));
            let view_sha = Sha256::of_bytes(format!("view {n} {e} {r} {tag}").as_bytes());
            let mut view = record(
                AssetRole::ModelView,
                n,
                &format!("prd{n:03}/e{}/r{r:02}{tag}.png", e + 1),
                view_sha,
            );
            view.elevation_cm = Some(cm);
            view.rotation_deg = Some(deg);
            view.metadata.width = Some(FULL.0);
            view.metadata.height = Some(FULL.1);
            let seed = u64::from(n) * 1000 + (e * 12 + r) as u64 * 10 + tag.len() as u64;
            self.analyses
                .insert(view_sha, picture(view_sha, FULL, scramble(seed)));
            let mask_sha = Sha256::of_bytes(format!("mask {n} {e} {r} {tag}").as_bytes());
            let mut mask = record(
                AssetRole::ModelMask,
                n,
                &format!("prd{n:03}/e{}/r{r:02}{tag}_mask.png", e + 1),
                mask_sha,
            );
            mask.elevation_cm = Some(cm);
            mask.rotation_deg = Some(deg);
            self.analyses
                .insert(mask_sha, mask_analysis(mask_sha, FULL, 5000));
            self.inventory.records.push(view);
            self.inventory.records.push(mask);
            self.inventory.records.len() - 2
        }

        pub(crate) fn complete(&mut self, n: u16, release: FirstRelease) {
            self.product(n, release);
            for e in 0..3 {
                for r in 0..12 {
                    self.cell(n, e, r, "");
                }
            }
        }

        fn find(&self, n: u16, role: AssetRole, cm: u16, deg: u16) -> usize {
            self.inventory
                .records
                .iter()
                .position(|x| {
                    x.role == role
                        && x.product_id.number() == n
                        && x.elevation_cm == Some(cm)
                        && x.rotation_deg == Some(deg)
                })
                .unwrap()
        }

        pub(crate) fn check(&self) -> ShortReport {
            check_short(&self.inventory, &self.analyses, &ShortConfig::default())
        }
    }

    fn summary(report: &ShortReport) -> Vec<(&'static str, String, Option<u16>, Option<u16>)> {
        report
            .findings
            .iter()
            .map(|f| {
                (
                    f.code,
                    f.product_id.clone().unwrap_or_default(),
                    f.elevation_cm,
                    f.rotation_deg,
                )
            })
            .collect()
    }

    #[test]
    fn a_complete_product_is_covered_with_every_subset() {
        let mut fx = Fixture::default();
        fx.complete(1, FirstRelease::Short30);
        let report = fx.check();
        assert!(report.findings.is_empty(), "{:#?}", report.findings);
        assert_eq!((report.products, report.covered), (1, 1));
        let c = &report.coverage[0];
        assert!(c.covered && c.subsets.ts1 && c.subsets.ts2);
        assert_eq!(c.subsets.ts3_elevations_cm, [17, 47, 68]);
        assert_eq!(c.first_release, "SHORT-30");
    }

    #[test]
    fn damaged_cells_are_named_exactly() {
        let mut fx = Fixture::default();
        fx.complete(1, FirstRelease::Short30);
        fx.complete(2, FirstRelease::Short30);
        fx.complete(3, FirstRelease::Short100);

        // Product 2: a deleted cell (view and mask).
        let v = fx.find(2, AssetRole::ModelView, 17, 0);
        fx.inventory.records.remove(v);
        let m = fx.find(2, AssetRole::ModelMask, 17, 0);
        fx.inventory.records.remove(m);
        // A second file for one cell.
        let extra = fx.cell(2, 0, 1, "_copy");
        fx.inventory.records.remove(extra + 1); // only the view, the cell keeps one mask
        // A resized duplicate: the view of 47 cm 90° is the 17 cm 60° picture at rendition size.
        let source = fx.find(2, AssetRole::ModelView, 17, 60);
        let source_hash = fx.analyses[&fx.inventory.records[source].sha256]
            .dhash
            .unwrap();
        let resized = fx.find(2, AssetRole::ModelView, 47, 90);
        let resized_sha = fx.inventory.records[resized].sha256;
        fx.analyses.insert(
            resized_sha,
            picture(resized_sha, (986, 653), source_hash ^ 0b101),
        );
        let resized_mask = fx.find(2, AssetRole::ModelMask, 47, 90);
        let resized_mask_sha = fx.inventory.records[resized_mask].sha256;
        fx.analyses.insert(
            resized_mask_sha,
            mask_analysis(resized_mask_sha, (986, 653), 300),
        );
        // A blank mask.
        let blank = fx.find(2, AssetRole::ModelMask, 47, 120);
        let blank_sha = fx.inventory.records[blank].sha256;
        fx.analyses
            .insert(blank_sha, mask_analysis(blank_sha, FULL, 0));
        // A mask of the wrong size.
        let small = fx.find(2, AssetRole::ModelMask, 68, 150);
        let small_sha = fx.inventory.records[small].sha256;
        fx.analyses
            .insert(small_sha, mask_analysis(small_sha, (986, 653), 300));
        // One view from another camera.
        let other = fx.find(2, AssetRole::ModelView, 68, 180);
        fx.inventory.records[other].metadata.camera_model = Some("EOS 5D".into());
        // Product 3: only an odd rotation missing, so TS2 and two TS3 elevations survive.
        let v = fx.find(3, AssetRole::ModelView, 47, 30);
        fx.inventory.records.remove(v);
        let m = fx.find(3, AssetRole::ModelMask, 47, 30);
        fx.inventory.records.remove(m);

        let report = fx.check();
        let p2 = |code, e, r| (code, "prd002".to_owned(), Some(e), Some(r));
        assert_eq!(
            summary(&report),
            vec![
                p2("view-missing", 17, 0),
                p2("view-duplicate-cell", 17, 30),
                p2("view-duplicate-cell", 17, 30),
                p2("duplicate-perceptual", 47, 90),
                p2("mask-empty", 47, 120),
                p2("mask-size-mismatch", 68, 150),
                p2("view-camera-mismatch", 68, 180),
                ("view-missing", "prd003".to_owned(), Some(47), Some(30)),
            ]
        );
        let perceptual = &report.findings[3];
        assert!(
            perceptual.message.contains("distance 2, threshold 6"),
            "{}",
            perceptual.message
        );
        assert!(perceptual.message.contains("prd002 17 cm 60°"));
        assert_eq!(perceptual.severity, super::super::Severity::Error);
        assert!(
            report
                .findings
                .iter()
                .all(|f| super::super::codes::explain(f.code).is_some())
        );

        assert_eq!((report.products, report.covered), (3, 1));
        let c2 = &report.coverage[1];
        assert_eq!(c2.cells[0][0], CellState::Missing);
        assert_eq!(c2.cells[0][1], CellState::Duplicate);
        assert_eq!(c2.cells[1][3], CellState::Unsound);
        assert_eq!(c2.cells[1][4], CellState::BadMask);
        assert_eq!(c2.cells[2][5], CellState::BadMask);
        assert_eq!(c2.cells[2][6], CellState::Unsound);
        assert_eq!(c2.cells[0][2], CellState::Sound);
        let sound = c2
            .cells
            .iter()
            .flatten()
            .filter(|s| **s == CellState::Sound);
        assert_eq!(sound.count(), 30);
        assert!(!c2.subsets.ts1 && !c2.subsets.ts2);
        assert!(c2.subsets.ts3_elevations_cm.is_empty());
        let c3 = &report.coverage[2];
        assert!(!c3.covered && c3.subsets.ts2);
        assert_eq!(c3.subsets.ts3_elevations_cm, [17, 68]);
        assert_eq!(c3.first_release, "SHORT-100");
    }

    #[test]
    fn wrong_sizes_unreadable_views_and_exact_copies_are_found() {
        let mut fx = Fixture::default();
        fx.complete(1, FirstRelease::Short30);
        let wrong = fx.find(1, AssetRole::ModelView, 17, 0);
        let sha = fx.inventory.records[wrong].sha256;
        fx.analyses.insert(sha, picture(sha, (1000, 700), 42));
        let broken = fx.find(1, AssetRole::ModelView, 17, 30);
        let sha = fx.inventory.records[broken].sha256;
        if let Some(a) = fx.analyses.get_mut(&sha) {
            a.decoded = false;
            a.error = Some("truncated".into());
        }
        let original = fx.find(1, AssetRole::ModelView, 47, 0);
        let copy = fx.find(1, AssetRole::ModelView, 68, 0);
        fx.inventory.records[copy].sha256 = fx.inventory.records[original].sha256;
        let report = fx.check();
        let codes: Vec<_> = summary(&report)
            .into_iter()
            .map(|(c, _, e, r)| (c, e.unwrap(), r.unwrap()))
            .collect();
        assert_eq!(
            codes,
            [
                ("view-wrong-size", 17, 0),
                ("view-unreadable", 17, 30),
                ("duplicate-exact", 68, 0)
            ]
        );
        assert_eq!(report.coverage[0].cells[0][0], CellState::WrongSize);
    }

    fn query(
        fx: &mut Fixture,
        role: AssetRole,
        product: u16,
        volunteer: &str,
        condition: Condition,
        path: &str,
    ) -> usize {
        let sha = Sha256::of_bytes(path.as_bytes());
        let mut q = record(role, product, path, sha);
        q.volunteer = Some(volunteer.into());
        q.condition = Some(condition);
        q.group = role.query_group(condition);
        q.device_make = Some("Apple".into());
        q.device_model = Some("iPhone 6".into());
        q.metadata.camera_make = Some("Apple".into());
        q.metadata.camera_model = Some("iPhone 6".into());
        q.metadata.media_type = Some(if role == AssetRole::QueryVideo {
            "video/mp4".into()
        } else {
            "image/jpeg".into()
        });
        q.metadata.width = Some(1280);
        q.metadata.height = Some(960);
        if role == AssetRole::QueryVideo {
            q.frames_state = Some("extracted".into());
        } else {
            let seed = 1_000_000 + fx.inventory.records.len() as u64;
            fx.analyses
                .insert(sha, picture(sha, (1280, 960), scramble(seed)));
        }
        fx.inventory.records.push(q);
        fx.inventory.records.len() - 1
    }

    #[test]
    fn query_checks_find_each_problem_once() {
        use AssetRole::{QueryStill, QueryVideo};
        use Condition::{Blindfolded, Sighted};
        let mut fx = Fixture::default();
        fx.complete(1, FirstRelease::Short30);
        fx.complete(2, FirstRelease::Short100);
        for i in 0..5 {
            query(
                &mut fx,
                QueryStill,
                1,
                "v01",
                Sighted,
                &format!("q/v01/sg/{i}.jpg"),
            );
        }
        let no_phone = query(
            &mut fx,
            QueryStill,
            1,
            "v01",
            Sighted,
            "q/v01/sg/nophone.jpg",
        );
        let r = &mut fx.inventory.records[no_phone];
        r.device_make = None;
        r.device_model = None;
        r.metadata.camera_make = None;
        r.metadata.camera_model = None;
        let low = query(&mut fx, QueryStill, 1, "v01", Sighted, "q/v01/sg/low.jpg");
        let sha = fx.inventory.records[low].sha256;
        fx.analyses.insert(sha, picture(sha, (200, 150), 7));
        // Portrait within range must pass: 960 x 1280.
        let portrait = query(
            &mut fx,
            QueryStill,
            1,
            "v01",
            Sighted,
            "q/v01/sg/portrait.jpg",
        );
        let sha = fx.inventory.records[portrait].sha256;
        fx.analyses
            .insert(sha, picture(sha, (960, 1280), scramble(77)));
        // A query still that is a model view's bytes, and one that is its picture re-encoded.
        let view = fx.find(1, AssetRole::ModelView, 47, 210);
        let view_sha = fx.inventory.records[view].sha256;
        let view_hash = fx.analyses[&view_sha].dhash.unwrap();
        let exact = query(&mut fx, QueryStill, 1, "v01", Sighted, "q/v01/sg/exact.jpg");
        fx.inventory.records[exact].sha256 = view_sha;
        let similar = query(
            &mut fx,
            QueryStill,
            1,
            "v01",
            Sighted,
            "q/v01/sg/similar.jpg",
        );
        let sha = fx.inventory.records[similar].sha256;
        fx.analyses
            .insert(sha, picture(sha, (1280, 960), view_hash ^ 0b1000_0001));
        query(
            &mut fx,
            QueryStill,
            99,
            "v01",
            Sighted,
            "q/v01/sg/unknown.jpg",
        );
        query(
            &mut fx,
            QueryStill,
            2,
            "v01",
            Sighted,
            "q/v01/sg/short100.jpg",
        );
        for i in 0..3 {
            query(
                &mut fx,
                QueryStill,
                1,
                "v02",
                Blindfolded,
                &format!("q/v02/bf/{i}.jpg"),
            );
        }
        let pending = query(
            &mut fx,
            QueryVideo,
            1,
            "v01",
            Sighted,
            "q/v01/sg/pending.mp4",
        );
        fx.inventory.records[pending].frames_state = Some("pending".into());
        query(&mut fx, QueryVideo, 1, "v01", Sighted, "q/v01/sg/done.mp4");
        let not_image = query(&mut fx, QueryStill, 1, "v03", Sighted, "q/v03/sg/clip.jpg");
        fx.inventory.records[not_image].metadata.media_type = Some("video/mp4".into());

        let report = fx.check();
        let mut got: Vec<(&str, Option<String>)> = report
            .findings
            .iter()
            .map(|f| (f.code, f.path.clone()))
            .collect();
        got.sort();
        let p = |s: &str| Some(s.to_owned());
        let mut expected = vec![
            ("query-phone-unknown", p("q/v01/sg/nophone.jpg")),
            ("query-resolution-out-of-range", p("q/v01/sg/low.jpg")),
            ("duplicate-exact", p("q/v01/sg/exact.jpg")),
            // The copied view's bytes are 4928x3264, larger than any published query.
            ("query-resolution-out-of-range", p("q/v01/sg/exact.jpg")),
            ("duplicate-perceptual", p("q/v01/sg/similar.jpg")),
            ("query-product-unknown", p("q/v01/sg/unknown.jpg")),
            ("query-product-not-short30", p("q/v01/sg/short100.jpg")),
            ("query-too-few-stills", None),
            ("query-too-few-stills", None),
            ("query-video-frames-pending", p("q/v01/sg/pending.mp4")),
            ("query-group-mismatch", p("q/v03/sg/clip.jpg")),
        ];
        expected.sort();
        assert_eq!(got, expected, "{:#?}", report.findings);
        let few: Vec<&str> = report
            .findings
            .iter()
            .filter(|f| f.code == "query-too-few-stills")
            .map(|f| f.message.as_str())
            .collect();
        assert!(few.iter().any(|m| m.contains("v02")
            && m.contains("prd001")
            && m.contains("blindfolded")
            && m.contains("found 3")));
        assert!(
            few.iter()
                .any(|m| m.contains("v03") && m.contains("found 1"))
        );
        let similar = report
            .findings
            .iter()
            .find(|f| f.code == "duplicate-perceptual")
            .unwrap();
        assert!(similar.message.contains("distance 2, threshold 6"));
        assert!(report.coverage[0].covered);
    }
}
