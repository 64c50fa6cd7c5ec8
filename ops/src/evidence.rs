//! What a reviewer needs to decide on a SHORT contribution: every stored file with a preview
//! and its findings, the files its submissions turned away (rejected, duplicates) with the
//! reasons, and the contribution's findings, errors first, each with what accepting it means.

use std::collections::{HashMap, HashSet};

use curator_schema::{
    AssetRecord, AssetRole, Contribution, ContributionKind, StoreError, SubmittedFile,
};
use curator_validate::short::{Finding, Severity, codes};

use crate::curation::Curation;
use crate::review::cell_files;
use crate::thumbnails::Preview;

/// Files the evidence shows a tile for; the rest are counted.
pub const MAX_TILES: usize = 600;

/// One stored file as the review shows it.
#[derive(Debug, Clone)]
pub struct Tile {
    pub record: AssetRecord,
    /// The mask laid over a model view, when its cell has one.
    pub mask: Option<AssetRecord>,
    /// What to preview: the picture (a view with its mask), a video's middle frame; `None` for
    /// a file that has no picture to show.
    pub preview: Option<Preview>,
    /// For a video: how many frames were extracted.
    pub frames: usize,
    pub findings: Vec<Finding>,
}

/// A file a submission of the contribution turned away, and when.
#[derive(Debug, Clone)]
pub struct TurnedAway {
    pub file: SubmittedFile,
    pub submitted_unix_ns: i64,
}

/// The evidence of one contribution.
#[derive(Debug, Clone, Default)]
pub struct Evidence {
    /// Every finding about the contribution's files or about it as a whole, errors first.
    pub findings: Vec<Finding>,
    /// One sentence per error code: what accepting the contribution with it means.
    pub consequences: Vec<(String, String)>,
    pub tiles: Vec<Tile>,
    /// How many stored files there are (tiles are shown for the first [`MAX_TILES`]).
    pub stored: usize,
    pub turned_away: Vec<TurnedAway>,
}

impl Evidence {
    /// The error findings.
    pub fn errors(&self) -> impl Iterator<Item = &Finding> {
        self.findings
            .iter()
            .filter(|f| f.severity == Severity::Error)
    }
}

/// The evidence of SHORT contribution `c` (empty for a journey, whose page has its own).
pub async fn evidence(curation: &Curation, c: &Contribution) -> Result<Evidence, StoreError> {
    if c.kind == ContributionKind::Journey {
        return Ok(Evidence::default());
    }
    let reader = curation.reader();
    let records = reader.assets_of_contribution(c.contribution_id).await?;
    let snapshot = curation.short_snapshot().await?;
    let paths: HashSet<&str> = records.iter().map(|r| r.path.as_str()).collect();
    let products: HashSet<String> = records.iter().map(|r| r.product_id.to_string()).collect();
    let mut by_path: HashMap<&str, Vec<Finding>> = HashMap::new();
    let mut findings = Vec::new();
    for f in &snapshot.report.findings {
        let ours = match (&f.path, c.kind) {
            (Some(path), _) => paths.contains(path.as_str()),
            // A model-view contribution is one product's grid: its cells' findings are its own.
            (None, ContributionKind::ModelViews) => {
                f.product_id.as_ref().is_some_and(|p| products.contains(p))
                    && (f.code.starts_with("view-") || f.code.starts_with("mask-"))
            }
            // The volunteer's queries as a whole (too few stills in a session).
            (None, _) => f.volunteer.is_some() && f.volunteer == c.volunteer,
        };
        if !ours {
            continue;
        }
        if let Some(path) = &f.path {
            by_path.entry(path.as_str()).or_default().push(f.clone());
        }
        findings.push(f.clone());
    }
    findings.sort_by_key(|f| (f.severity != Severity::Error, f.code));
    let mut consequences: Vec<(String, String)> = Vec::new();
    for f in findings.iter().filter(|f| f.severity == Severity::Error) {
        if !consequences.iter().any(|(code, _)| code == f.code) {
            consequences.push((f.code.to_owned(), consequence(f.code)));
        }
    }

    let (tiles, stored) = tiles_of(curation, &records, by_path).await?;

    let mut turned_away = Vec::new();
    for submission in reader.submissions_of(c.contribution_id).await? {
        for file in submission.files {
            if file.verdict != "accepted" {
                turned_away.push(TurnedAway {
                    file,
                    submitted_unix_ns: submission.created_unix_ns,
                });
            }
        }
    }
    Ok(Evidence {
        findings,
        consequences,
        tiles,
        stored,
        turned_away,
    })
}

