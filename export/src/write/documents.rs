//! Writing the documents of an export (`benchmark.json`, `privacy.json`, `baselines.json`,
//! `metadata.json`, `README.md`) and `SHA256SUMS` over everything else.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use curator_schema::{BenchmarkId, FirstRelease, Sha256};
use serde::Serialize;

use super::make::Made;
use super::{ComputedBaselines, ExportError, ExportOptions, io_error};
use crate::benchmarks::Benchmark;
use crate::description::{Column, Dataset, ExportDescription, ExportFile, SplitTable};
use crate::manifest::{Manifest, RemovedField};

/// Writes `name` into `root` with `bytes` and describes the file it makes.
pub(super) fn write_document(
    root: &Path,
    name: &str,
    bytes: &[u8],
) -> Result<ExportFile, ExportError> {
    let path = root.join(name);
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent).map_err(|e| io_error(parent, e))?;
    }
    fs::write(&path, bytes).map_err(|e| io_error(&path, e))?;
    Ok(ExportFile {
        path: name.into(),
        sha256: Sha256::of_bytes(bytes),
        bytes: bytes.len() as u64,
        media_type: match name.rsplit('.').next() {
            Some("csv") => "text/csv",
            Some("json") => "application/json",
            Some("md") => "text/markdown",
            _ => "text/plain",
        }
        .into(),
    })
}

#[derive(Serialize)]
struct BenchmarkFile<'a> {
    format: &'static str,
    benchmark: BenchmarkId,
    dataset: Dataset,
    release: &'a str,
    manifest_sha256: Sha256,
    protocol: &'a str,
    /// The size of the pictures: as asked (`1024x576`, `native`, `original`), and the sizes
    /// they are at.
    rendition: &'a str,
    rendition_sizes: &'a [curator_schema::Rendition],
    /// SHORT: the query stills, `as-captured` (each in its own format, HEIC included) or
    /// `jpeg` (every still that is not a JPEG as `<still>.jpg`; `--stills`).
    #[serde(skip_serializing_if = "Option::is_none")]
    stills: Option<curator_schema::StillRendition>,
    seed: Option<u64>,
    /// The TS3 benchmarks: the elevation of their views, cm (47 unless asked otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    ts3_elevation_cm: Option<u16>,
    folds: Vec<BenchmarkFold>,
    /// RSM: the length L of each corridor that the AUC divides by.
    corridors: BTreeMap<String, CorridorLength>,
    /// SHORT: the product catalogue of the release.
    products: Vec<(String, FirstRelease)>,
}

/// One fold as `benchmark.json` lists it: its tables and their row counts.
#[derive(Serialize)]
pub(super) struct BenchmarkFold {
    pub(super) name: String,
    /// The size of the fold's pictures (the export's rendition).
    pub(super) rendition: String,
    pub(super) splits: BTreeMap<&'static str, String>,
    pub(super) rows: BTreeMap<&'static str, usize>,
}

#[derive(Serialize)]
struct CorridorLength {
    length_m: f64,
    /// `surveyed` (the corridors catalogue) or `largest-position` (no surveyed length: the
    /// largest ground-truth position among the corridor's frames in the release).
    source: &'static str,
}

#[derive(Serialize)]
struct PrivacyFile<'a> {
    release: &'a str,
    rule: &'static str,
    files: Vec<PrivacyFileEntry<'a>>,
}

#[derive(Serialize)]
struct PrivacyFileEntry<'a> {
    file: &'a str,
    record_id: &'a str,
    original_sha256: Sha256,
    removed: &'a [RemovedField],
}

fn corridor_lengths(manifest: &Manifest) -> BTreeMap<String, CorridorLength> {
    let mut out = BTreeMap::new();
    let Some(rsm) = &manifest.rsm else {
        return out;
    };
    for journey in &rsm.journeys {
        let surveyed = rsm
            .corridors
            .iter()
            .find(|c| c.corridor == journey.corridor);
        let entry = out
            .entry(journey.corridor.clone())
            .or_insert(CorridorLength {
                length_m: surveyed.map_or(0.0, |c| c.length_m),
                source: if surveyed.is_some() {
                    "surveyed"
                } else {
                    "largest-position"
                },
            });
        if entry.source == "largest-position" {
            for frame in &journey.frames {
                if let Some(p) = frame.position_m {
                    entry.length_m = entry.length_m.max(p);
                }
            }
        }
    }
    out
}

