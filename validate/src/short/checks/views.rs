//! The checks of a cell's model view and mask: analysis, size, camera, orientation, and the
//! mask's levels, size and object.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::Arc;

use curator_schema::{BlobAnalysis, ProductId, Sha256};

use super::record::CheckRecord;
use super::{Findings, Grid, cell_text, pixel_size, size_text};
use crate::short::{CellState, ShortConfig};

pub(super) type Camera = (Option<Arc<str>>, Option<Arc<str>>);

fn camera_of(record: &CheckRecord) -> Camera {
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
pub(super) fn majority_camera(records: &[CheckRecord], grid: &Grid) -> Option<Camera> {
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

/// What the check of one cell needs besides the records and analyses: which cell it is, its
/// views and masks, the camera most of the product's views were taken with, and the views
/// already reported as duplicates.
pub(super) struct CellContext<'a> {
    pub(super) product: ProductId,
    pub(super) cell: (usize, usize),
    pub(super) views: &'a [usize],
    pub(super) masks: &'a [usize],
    pub(super) majority: Option<&'a Camera>,
    pub(super) duplicated: &'a HashSet<usize>,
}

/// Checks one cell and reports each of its problems once; returns its state.
pub(super) fn check_cell(
    records: &[CheckRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    ctx: CellContext<'_>,
    out: &mut Findings,
) -> CellState {
    let view = match the_view(records, &ctx, out) {
        Ok(view) => view,
        Err(state) => return state,
    };
    let record = &records[view];
    let checked = check_view(record, analyses, config, &ctx, out);
    let unsound = checked.unsound || ctx.duplicated.contains(&view);
    // A view of the wrong size is reported once, not again through its mask.
    let view_size = (checked.readable && !checked.wrong_size)
        .then_some(checked.size)
        .flatten();
    let masks = check_masks(records, analyses, config, &ctx, record, view_size, out);

    if masks == Masks::Duplicate {
        CellState::Duplicate
    } else if checked.wrong_size {
        CellState::WrongSize
    } else if unsound {
        CellState::Unsound
    } else if masks == Masks::Bad {
        CellState::BadMask
    } else {
        CellState::Sound
    }
}

/// The paths of the records listed, for a finding that names them all.
fn paths(records: &[CheckRecord], list: &[usize]) -> String {
    list.iter()
        .map(|&i| &*records[i].path)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The one view of a cell; reports a cell of none or of several, whose state is then
/// already known.
fn the_view(
    records: &[CheckRecord],
    ctx: &CellContext<'_>,
    out: &mut Findings,
) -> Result<usize, CellState> {
    let product = Some(ctx.product);
    let cell = Some(ctx.cell);
    let here = cell_text(ctx.product, ctx.cell);
    match ctx.views {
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
            Err(CellState::Missing)
        }
        [one] => Ok(*one),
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
                        paths(records, many)
                    ),
                );
            }
            Err(CellState::Duplicate)
        }
    }
}

/// What the checks of a cell's one view found.
struct ViewCheck {
    /// Unanalysed, unreadable or taken with another camera than most views.
    unsound: bool,
    /// Of a size that is not a model view's.
    wrong_size: bool,
    /// Its pixels decode, or nothing says they do not.
    readable: bool,
    /// Its pixel size, if known.
    size: Option<(u32, u32)>,
}

/// Checks a cell's one view: its analysis, size, camera and orientation.
fn check_view(
    record: &CheckRecord,
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    ctx: &CellContext<'_>,
    out: &mut Findings,
) -> ViewCheck {
    let product = Some(ctx.product);
    let cell = Some(ctx.cell);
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
    ViewCheck {
        unsound,
        wrong_size,
        readable,
        size: view_size,
    }
}

/// What the checks of a cell's masks found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Masks {
    /// One mask, and a sound one.
    Sound,
    /// No mask, or one that is not sound.
    Bad,
    /// More than one mask.
    Duplicate,
}

/// Checks that a cell has one mask and that it is sound; `view_size` is the view's size when
/// the mask is to be held to it.
fn check_masks(
    records: &[CheckRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    ctx: &CellContext<'_>,
    view: &CheckRecord,
    view_size: Option<(u32, u32)>,
    out: &mut Findings,
) -> Masks {
    let product = Some(ctx.product);
    let cell = Some(ctx.cell);
    let here = cell_text(ctx.product, ctx.cell);
    match ctx.masks {
        [] => {
            out.push(
                "mask-missing",
                product,
                cell,
                Some(&view.path),
                format!("expected a mask for {here}, found none"),
            );
            Masks::Bad
        }
        [mask] => {
            let sound = check_mask(
                &records[*mask],
                analyses,
                config,
                view_size,
                (product, cell),
                out,
            );
            if sound { Masks::Sound } else { Masks::Bad }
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
                        paths(records, many)
                    ),
                );
            }
            Masks::Duplicate
        }
    }
}

/// Checks the one mask of a cell against its view's size; returns whether it is sound.
fn check_mask(
    mask: &CheckRecord,
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    view_size: Option<(u32, u32)>,
    (product, cell): (Option<ProductId>, Option<(usize, usize)>),
    out: &mut Findings,
) -> bool {
    let path = Some(&*mask.path);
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
