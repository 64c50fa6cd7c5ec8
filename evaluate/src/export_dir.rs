//! Reads an export folder as `curator export` writes it: `benchmark.json` says which benchmark
//! and release it is, and lists each fold's split tables; the tables hold the ground truth.

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use curator_schema::Dataset;

use serde::Deserialize;

use crate::EvaluateError;

/// One row of a split table, with the columns scoring and the baselines use.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub record_id: String,
    /// The row's picture, relative to the export folder.
    pub file: String,
    /// RSM.
    pub corridor: Option<String>,
    pub position_m: Option<f64>,
    /// SHORT.
    pub product_id: Option<String>,
    pub group: Option<String>,
    /// SHORT: `model_view`, `query_still` or `video_frame`.
    pub kind: Option<String>,
    pub mask_file: Option<String>,
    /// For a video frame: the video's record id.
    pub video: Option<String>,
    /// The frame's index in its journey (RSM) or video (SHORT).
    pub frame_index: Option<u64>,
    /// The camera (RSM: the journey's device; SHORT: a query's phone, make and model), as the
    /// export's `device` column gives it.
    pub device: Option<String>,
}

/// One fold: the rows scored (queries or test) and the rows a method may match against
/// (database or train). A record is in many folds (a leave-one-out benchmark puts each frame
/// in every fold but one), so folds share one [`Row`] per record rather than a copy each.
#[derive(Debug, Clone, PartialEq)]
pub struct Fold {
    pub name: String,
    /// `query` (RSM) or `test` (SHORT).
    pub query_role: String,
    pub queries: Vec<Arc<Row>>,
    /// `database` (RSM) or `train` (SHORT).
    pub reference_role: String,
    pub references: Vec<Arc<Row>>,
}

/// An export folder, read.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSet {
    pub dir: PathBuf,
    pub benchmark: String,
    /// `rsm` or `short`.
    pub dataset: Dataset,
    pub release: String,
    pub manifest_sha256: String,
    pub folds: Vec<Fold>,
    /// RSM: the length L of each corridor that the AUC divides by.
    pub corridor_lengths: BTreeMap<String, f64>,
    /// SHORT: the release's product catalogue.
    pub products: Vec<String>,
}

#[derive(Deserialize)]
struct BenchmarkFile {
    format: String,
    benchmark: String,
    dataset: Dataset,
    release: String,
    manifest_sha256: String,
    folds: Vec<BenchmarkFold>,
    #[serde(default)]
    corridors: BTreeMap<String, CorridorLength>,
    #[serde(default)]
    products: Vec<(String, String)>,
}

#[derive(Deserialize)]
struct BenchmarkFold {
    name: String,
    splits: BTreeMap<String, String>,
}

#[derive(Deserialize)]
struct CorridorLength {
    length_m: f64,
}

/// The format of `benchmark.json` this curator reads.
pub const EXPORT_FORMAT: &str = "curator-export/1";

/// The rows read so far, by record id: a row equal to one already read is shared.
type Rows = HashMap<String, Arc<Row>>;

fn read_table(dir: &Path, relative: &str, seen: &mut Rows) -> Result<Vec<Arc<Row>>, EvaluateError> {
    let path = dir.join(relative);
    let bad = |line: u64, message: String| EvaluateError::File {
        path: path.clone(),
        line: Some(line),
        message,
    };
    let mut reader = csv::Reader::from_path(&path).map_err(|e| EvaluateError::File {
        path: path.clone(),
        line: None,
        message: e.to_string(),
    })?;
    let headers = reader.headers().map_err(|e| bad(1, e.to_string()))?.clone();
    let column = |name: &str| headers.iter().position(|h| h == name);
    let (Some(record_id), Some(file)) = (column("record_id"), column("file")) else {
        return Err(bad(
            1,
            "expected the columns record_id and file in the header".into(),
        ));
    };
    let optional = [
        "corridor",
        "position_m",
        "product_id",
        "group",
        "kind",
        "mask_file",
        "video",
        "device",
        "frame_index",
    ]
    .map(column);
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            bad(line, e.to_string())
        })?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |index: Option<usize>| {
            index
                .and_then(|i| record.get(i))
                .filter(|v| !v.is_empty())
                .map(str::to_string)
        };
        let position_m =
            match field(optional[1]) {
                None => None,
                Some(text) => Some(text.parse::<f64>().map_err(|_| {
                    bad(line, format!("position_m: expected metres, found {text:?}"))
                })?),
            };
        let row = Row {
            record_id: field(Some(record_id))
                .ok_or_else(|| bad(line, "record_id is empty".into()))?,
            file: field(Some(file)).unwrap_or_default(),
            corridor: field(optional[0]),
            position_m,
            product_id: field(optional[2]),
            group: field(optional[3]),
            kind: field(optional[4]),
            mask_file: field(optional[5]),
            video: field(optional[6]),
            device: field(optional[7]),
            frame_index: match field(optional[8]) {
                None => None,
                Some(text) => Some(text.parse::<u64>().map_err(|_| {
                    bad(
                        line,
                        format!("frame_index: expected a whole number, found {text:?}"),
                    )
                })?),
            },
        };
        let shared = match seen.get(&row.record_id) {
            Some(earlier) if **earlier == row => Arc::clone(earlier),
            _ => {
                let row = Arc::new(row);
                seen.insert(row.record_id.clone(), Arc::clone(&row));
                row
            }
        };
        rows.push(shared);
    }
    Ok(rows)
}

/// Reads `dir/benchmark.json` and every split table it names.
pub fn load_export(dir: &Path) -> Result<ExportSet, EvaluateError> {
    let path = dir.join("benchmark.json");
    let text = fs::read_to_string(&path).map_err(|e| EvaluateError::File {
        path: path.clone(),
        line: None,
        message: if e.kind() == std::io::ErrorKind::NotFound {
            "no benchmark.json: not an export folder written by `curator export`".into()
        } else {
            e.to_string()
        },
    })?;
    let file: BenchmarkFile = serde_json::from_str(&text).map_err(|e| EvaluateError::File {
        path: path.clone(),
        line: Some(e.line() as u64),
        message: e.to_string(),
    })?;
    if file.format != EXPORT_FORMAT {
        return Err(EvaluateError::File {
            path,
            line: None,
            message: format!(
                "expected format {EXPORT_FORMAT}, found {:?}: use a newer curator",
                file.format
            ),
        });
    }
    let (query_role, reference_role) = match file.dataset {
        Dataset::Rsm => ("query", "database"),
        Dataset::Short => ("test", "train"),
    };
    let mut folds = Vec::with_capacity(file.folds.len());
    let mut seen = Rows::new();
    for fold in &file.folds {
        let mut table = |role: &str| -> Result<Vec<Arc<Row>>, EvaluateError> {
            match fold.splits.get(role) {
                Some(relative) => read_table(dir, relative, &mut seen),
                None => Ok(Vec::new()),
            }
        };
        folds.push(Fold {
            name: fold.name.clone(),
            query_role: query_role.into(),
            queries: table(query_role)?,
            reference_role: reference_role.into(),
            references: table(reference_role)?,
        });
    }
    Ok(ExportSet {
        dir: dir.to_path_buf(),
        benchmark: file.benchmark,
        dataset: file.dataset,
        release: file.release,
        manifest_sha256: file.manifest_sha256,
        folds,
        corridor_lengths: file
            .corridors
            .into_iter()
            .map(|(c, l)| (c, l.length_m))
            .collect(),
        products: file.products.into_iter().map(|(p, _)| p).collect(),
    })
}