/// A tile per stored file of `records` (masks go on their views' tiles), with each file's
/// findings taken from `by_path`; and how many files there are.
async fn tiles_of(
    curation: &Curation,
    records: &[AssetRecord],
    mut by_path: HashMap<&str, Vec<Finding>>,
) -> Result<(Vec<Tile>, usize), StoreError> {
    let reader = curation.reader();
    let mut frames: HashMap<i64, Vec<(usize, f64, curator_schema::Sha256)>> = HashMap::new();
    for video in records
        .iter()
        .filter(|r| r.role == AssetRole::QueryVideo)
        .take(MAX_TILES)
    {
        frames.insert(
            video.asset_id,
            reader.video_frames_of(video.asset_id).await?,
        );
    }
    let cells = cell_files(records);
    let mask_of: HashMap<i64, &AssetRecord> = cells
        .values()
        .filter_map(|cell| Some((cell.views.first()?.asset_id, *cell.masks.first()?)))
        .collect();
    let stored = records
        .iter()
        .filter(|r| r.role != AssetRole::ModelMask)
        .count();
    let mut tiles = Vec::new();
    for record in records
        .iter()
        .filter(|r| r.role != AssetRole::ModelMask)
        .take(MAX_TILES)
    {
        let mut own = by_path.remove(record.path.as_str()).unwrap_or_default();
        let mask = mask_of.get(&record.asset_id).map(|m| (*m).clone());
        if let Some(mask) = &mask {
            own.extend(by_path.remove(mask.path.as_str()).unwrap_or_default());
        }
        let video_frames = frames.get(&record.asset_id);
        let preview = match record.role {
            AssetRole::QueryVideo => video_frames
                .and_then(|f| f.get(f.len() / 2))
                .map(|(_, _, sha)| Preview::Picture(*sha)),
            AssetRole::ModelView => Some(match &mask {
                Some(mask) => Preview::Masked {
                    view: record.sha256,
                    mask: mask.sha256,
                },
                None => Preview::Picture(record.sha256),
            }),
            AssetRole::QueryStill | AssetRole::ModelMask => Some(Preview::Picture(record.sha256)),
        };
        tiles.push(Tile {
            record: record.clone(),
            mask,
            preview,
            frames: video_frames.map_or(0, Vec::len),
            findings: own,
        });
    }

    Ok((tiles, stored))
}

/// One product as its page shows it: its grid, its findings, and its queries by group with
/// a tile each.
#[derive(Debug, Clone)]
pub struct ProductView {
    pub product: curator_schema::Product,
    pub coverage: Option<curator_validate::short::ProductCoverage>,
    /// Every finding about the product or one of its files, errors first.
    pub findings: Vec<Finding>,
    /// Query images per group (a video counts its extracted frames), with the published
    /// smallest number per SHORT-30 product.
    pub groups: Vec<(curator_schema::QueryGroup, u64, u64)>,
    pub tiles: Vec<Tile>,
    pub queries: usize,
}

/// Product `id` as its page shows it; `None` when the catalogue has no such product.
pub async fn product(curation: &Curation, id: &str) -> Result<Option<ProductView>, StoreError> {
    let Ok(product_id) = id.parse::<curator_schema::ProductId>() else {
        return Ok(None);
    };
    let reader = curation.reader();
    let Some(product) = reader.products().await?.remove(&product_id) else {
        return Ok(None);
    };
    let snapshot = curation.short_snapshot().await?;
    let name = product_id.to_string();
    let coverage = snapshot
        .report
        .coverage
        .iter()
        .find(|c| c.product_id == name)
        .cloned();
    let mut findings: Vec<Finding> = snapshot
        .report
        .findings
        .iter()
        .filter(|f| f.product_id.as_deref() == Some(name.as_str()))
        .cloned()
        .collect();
    findings.sort_by_key(|f| (f.severity != Severity::Error, f.code));
    let (counts, _) = reader.query_image_counts().await?;
    let groups = curator_validate::short_stats::PUBLISHED_PER_PRODUCT_MIN
        .iter()
        .map(|&(group, published)| {
            let images = counts
                .iter()
                .filter(|(p, g, _)| *p == name && *g == group)
                .map(|(_, _, n)| n)
                .sum();
            (group, images, published)
        })
        .collect();
    let records = reader.queries_of_product(product_id).await?;
    let mut by_path: HashMap<&str, Vec<Finding>> = HashMap::new();
    for f in &findings {
        if let Some(path) = &f.path {
            by_path.entry(path.as_str()).or_default().push(f.clone());
        }
    }
    let (tiles, queries) = tiles_of(curation, &records, by_path).await?;
    Ok(Some(ProductView {
        product,
        coverage,
        findings,
        groups,
        tiles,
        queries,
    }))
}

