//! Predictions files, read strictly: every line is checked, and an error names the file, the
//! line and what was expected.
//!
//! - RSM: `record_id,position_m` (the estimate in metres) or `record_id,matched_record_id` (a
//!   database frame of the fold, whose position is the estimate).
//! - SHORT: `record_id,product_id,score`, long form: any subset of products per query; a
//!   missing pair scores −∞.
//!
//! Either may have a `fold` column, needed only where one record is a query of several folds
//! and the predictions differ between them.

use std::collections::HashSet;
use std::path::Path;

use curator_schema::Dataset;

use crate::EvaluateError;

/// What an RSM prediction says about a query.
#[derive(Debug, Clone, PartialEq)]
pub enum Estimate {
    Position(f64),
    Matched(String),
}

#[derive(Debug, Clone, PartialEq)]
pub struct RsmPrediction {
    pub line: u64,
    pub fold: Option<String>,
    pub record_id: String,
    pub estimate: Estimate,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ShortPrediction {
    pub line: u64,
    pub fold: Option<String>,
    pub record_id: String,
    pub product_id: String,
    pub score: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Predictions {
    Rsm(Vec<RsmPrediction>),
    Short(Vec<ShortPrediction>),
}

impl Predictions {
    pub fn len(&self) -> usize {
        match self {
            Self::Rsm(p) => p.len(),
            Self::Short(p) => p.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Reads a predictions CSV for a benchmark of `dataset`.
pub fn read_predictions(path: &Path, dataset: Dataset) -> Result<Predictions, EvaluateError> {
    let text = std::fs::read(path).map_err(|e| EvaluateError::File {
        path: path.to_path_buf(),
        line: None,
        message: e.to_string(),
    })?;
    parse_predictions(path, &text, dataset)
}

/// Parses predictions from bytes (`path` names them in errors).
pub fn parse_predictions(
    path: &Path,
    bytes: &[u8],
    dataset: Dataset,
) -> Result<Predictions, EvaluateError> {
    let bad = |line: u64, message: String| EvaluateError::File {
        path: path.to_path_buf(),
        line: Some(line),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = reader.headers().map_err(|e| bad(1, e.to_string()))?.clone();
    let column = |name: &str| headers.iter().position(|h| h == name);
    let fold = column("fold");
    let record = column("record_id")
        .ok_or_else(|| bad(1, format!("expected a record_id column, found {headers:?}")))?;
    let mut seen = HashSet::new();
    match dataset {
        Dataset::Rsm => {
            let (position, matched) = (column("position_m"), column("matched_record_id"));
            if position.is_some() == matched.is_some() {
                return Err(bad(
                    1,
                    "expected either a position_m or a matched_record_id column (RSM \
                     predictions: record_id,position_m or record_id,matched_record_id)"
                        .into(),
                ));
            }
            let mut out = Vec::new();
            for result in reader.records() {
                let row =
                    result.map_err(|e| bad(e.position().map_or(0, |p| p.line()), e.to_string()))?;
                let line = row.position().map_or(0, |p| p.line());
                let get = |i: usize| row.get(i).unwrap_or("").to_string();
                let record_id = get(record);
                if record_id.is_empty() {
                    return Err(bad(line, "record_id is empty".into()));
                }
                let fold = fold.map(get).filter(|f| !f.is_empty());
                let estimate = if let Some(i) = position {
                    let text = get(i);
                    let value: f64 = text.parse().map_err(|_| {
                        bad(line, format!("position_m: expected metres, found {text:?}"))
                    })?;
                    if !value.is_finite() {
                        return Err(bad(
                            line,
                            format!(
                                "position_m: expected a finite number of metres, found {text:?}; leave a query out to count it as a failure"
                            ),
                        ));
                    }
                    Estimate::Position(value)
                } else {
                    let text = get(matched.expect("one of the two columns"));
                    if text.is_empty() {
                        return Err(bad(line, "matched_record_id is empty; leave the query out to count it as a failure".into()));
                    }
                    Estimate::Matched(text)
                };
                if !seen.insert((fold.clone(), record_id.clone())) {
                    return Err(bad(
                        line,
                        format!("a second prediction for {record_id}{}", fold_text(&fold)),
                    ));
                }
                out.push(RsmPrediction {
                    line,
                    fold,
                    record_id,
                    estimate,
                });
            }
            Ok(Predictions::Rsm(out))
        }
        Dataset::Short => {
            let (Some(product), Some(score)) = (column("product_id"), column("score")) else {
                return Err(bad(
                    1,
                    "expected the columns record_id,product_id,score (one row per query and \
                     product scored)"
                        .into(),
                ));
            };
            let mut out = Vec::new();
            for result in reader.records() {
                let row =
                    result.map_err(|e| bad(e.position().map_or(0, |p| p.line()), e.to_string()))?;
                let line = row.position().map_or(0, |p| p.line());
                let get = |i: usize| row.get(i).unwrap_or("").to_string();
                let record_id = get(record);
                let product_id = get(product);
                if record_id.is_empty() || product_id.is_empty() {
                    return Err(bad(
                        line,
                        "record_id and product_id must not be empty".into(),
                    ));
                }
                let text = get(score);
                let value: f64 = text
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| {
                        bad(
                            line,
                            format!("score: expected a finite number, found {text:?}; leave the pair out to score it −∞"),
                        )
                    })?;
                let fold = fold.map(get).filter(|f| !f.is_empty());
                if !seen.insert((fold.clone(), format!("{record_id}\u{0}{product_id}"))) {
                    return Err(bad(
                        line,
                        format!(
                            "a second score for {record_id} and {product_id}{}",
                            fold_text(&fold)
                        ),
                    ));
                }
                out.push(ShortPrediction {
                    line,
                    fold,
                    record_id,
                    product_id,
                    score: value,
                });
            }
            Ok(Predictions::Short(out))
        }
    }
}

fn fold_text(fold: &Option<String>) -> String {
    fold.as_ref()
        .map_or_else(String::new, |f| format!(" in fold {f}"))
}

/// Writes predictions as CSV (the baselines' output, readable by `curator evaluate`).
pub fn write_predictions(predictions: &Predictions) -> Vec<u8> {
    let mut writer = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    let result: Result<(), csv::Error> = (|| {
        match predictions {
            Predictions::Rsm(rows) => {
                let matched = rows
                    .iter()
                    .any(|r| matches!(r.estimate, Estimate::Matched(_)));
                writer.write_record([
                    "fold",
                    "record_id",
                    if matched {
                        "matched_record_id"
                    } else {
                        "position_m"
                    },
                ])?;
                for r in rows {
                    let value = match &r.estimate {
                        Estimate::Matched(id) => id.clone(),
                        Estimate::Position(p) => format!("{p}"),
                    };
                    writer.write_record([r.fold.as_deref().unwrap_or(""), &r.record_id, &value])?;
                }
            }
            Predictions::Short(rows) => {
                writer.write_record(["fold", "record_id", "product_id", "score"])?;
                for r in rows {
                    writer.write_record([
                        r.fold.as_deref().unwrap_or(""),
                        &r.record_id,
                        &r.product_id,
                        &format!("{}", r.score),
                    ])?;
                }
            }
        }
        Ok(())
    })();
    result.expect("writing CSV to memory cannot fail");
    writer
        .into_inner()
        .expect("writing CSV to memory cannot fail")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, dataset: &str) -> Result<Predictions, EvaluateError> {
        parse_predictions(
            Path::new("p.csv"),
            text.as_bytes(),
            dataset.parse().unwrap(),
        )
    }

    #[test]
    fn rsm_positions_and_matches() {
        let Predictions::Rsm(p) =
            parse("record_id,position_m\nC1-P01/000001,3.5\n", "rsm").unwrap()
        else {
            panic!()
        };
        assert_eq!(p[0].estimate, Estimate::Position(3.5));
        let Predictions::Rsm(p) = parse(
            "record_id,matched_record_id\nC1-P01/000001,C1-P02/000007\n",
            "rsm",
        )
        .unwrap() else {
            panic!()
        };
        assert_eq!(p[0].estimate, Estimate::Matched("C1-P02/000007".into()));
    }

    #[test]
    fn bad_lines_are_named() {
        let e = parse("record_id,position_m\na,1\nb,x\n", "rsm")
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.csv:3") && e.contains("\"x\""), "{e}");
        let e = parse("record_id,position_m\na,1\na,2\n", "rsm")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("p.csv:3") && e.contains("second prediction"),
            "{e}"
        );
        let e = parse("record_id,product_id,score\nq,prd001,inf\n", "short")
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.csv:2") && e.contains("finite"), "{e}");
        let e = parse("record_id,score\nq,1\n", "short")
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.csv:1"), "{e}");
    }

    #[test]
    fn written_predictions_read_back() {
        let p = parse(
            "fold,record_id,product_id,score\nST-SG,q1,prd001,0.5\n,q2,prd002,-1\n",
            "short",
        )
        .unwrap();
        assert_eq!(
            parse(
                std::str::from_utf8(&write_predictions(&p)).unwrap(),
                "short"
            )
            .unwrap(),
            p
        );
    }
}
