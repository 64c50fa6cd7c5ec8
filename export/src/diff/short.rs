//! The SHORT side of a diff: products, views, queries and video frames, relabelled records, and
//! the benchmarks whose inputs changed.

use super::*;

/// Added, removed and changed records feeding one benchmark input.
#[derive(Debug, Default, Clone, Copy)]
pub(super) struct Touched {
    added: u64,
    removed: u64,
    changed: u64,
}

impl Touched {
    /// One record only in the newer release.
    const ADDED: Touched = Touched {
        added: 1,
        removed: 0,
        changed: 0,
    };
    /// One record only in the older release.
    const REMOVED: Touched = Touched {
        added: 0,
        removed: 1,
        changed: 0,
    };

    /// One record in both, changed when any field differs.
    fn compared(fields: &[&str]) -> Touched {
        Touched {
            added: 0,
            removed: 0,
            changed: u64::from(!fields.is_empty()),
        }
    }

    fn any(self) -> bool {
        self.added + self.removed + self.changed > 0
    }

    fn describe(self, what: &str) -> String {
        let mut parts = Vec::new();
        for (n, verb) in [
            (self.added, "added"),
            (self.removed, "removed"),
            (self.changed, "changed"),
        ] {
            if n > 0 {
                parts.push(format!("{n} {verb}"));
            }
        }
        format!("{what}: {}", parts.join(", "))
    }
}

/// What the SHORT benchmarks read that changed.
#[derive(Debug, Default)]
pub(super) struct ShortImpact {
    /// Per group: queries of SHORT-30 products (the test sides of short30 and short100).
    queries_short30: BTreeMap<QueryGroup, Touched>,
    queries_total: Touched,
    views_short30: Touched,
    views_all: Touched,
    /// SHORT-30 products only in the older, only in the newer release.
    short30_products: (Vec<String>, Vec<String>),
    all_products: (Vec<String>, Vec<String>),
}

pub(super) fn cell_name(elevation_cm: u16, rotation_deg: u16) -> String {
    let elevation = Elevation::HEIGHTS_CM
        .iter()
        .position(|&e| e == elevation_cm)
        .map_or_else(|| format!("{elevation_cm}cm"), |i| format!("e{}", i + 1));
    let rotation = if rotation_deg.is_multiple_of(30) {
        format!("r{:02}", rotation_deg / 30)
    } else {
        format!("{rotation_deg}deg")
    };
    format!("{elevation}_{rotation}")
}

pub(super) fn product_fields(a: &ReleasedProduct, b: &ReleasedProduct) -> Vec<&'static str> {
    differing!(a, b; name, first_release)
}

pub(super) fn view_fields(a: &ReleasedView, b: &ReleasedView) -> Vec<&'static str> {
    differing!(a, b; sha256, mask_sha256, product_id, elevation_cm, rotation_deg)
}

pub(super) fn query_fields(a: &ReleasedQuery, b: &ReleasedQuery) -> Vec<&'static str> {
    let mut fields = differing!(a, b; sha256, product_id, group, condition, volunteer);
    if a.device_make != b.device_make || a.device_model != b.device_model {
        fields.push("device");
    }
    if a.frames.len() != b.frames.len()
        || a.frames
            .iter()
            .zip(&b.frames)
            .any(|(fa, fb)| fa.index != fb.index || !video_frame_fields(fa, fb).is_empty())
    {
        fields.push("frames");
    }
    fields
}

pub(super) fn video_frame_fields(
    a: &ReleasedVideoFrame,
    b: &ReleasedVideoFrame,
) -> Vec<&'static str> {
    differing!(a, b; sha256, pts_s ~ PTS_TOLERANCE_S)
}

pub(super) fn video_frames_by_index(query: &ReleasedQuery) -> BTreeMap<usize, &ReleasedVideoFrame> {
    let mut map = BTreeMap::new();
    for frame in &query.frames {
        map.entry(frame.index).or_insert(frame);
    }
    map
}

