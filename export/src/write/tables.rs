//! Writing the split tables, `splits/<fold>/<role>.csv`.

use std::collections::BTreeMap;
use std::path::Path;

use super::documents::{BenchmarkFold, write_document};
use super::io_error;
use super::plan::plan_row;
use super::{ExportError, Pictures};
use crate::benchmarks::Fold;
use crate::description::{Column, SplitTable};
use crate::manifest::Manifest;

/// A split table as CSV: a header of the column names, then `rows`, with `\n` line ends.
fn csv_bytes(columns: &[Column], rows: &[Vec<String>]) -> Result<Vec<u8>, csv::Error> {
    let mut writer = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    writer.write_record(columns.iter().map(|c| c.name))?;
    for row in rows {
        writer.write_record(row)?;
    }
    writer
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))
}

/// The split tables written, and what `benchmark.json` and the summary say of them.
pub(super) struct Tables {
    pub(super) tables: Vec<SplitTable>,
    pub(super) rows_per_role: BTreeMap<String, usize>,
    pub(super) fold_entries: BTreeMap<String, BenchmarkFold>,
}

/// Writes `splits/<fold>/<role>.csv` for every side of every fold, rows sorted.
pub(super) fn write_tables(
    manifest: &Manifest,
    folds: &[Fold],
    columns: &[Column],
    pictures: &Pictures,
    root: &Path,
) -> Result<Tables, ExportError> {
    let rendition = pictures.rendition(manifest.dataset).to_string();
    let mut tables = Vec::new();
    let mut rows_per_role: BTreeMap<String, usize> = BTreeMap::new();
    let mut fold_entries: BTreeMap<String, BenchmarkFold> = BTreeMap::new();
    for (fold, side) in folds
        .iter()
        .flat_map(|f| f.sides.iter().map(move |s| (&f.name, s)))
    {
        let role = &side.role;
        let mut rows = side
            .rows
            .iter()
            .map(|&row| plan_row(manifest, row, pictures, &mut |_, _| {}))
            .collect::<Result<Vec<_>, _>>()?;
        rows.sort();
        let name = format!("splits/{fold}/{role}.csv");
        let bytes = csv_bytes(columns, &rows).map_err(|e| io_error(&root.join(&name), e))?;
        let file = write_document(root, &name, &bytes)?;
        *rows_per_role.entry((*role).to_string()).or_default() += rows.len();
        let entry = fold_entries
            .entry(fold.clone())
            .or_insert_with(|| BenchmarkFold {
                name: fold.clone(),
                rendition: rendition.clone(),
                splits: BTreeMap::new(),
                rows: BTreeMap::new(),
            });
        entry.splits.insert(role, name.clone());
        entry.rows.insert(role, rows.len());
        tables.push(SplitTable {
            fold: fold.clone(),
            role: (*role).to_string(),
            file,
            rows: rows.len(),
        });
    }
    tables.sort_by(|a, b| a.file.path.cmp(&b.file.path));
    Ok(Tables {
        tables,
        rows_per_role,
        fold_entries,
    })
}