fn describe(
    manifest: &Manifest,
    manifest_sha256: Sha256,
    benchmark: &Benchmark,
    columns: &[Column],
    tables: &[SplitTable],
    made: &[Made],
) -> ExportDescription {
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut consent_forms: Vec<String> = manifest
        .contributions
        .iter()
        .filter_map(|c| c.consent.clone())
        .collect();
    consent_forms.sort();
    consent_forms.dedup();
    if let Some(rsm) = &manifest.rsm {
        counts.insert("journeys".into(), rsm.journeys.len() as u64);
        for j in &rsm.journeys {
            *counts
                .entry(format!("frames in {}", j.corridor))
                .or_default() += j.frames.len() as u64;
            *counts
                .entry(format!("journeys on {}", j.device))
                .or_default() += 1;
        }
        let volunteers: std::collections::BTreeSet<&str> =
            rsm.journeys.iter().map(|j| j.volunteer.as_str()).collect();
        counts.insert("volunteers".into(), volunteers.len() as u64);
    }
    if let Some(short) = &manifest.short {
        counts.insert("products".into(), short.products.len() as u64);
        counts.insert("model views".into(), short.views.len() as u64);
        for q in &short.queries {
            let n = if q.is_video() {
                q.frames.len() as u64
            } else {
                1
            };
            *counts.entry(format!("queries {}", q.group)).or_default() += n;
        }
        let volunteers: std::collections::BTreeSet<&str> =
            short.queries.iter().map(|q| q.volunteer.as_str()).collect();
        counts.insert("volunteers".into(), volunteers.len() as u64);
    }
    ExportDescription {
        dataset: manifest.dataset,
        release: manifest.name.clone(),
        version: manifest.version.clone(),
        parent: manifest.parent.as_ref().map(|p| p.name.clone()),
        release_date: manifest.created.clone(),
        manifest_sha256,
        tool_version: manifest.tool_version.clone(),
        notes: manifest.notes.clone(),
        license: manifest.license.clone(),
        citation: manifest.citation.clone(),
        benchmark: benchmark.id,
        protocol: benchmark.protocol.clone(),
        columns: columns.to_vec(),
        tables: tables.to_vec(),
        files: made.iter().map(|m| m.file.clone()).collect(),
        counts,
        consent_forms,
        rendition: crate::description::ExportRendition::default_for(manifest.dataset),
    }
}

/// Pretty JSON with a trailing newline.
fn pretty(value: &impl Serialize) -> String {
    let mut text = serde_json::to_string_pretty(value).expect("documents serialise");
    text.push('\n');
    text
}

/// What is already in the folder when the documents are written, for them to describe.
pub(super) struct Built<'a> {
    pub(super) columns: &'a [Column],
    pub(super) tables: &'a [SplitTable],
    pub(super) fold_entries: BTreeMap<String, BenchmarkFold>,
    pub(super) made: &'a [Made],
}

/// Writes the documents into `root`, then `SHA256SUMS` over every file of the export.
pub(super) fn write_documents(
    root: &Path,
    manifest: &Manifest,
    manifest_sha256: Sha256,
    benchmark: &Benchmark,
    options: &ExportOptions,
    computed: &ComputedBaselines<'_>,
    built: Built<'_>,
) -> Result<(), ExportError> {
    let Built {
        columns,
        tables,
        fold_entries,
        made,
    } = built;
    let mut documents = Vec::new();
    let rendition = options.pictures.rendition(manifest.dataset);
    let benchmark_file = BenchmarkFile {
        format: "curator-export/1",
        benchmark: benchmark.id,
        dataset: manifest.dataset,
        release: &manifest.name,
        manifest_sha256,
        protocol: &benchmark.protocol,
        rendition: &rendition.asked,
        rendition_sizes: &rendition.sizes,
        stills: (manifest.dataset == Dataset::Short).then_some(options.pictures.stills),
        seed: benchmark.id.is_seeded().then_some(options.seed),
        ts3_elevation_cm: matches!(
            benchmark.id,
            BenchmarkId::ShortSubset {
                subset: curator_schema::TrainingSubset::Ts3,
                ..
            }
        )
        .then_some(options.ts3_elevation_cm),
        folds: fold_entries.into_values().collect(),
        corridors: corridor_lengths(manifest),
        products: manifest
            .short
            .as_ref()
            .map(|s| {
                s.products
                    .iter()
                    .map(|p| (p.product_id.clone(), p.first_release))
                    .collect()
            })
            .unwrap_or_default(),
    };
    documents.push(write_document(
        root,
        "benchmark.json",
        pretty(&benchmark_file).as_bytes(),
    )?);
    let privacy_file = PrivacyFile {
        release: &manifest.name,
        rule: "released files carry no GPS position, no device serial number and no owner name \
               from EXIF or container metadata (SPEC §8); originals stay in the store",
        files: made
            .iter()
            .filter(|m| !m.removed.is_empty())
            .map(|m| PrivacyFileEntry {
                file: &m.path,
                record_id: &m.record,
                original_sha256: m.source,
                removed: &m.removed,
            })
            .collect(),
    };
    documents.push(write_document(
        root,
        "privacy.json",
        pretty(&privacy_file).as_bytes(),
    )?);
    // Scores computed by curator itself, on this very folder (its tables and files are
    // complete by now), beside the published ones.
    let computed = computed(root).map_err(|source| ExportError::Baselines {
        path: root.to_path_buf(),
        source,
    })?;
    documents.push(write_document(
        root,
        "baselines.json",
        crate::published::baselines_json(benchmark.id, &rendition, &computed).as_bytes(),
    )?);

    let mut description = describe(manifest, manifest_sha256, benchmark, columns, tables, made);
    description.rendition = rendition;
    documents.push(write_document(
        root,
        "metadata.json",
        crate::croissant::metadata_json(&description).as_bytes(),
    )?);
    documents.push(write_document(
        root,
        "README.md",
        crate::card::dataset_card(&description).as_bytes(),
    )?);

    // SHA256SUMS over everything else, in path order, as `sha256sum -c` reads it.
    let mut sums: Vec<(&str, Sha256)> = made
        .iter()
        .map(|m| (m.path.as_str(), m.file.sha256))
        .chain(tables.iter().map(|t| (t.file.path.as_str(), t.file.sha256)))
        .chain(documents.iter().map(|d| (d.path.as_str(), d.sha256)))
        .collect();
    sums.sort();
    let mut text = String::new();
    for (path, sha) in &sums {
        text.push_str(&crate::sums::sums_line(sha, path));
    }
    write_document(root, "SHA256SUMS", text.as_bytes())?;
    Ok(())
}