pub(super) fn diff_short(a: &Manifest, b: &Manifest, diff: &mut ReleaseDiff) {
    for manifest in [a, b] {
        if manifest.short.is_none() {
            diff.notes
                .push(format!("{} holds no SHORT section", manifest.name));
        }
    }
    let notes = &mut diff.notes;
    let mut labels = Vec::new();
    let mut impact = ShortImpact::default();
    // Each step names its duplicate records in `notes`, so the steps keep this order.
    let (products, short30_a, short30_b) = diff_products(a, b, notes, &mut labels, &mut impact);
    let short30 = (&short30_a, &short30_b);
    let views = diff_views(a, b, short30, notes, &mut labels, &mut impact);
    let (queries, video_frames) = diff_queries(a, b, short30, notes, &mut labels, &mut impact);
    labels.sort();

    diff.records
        .insert("products".to_owned(), products.finish());
    diff.records.insert("views".to_owned(), views.finish());
    diff.records.insert("queries".to_owned(), queries.finish());
    diff.records
        .insert("video_frames".to_owned(), video_frames.finish());
    diff.ground_truth.label_changes = labels;
    diff.counts = count_rows(
        &short_counts(products_of(a), views_of(a), queries_of(a)),
        &short_counts(products_of(b), views_of(b), queries_of(b)),
    );
    diff.benchmarks = short_benchmarks(a, b, &impact);
}

fn products_of(m: &Manifest) -> &[ReleasedProduct] {
    m.short.as_ref().map_or(&[], |s| s.products.as_slice())
}

fn views_of(m: &Manifest) -> &[ReleasedView] {
    m.short.as_ref().map_or(&[], |s| s.views.as_slice())
}

fn queries_of(m: &Manifest) -> &[ReleasedQuery] {
    m.short.as_ref().map_or(&[], |s| s.queries.as_slice())
}

/// The products of both releases compared, with their relabellings; returns the tally and the
/// SHORT-30 products of each release.
fn diff_products(
    a: &Manifest,
    b: &Manifest,
    notes: &mut Vec<String>,
    labels: &mut Vec<LabelChange>,
    impact: &mut ShortImpact,
) -> (Tally, BTreeSet<String>, BTreeSet<String>) {
    let (products_a, products_b) = by_id_in_both(
        (a, b),
        products_of,
        |p| p.product_id.as_str(),
        "product",
        notes,
    );
    let short30 = |products: &BTreeMap<&str, &ReleasedProduct>| -> BTreeSet<String> {
        products
            .values()
            .filter(|p| p.first_release == FirstRelease::Short30)
            .map(|p| p.product_id.clone())
            .collect()
    };
    let (short30_a, short30_b) = (short30(&products_a), short30(&products_b));

    let mut products = Tally::new(LIST_CAP);
    for (id, pa, pb) in pair_up(&products_a, &products_b) {
        match (pa, pb) {
            (None, Some(_)) => products.added(|| id.to_owned()),
            (Some(_), None) => products.removed(|| id.to_owned()),
            (Some(pa), Some(pb)) => {
                products.compared(&product_fields(pa, pb), || id.to_owned());
                if pa.first_release != pb.first_release {
                    labels.push(LabelChange {
                        record_id: id.to_owned(),
                        field: "first_release".to_owned(),
                        from: pa.first_release.as_str().to_owned(),
                        to: pb.first_release.as_str().to_owned(),
                    });
                }
            }
            (None, None) => unreachable!("pair_up yields keys of either side"),
        }
    }
    impact.short30_products = (
        short30_a.difference(&short30_b).cloned().collect(),
        short30_b.difference(&short30_a).cloned().collect(),
    );
    let ids = |m: &BTreeMap<&str, &ReleasedProduct>| -> BTreeSet<String> {
        m.keys().map(|k| (*k).to_owned()).collect()
    };
    let (all_a, all_b) = (ids(&products_a), ids(&products_b));
    impact.all_products = (
        all_a.difference(&all_b).cloned().collect(),
        all_b.difference(&all_a).cloned().collect(),
    );
    (products, short30_a, short30_b)
}