/// What accepting a contribution with an error finding of `code` means.
pub fn consequence(code: &str) -> String {
    let specific = match code {
        "query-product-not-short30" => {
            "this product is not in SHORT-30: these stills will not enter any short30 benchmark"
        }
        "query-product-unknown" | "view-product-unknown" => {
            "the product is not in the catalogue: its files can enter no benchmark"
        }
        "view-missing" => {
            "the product lacks a view of its grid: it cannot supply TS1, nor a subset that \
             needs the cell"
        }
        "duplicate-exact" | "duplicate-perceptual" => {
            "the same picture would stand on two sides of a benchmark, leaking training data \
             into its test"
        }
        "view-wrong-size" | "view-unreadable" | "query-unreadable" => {
            "the file cannot be used as the benchmarks expect"
        }
        _ => "",
    };
    let general = "a release refuses it until it is fixed, or its code is allowed by name";
    match (specific, codes::explain(code)) {
        ("", Some((_, explanation))) => format!("{explanation} Accepting it: {general}."),
        ("", None) => format!("Accepting it: {general}."),
        (specific, _) => format!("Accepting it: {specific}; {general}."),
    }
}

/// One file a volunteer sent, with what became of it.
#[derive(Debug, Clone)]
pub struct SentFile {
    pub file: SubmittedFile,
    /// The verdict in plain words: "stored", "a duplicate: …", "rejected: …".
    pub verdict: String,
    /// The stored file's tile (its preview and findings), when it was stored.
    pub tile: Option<Tile>,
}

/// One submission of a volunteer, as their history shows it.
#[derive(Debug, Clone)]
pub struct Sent {
    pub submission_id: i64,
    pub kind: ContributionKind,
    pub submitted_unix_ns: i64,
    /// The contributions its stored files joined, with their state now.
    pub contributions: Vec<Contribution>,
    pub files: Vec<SentFile>,
    /// The findings about the contributions as a whole (no one file), errors first.
    pub findings: Vec<Finding>,
}

/// A verdict kept for a submitted file, in plain words.
pub fn verdict_words(file: &SubmittedFile) -> String {
    let reason = file.reason.as_deref().unwrap_or("");
    let with = |words: &str| {
        if reason.is_empty() {
            words.to_owned()
        } else {
            format!("{words}: {reason}")
        }
    };
    match file.verdict.as_str() {
        "accepted" => "stored".to_owned(),
        "duplicate" => with("a duplicate, not stored again"),
        "rejected" => with("rejected"),
        "ignored" => with("ignored"),
        other => with(other),
    }
}

/// Everything `volunteer` sent, newest first: each submission with the state of the
/// contributions it joined, and each file with its verdict and, when stored, its tile (the
/// same tiles and findings as the review's evidence). Nothing of anyone else's.
pub async fn history(curation: &Curation, volunteer: &str) -> Result<Vec<Sent>, StoreError> {
    let reader = curation.reader();
    let submissions = reader.submissions_by(volunteer).await?;
    let own: HashMap<i64, Contribution> = crate::review::own_contributions(curation, volunteer)
        .await?
        .into_iter()
        .map(|c| (c.contribution_id, c))
        .collect();
    let mut evidence_of: HashMap<i64, Evidence> = HashMap::new();
    let mut out = Vec::with_capacity(submissions.len());
    for submission in submissions.into_iter().rev() {
        let contributions: Vec<Contribution> = submission
            .contributions
            .iter()
            .filter_map(|id| own.get(id).cloned())
            .collect();
        for c in &contributions {
            if let std::collections::hash_map::Entry::Vacant(slot) =
                evidence_of.entry(c.contribution_id)
            {
                slot.insert(evidence(curation, c).await?);
            }
        }
        let tiles: HashMap<(&str, curator_schema::Sha256), &Tile> = contributions
            .iter()
            .filter_map(|c| evidence_of.get(&c.contribution_id))
            .flat_map(|e| e.tiles.iter())
            .map(|t| ((t.record.path.as_str(), t.record.sha256), t))
            .collect();
        let files = submission
            .files
            .iter()
            .map(|file| SentFile {
                verdict: verdict_words(file),
                tile: (file.verdict == "accepted")
                    .then(|| {
                        tiles
                            .get(&(file.path.as_str(), file.sha256))
                            .map(|t| (*t).clone())
                    })
                    .flatten(),
                file: file.clone(),
            })
            .collect();
        let mut findings: Vec<Finding> = contributions
            .iter()
            .filter_map(|c| evidence_of.get(&c.contribution_id))
            .flat_map(|e| e.findings.iter())
            .filter(|f| f.path.is_none())
            .cloned()
            .collect();
        findings.sort_by_key(|f| (f.severity != Severity::Error, f.code));
        findings.dedup_by(|a, b| a.code == b.code && a.message == b.message);
        out.push(Sent {
            submission_id: submission.submission_id,
            kind: submission.kind,
            submitted_unix_ns: submission.created_unix_ns,
            contributions,
            files,
            findings,
        });
    }
    Ok(out)
}