/// The model views of both releases compared, with their relabellings and what they touch of
/// the benchmarks; `short30` holds the SHORT-30 products of each release.
fn diff_views(
    a: &Manifest,
    b: &Manifest,
    short30: (&BTreeSet<String>, &BTreeSet<String>),
    notes: &mut Vec<String>,
    labels: &mut Vec<LabelChange>,
    impact: &mut ShortImpact,
) -> Tally {
    let (short30_a, short30_b) = short30;
    let (views_a, views_b) =
        by_id_in_both((a, b), views_of, |v| v.record_id.as_str(), "view", notes);
    let mut views = Tally::new(LIST_CAP);
    for (id, va, vb) in pair_up(&views_a, &views_b) {
        let in_short30 = va.is_some_and(|v| short30_a.contains(&v.product_id))
            || vb.is_some_and(|v| short30_b.contains(&v.product_id));
        let touched = match (va, vb) {
            (None, Some(_)) => {
                views.added(|| id.to_owned());
                Touched::ADDED
            }
            (Some(_), None) => {
                views.removed(|| id.to_owned());
                Touched::REMOVED
            }
            (Some(va), Some(vb)) => {
                let fields = view_fields(va, vb);
                views.compared(&fields, || id.to_owned());
                if va.product_id != vb.product_id {
                    labels.push(LabelChange {
                        record_id: id.to_owned(),
                        field: "product_id".to_owned(),
                        from: va.product_id.clone(),
                        to: vb.product_id.clone(),
                    });
                }
                let (cell_a, cell_b) = (
                    cell_name(va.elevation_cm, va.rotation_deg),
                    cell_name(vb.elevation_cm, vb.rotation_deg),
                );
                if cell_a != cell_b {
                    labels.push(LabelChange {
                        record_id: id.to_owned(),
                        field: "cell".to_owned(),
                        from: cell_a,
                        to: cell_b,
                    });
                }
                Touched::compared(&fields)
            }
            (None, None) => unreachable!("pair_up yields keys of either side"),
        };
        add_touched(&mut impact.views_all, touched);
        if in_short30 {
            add_touched(&mut impact.views_short30, touched);
        }
    }
    views
}

/// The queries and their video frames of both releases compared, with their relabellings and
/// what they touch of the benchmarks; `short30` holds the SHORT-30 products of each release.
fn diff_queries(
    a: &Manifest,
    b: &Manifest,
    short30: (&BTreeSet<String>, &BTreeSet<String>),
    notes: &mut Vec<String>,
    labels: &mut Vec<LabelChange>,
    impact: &mut ShortImpact,
) -> (Tally, Tally) {
    let (short30_a, short30_b) = short30;
    let (queries_a, queries_b) =
        by_id_in_both((a, b), queries_of, |q| q.record_id.as_str(), "query", notes);
    let mut queries = Tally::new(LIST_CAP);
    let mut video_frames = Tally::new(LIST_CAP);
    for (id, qa, qb) in pair_up(&queries_a, &queries_b) {
        let touched = match (qa, qb) {
            (None, Some(qb)) => {
                queries.added(|| id.to_owned());
                for frame in &qb.frames {
                    video_frames.added(|| qb.frame_record_id(frame));
                }
                Touched::ADDED
            }
            (Some(qa), None) => {
                queries.removed(|| id.to_owned());
                for frame in &qa.frames {
                    video_frames.removed(|| qa.frame_record_id(frame));
                }
                Touched::REMOVED
            }
            (Some(qa), Some(qb)) => {
                let fields = query_fields(qa, qb);
                queries.compared(&fields, || id.to_owned());
                for (field, from, to) in [
                    ("product_id", qa.product_id.clone(), qb.product_id.clone()),
                    ("group", qa.group.to_string(), qb.group.to_string()),
                ] {
                    if from != to {
                        labels.push(LabelChange {
                            record_id: id.to_owned(),
                            field: field.to_owned(),
                            from,
                            to,
                        });
                    }
                }
                let (frames_a, frames_b) = (video_frames_by_index(qa), video_frames_by_index(qb));
                for (_, fa, fb) in pair_up(&frames_a, &frames_b) {
                    match (fa, fb) {
                        (None, Some(fb)) => video_frames.added(|| qb.frame_record_id(fb)),
                        (Some(fa), None) => video_frames.removed(|| qa.frame_record_id(fa)),
                        (Some(fa), Some(fb)) => video_frames
                            .compared(&video_frame_fields(fa, fb), || qb.frame_record_id(fb)),
                        (None, None) => unreachable!("pair_up yields keys of either side"),
                    }
                }
                Touched::compared(&fields)
            }
            (None, None) => unreachable!("pair_up yields keys of either side"),
        };
        if !touched.any() {
            continue;
        }
        add_touched(&mut impact.queries_total, touched);
        // A query is on the test side of its group when its product is a SHORT-30 product
        // in that release.
        let mut groups_short30 = BTreeSet::new();
        for (query, short30) in [(qa, &short30_a), (qb, &short30_b)] {
            if let Some(query) = query
                && short30.contains(&query.product_id)
            {
                groups_short30.insert(query.group);
            }
        }
        for group in groups_short30 {
            add_touched(impact.queries_short30.entry(group).or_default(), touched);
        }
    }
    (queries, video_frames)
}

pub(super) fn add_touched(total: &mut Touched, more: Touched) {
    total.added += more.added;
    total.removed += more.removed;
    total.changed += more.changed;
}

/// Releases in publication order, then products of no release.
pub(super) fn release_rank(release: Option<FirstRelease>) -> u8 {
    release.map_or(u8::MAX, |r| r as u8)
}

pub(super) fn short_counts(
    products: &[ReleasedProduct],
    views: &[ReleasedView],
    queries: &[ReleasedQuery],
) -> Counts {
    let mut counts = Counts::new();
    let release_of: BTreeMap<&str, FirstRelease> = products
        .iter()
        .map(|p| (p.product_id.as_str(), p.first_release))
        .collect();
    let mut add = |key: CountKey, n: u64| *counts.entry(key).or_default() += n;
    // Rows that every report shows, even at zero.
    for release in [FirstRelease::Short30, FirstRelease::Short100] {
        let rank = release_rank(Some(release));
        let release = release.as_str();
        add(
            CountKey::new(1, rank, release, 0, format!("{release} products")),
            0,
        );
        add(
            CountKey::new(1, rank, release, 1, format!("{release} views")),
            0,
        );
        add(
            CountKey::new(1, rank, release, 2, format!("{release} covered products")),
            0,
        );
    }
    for group in QueryGroup::ALL {
        let (rank, name) = (group.rank() as u8, group.name());
        add(
            CountKey::new(2, rank, name, 0, format!("group {group} images")),
            0,
        );
        if group.is_video() {
            add(
                CountKey::new(2, rank, name, 1, format!("group {group} videos")),
                0,
            );
        }
    }

    let mut cells: BTreeMap<&str, BTreeSet<(u16, u16)>> = BTreeMap::new();
    for product in products {
        cells.entry(&product.product_id).or_default();
    }
    for view in views {
        let grid = cells.entry(&view.product_id).or_default();
        if Elevation::HEIGHTS_CM.contains(&view.elevation_cm)
            && view.rotation_deg.is_multiple_of(30)
            && view.rotation_deg < 360
        {
            grid.insert((view.elevation_cm, view.rotation_deg));
        }
    }
    let release = |product: &str| release_of.get(product).copied();
    let release_name =
        |release: Option<FirstRelease>| release.map_or("uncatalogued", FirstRelease::as_str);
    for (product, grid) in &cells {
        let release = release(product);
        let (rank, name) = (release_rank(release), release_name(release));
        let covered = u64::from(grid.len() == GRID_CELLS);
        add(CountKey::new(0, 0, "", 0, "products".to_owned()), 1);
        add(
            CountKey::new(0, 0, "", 2, "covered products (36 views)".to_owned()),
            covered,
        );
        add(
            CountKey::new(1, rank, name, 0, format!("{name} products")),
            1,
        );
        add(
            CountKey::new(1, rank, name, 2, format!("{name} covered products")),
            covered,
        );
    }
    for view in views {
        let release = release(&view.product_id);
        let (rank, name) = (release_rank(release), release_name(release));
        add(CountKey::new(0, 0, "", 1, "views".to_owned()), 1);
        add(CountKey::new(1, rank, name, 1, format!("{name} views")), 1);
    }
    for query in queries {
        let group = query.group.name();
        let rank = query.group.rank() as u8;
        let images = if query.is_video() {
            query.frames.len() as u64
        } else {
            1
        };
        add(CountKey::new(0, 0, "", 3, "query files".to_owned()), 1);
        add(
            CountKey::new(0, 0, "", 4, "query images".to_owned()),
            images,
        );
        add(
            CountKey::new(2, rank, group, 0, format!("group {group} images")),
            images,
        );
        if query.is_video() {
            add(
                CountKey::new(2, rank, group, 1, format!("group {group} videos")),
                1,
            );
        }
    }
    counts
}

/// Which SHORT benchmarks can still be compared. A group benchmark's test side is the group's
/// queries of the SHORT-30 products (for short30 and short100 alike, as the export lays the
/// folds out) and its train side the model views of its product set; the volunteer split reads
/// every query.
pub(super) fn short_benchmarks(
    a: &Manifest,
    b: &Manifest,
    impact: &ShortImpact,
) -> BenchmarkChanges {
    let mut changes = BenchmarkChanges::default();
    let product_reason = |what: &str, (removed, added): &(Vec<String>, Vec<String>)| {
        let mut parts = Vec::new();
        if !added.is_empty() {
            parts.push(format!("{} added", added.join(" ")));
        }
        if !removed.is_empty() {
            parts.push(format!("{} removed", removed.join(" ")));
        }
        (!parts.is_empty()).then(|| format!("{what}: {}", parts.join(", ")))
    };
    for benchmark in BenchmarkId::of(Dataset::Short) {
        let mut reasons = Vec::new();
        let target = match benchmark {
            BenchmarkId::ShortGroup { products, group } => Some((products, vec![group])),
            BenchmarkId::ShortSubset { group, .. } => Some((FirstRelease::Short30, vec![group])),
            BenchmarkId::ShortVfVote => Some((
                FirstRelease::Short30,
                vec![QueryGroup::VfSg, QueryGroup::VfBf],
            )),
            BenchmarkId::ShortByVolunteer
            | BenchmarkId::RsmLoo
            | BenchmarkId::RsmCrossDevice
            | BenchmarkId::RsmCrossDeviceFolds
            | BenchmarkId::RsmDbSize
            | BenchmarkId::RsmPathId => None,
        };
        let folds = match target {
            Some((products, groups)) => {
                let (views, view_label, product_set, product_label) = match products {
                    FirstRelease::Short30 => (
                        impact.views_short30,
                        "views of SHORT-30 products",
                        &impact.short30_products,
                        "SHORT-30 products",
                    ),
                    FirstRelease::Short100 => {
                        (impact.views_all, "views", &impact.all_products, "products")
                    }
                };
                for group in groups {
                    if let Some(touched) = impact.queries_short30.get(&group).filter(|t| t.any()) {
                        reasons.push(touched.describe(&format!("{group} queries")));
                    }
                }
                if views.any() {
                    reasons.push(views.describe(view_label));
                }
                reasons.extend(product_reason(product_label, product_set));
                fold_names(a, b, benchmark)
            }
            None => {
                if impact.queries_total.any() {
                    reasons.push(impact.queries_total.describe("queries"));
                }
                // The volunteer split is drawn with a seed the releases do not fix: a change
                // to any query may move every fold, so none is named.
                Vec::new()
            }
        };
        if reasons.is_empty() {
            changes.comparable.push(benchmark.to_string());
        } else {
            changes.not_comparable.push(AffectedBenchmark {
                benchmark: benchmark.to_string(),
                folds,
                fold_groups: Vec::new(),
                reasons,
            });
        }
    }
    changes
}

/// The names of the benchmark's folds in either release, as the export lays them out.
fn fold_names(a: &Manifest, b: &Manifest, benchmark: BenchmarkId) -> Vec<String> {
    let names: BTreeSet<String> = [a, b]
        .into_iter()
        .flat_map(|m| benchmarks::fold_layout(m, benchmark, 0).unwrap_or_default())
        .map(|fold| fold.name)
        .collect();
    names.into_iter().collect()
}
