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
//!
//! Either may also have a `confidence` column (a finite number, higher is surer) and an
//! `abstain` column (`0`, `1`, `true` or `false`); files without them read as before. Both are
//! facts of a query, not of a row: in the SHORT long form they may be written on one of the
//! query's rows or repeated on each, and the rows that give one must agree (checked when the
//! rows are matched to their queries). An empty cell gives nothing. A row that abstains may
//! leave the estimate (RSM) or the product and score (SHORT) empty. How they are scored:
//! [`crate::selective`].
//!
//! Lines are numbered as the file shows them, after blank lines and in CRLF files too
//! ([`curator_schema::csv_lines`]).

use std::collections::HashSet;
use std::path::Path;

use curator_schema::Dataset;
use curator_schema::csv_lines;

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
    /// `None` only on a row that abstains without saying where.
    pub estimate: Option<Estimate>,
    /// The method's confidence in this estimate (higher is surer), from a `confidence` column.
    pub confidence: Option<f64>,
    /// From an `abstain` column; `None` where the cell is empty or there is no such column.
    pub abstain: Option<bool>,
}

/// One product's score for a SHORT query.
#[derive(Debug, Clone, PartialEq)]
pub struct ProductScore {
    pub product_id: String,
    pub score: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ShortPrediction {
    pub line: u64,
    pub fold: Option<String>,
    pub record_id: String,
    /// `None` only on a row that abstains without scoring a product.
    pub score: Option<ProductScore>,
    /// The query's confidence in its answer (higher is surer), from a `confidence` column.
    pub confidence: Option<f64>,
    /// From an `abstain` column; `None` where the cell is empty or there is no such column.
    pub abstain: Option<bool>,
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

    /// Whether any prediction carries a confidence or an abstention: then scoring adds
    /// risk–coverage figures.
    pub fn is_selective(&self) -> bool {
        match self {
            Self::Rsm(p) => p
                .iter()
                .any(|r| r.confidence.is_some() || r.abstain == Some(true)),
            Self::Short(p) => p
                .iter()
                .any(|r| r.confidence.is_some() || r.abstain == Some(true)),
        }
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

/// The optional per-query columns of either form.
#[derive(Debug, Clone, Copy)]
struct Selection {
    confidence: Option<usize>,
    abstain: Option<usize>,
}

/// `confidence` and `abstain` of a row (`get` reads a field by column index).
fn selection_of(
    selection: Selection,
    get: &impl Fn(usize) -> String,
    bad: &impl Fn(String) -> EvaluateError,
) -> Result<(Option<f64>, Option<bool>), EvaluateError> {
    let confidence = match selection.confidence.map(get).filter(|t| !t.is_empty()) {
        None => None,
        Some(text) => Some(
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(format!(
                        "confidence: expected a finite number (higher is surer), found {text:?}"
                    ))
                })?,
        ),
    };
    let abstain = match selection.abstain.map(get).filter(|t| !t.is_empty()) {
        None => None,
        Some(text) => Some(match text.as_str() {
            "1" | "true" => true,
            "0" | "false" => false,
            _ => {
                return Err(bad(format!(
                    "abstain: expected 0, 1, true or false, found {text:?}"
                )));
            }
        }),
    };
    Ok((confidence, abstain))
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
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let before = &bytes[..e.valid_up_to()];
        let line = 1 + before.iter().filter(|&&b| b == b'\n').count() as u64;
        bad(line, "not UTF-8 text".into())
    })?;
    let (mut reader, mut lines) = csv_lines::reader(text);
    let mut records = reader.records();
    let headers = match records.next() {
        None => return Err(bad(1, "empty file: expected a header line".into())),
        Some(Err(e)) => return Err(bad(lines.of(e.position()), e.to_string())),
        Some(Ok(headers)) => headers,
    };
    // Blank lines may come before the header.
    let header_line = lines.of(headers.position());
    let column = |name: &str| headers.iter().position(|h| h == name);
    let fold = column("fold");
    let record = column("record_id").ok_or_else(|| {
        bad(
            header_line,
            format!("expected a record_id column, found {headers:?}"),
        )
    })?;
    let selection = Selection {
        confidence: column("confidence"),
        abstain: column("abstain"),
    };
    // Each row after the header with its line, refused when it has not the header's fields.
    let mut rows = records.map(|result| {
        let row = result.map_err(|e| bad(lines.of(e.position()), e.to_string()))?;
        let line = lines.of(row.position());
        if row.len() != headers.len() {
            return Err(bad(
                line,
                format!(
                    "expected {} fields as in the header, found {}",
                    headers.len(),
                    row.len()
                ),
            ));
        }
        Ok((line, row))
    });
    let mut seen = HashSet::new();
    match dataset {
        Dataset::Rsm => {
            let (position, matched) = (column("position_m"), column("matched_record_id"));
            if position.is_some() == matched.is_some() {
                return Err(bad(
                    header_line,
                    "expected either a position_m or a matched_record_id column (RSM \
                     predictions: record_id,position_m or record_id,matched_record_id)"
                        .into(),
                ));
            }
            let mut out = Vec::new();
            for result in &mut rows {
                let (line, row) = result?;
                let get = |i: usize| row.get(i).unwrap_or("").to_string();
                let bad_here = |message: String| bad(line, message);
                let record_id = get(record);
                if record_id.is_empty() {
                    return Err(bad(line, "record_id is empty".into()));
                }
                let fold = fold.map(get).filter(|f| !f.is_empty());
                let (confidence, abstain) = selection_of(selection, &get, &bad_here)?;
                let abstains = abstain == Some(true);
                let estimate = if let Some(i) = position {
                    let text = get(i);
                    if text.is_empty() && abstains {
                        None
                    } else {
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
                        Some(Estimate::Position(value))
                    }
                } else {
                    let text = get(matched.expect("one of the two columns"));
                    if text.is_empty() && abstains {
                        None
                    } else if text.is_empty() {
                        return Err(bad(line, "matched_record_id is empty; leave the query out to count it as a failure, or abstain".into()));
                    } else {
                        Some(Estimate::Matched(text))
                    }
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
                    confidence,
                    abstain,
                });
            }
            Ok(Predictions::Rsm(out))
        }
        Dataset::Short => {
            let (Some(product), Some(score)) = (column("product_id"), column("score")) else {
                return Err(bad(
                    header_line,
                    "expected the columns record_id,product_id,score (one row per query and \
                     product scored)"
                        .into(),
                ));
            };
            let mut out = Vec::new();
            for result in &mut rows {
                let (line, row) = result?;
                let get = |i: usize| row.get(i).unwrap_or("").to_string();
                let bad_here = |message: String| bad(line, message);
                let record_id = get(record);
                if record_id.is_empty() {
                    return Err(bad(line, "record_id is empty".into()));
                }
                let (confidence, abstain) = selection_of(selection, &get, &bad_here)?;
                let product_id = get(product);
                let text = get(score);
                let scored = if product_id.is_empty() && text.is_empty() && abstain == Some(true) {
                    None
                } else {
                    if product_id.is_empty() {
                        return Err(bad(
                            line,
                            "product_id is empty (it may be, with the score, only on a row that abstains)".into(),
                        ));
                    }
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
                    Some(ProductScore {
                        product_id,
                        score: value,
                    })
                };
                let fold = fold.map(get).filter(|f| !f.is_empty());
                let product_key = scored.as_ref().map_or("", |s| s.product_id.as_str());
                if !seen.insert((fold.clone(), format!("{record_id}\u{0}{product_key}"))) {
                    return Err(bad(
                        line,
                        match &scored {
                            Some(s) => format!(
                                "a second score for {record_id} and {}{}",
                                s.product_id,
                                fold_text(&fold)
                            ),
                            None => format!(
                                "a second row without a product for {record_id}{}",
                                fold_text(&fold)
                            ),
                        },
                    ));
                }
                out.push(ShortPrediction {
                    line,
                    fold,
                    record_id,
                    score: scored,
                    confidence,
                    abstain,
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

/// Writes predictions as CSV (the baselines' output, readable by `curator evaluate`). The
/// `confidence` and `abstain` columns are written only when some prediction has one.
pub fn write_predictions(predictions: &Predictions) -> Vec<u8> {
    let mut writer = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    let number = |v: Option<f64>| v.map(|v| format!("{v}")).unwrap_or_default();
    let flag = |v: Option<bool>| match v {
        Some(true) => "1".to_owned(),
        Some(false) => "0".to_owned(),
        None => String::new(),
    };
    let result: Result<(), csv::Error> = (|| {
        match predictions {
            Predictions::Rsm(rows) => {
                let matched = rows
                    .iter()
                    .any(|r| matches!(r.estimate, Some(Estimate::Matched(_))));
                let confidence = rows.iter().any(|r| r.confidence.is_some());
                let abstain = rows.iter().any(|r| r.abstain.is_some());
                let mut header = vec![
                    "fold",
                    "record_id",
                    if matched {
                        "matched_record_id"
                    } else {
                        "position_m"
                    },
                ];
                header.extend(confidence.then_some("confidence"));
                header.extend(abstain.then_some("abstain"));
                writer.write_record(&header)?;
                for r in rows {
                    let value = match &r.estimate {
                        Some(Estimate::Matched(id)) => id.clone(),
                        Some(Estimate::Position(p)) => format!("{p}"),
                        None => String::new(),
                    };
                    let mut record = vec![
                        r.fold.clone().unwrap_or_default(),
                        r.record_id.clone(),
                        value,
                    ];
                    record.extend(confidence.then(|| number(r.confidence)));
                    record.extend(abstain.then(|| flag(r.abstain)));
                    writer.write_record(&record)?;
                }
            }
            Predictions::Short(rows) => {
                let confidence = rows.iter().any(|r| r.confidence.is_some());
                let abstain = rows.iter().any(|r| r.abstain.is_some());
                let mut header = vec!["fold", "record_id", "product_id", "score"];
                header.extend(confidence.then_some("confidence"));
                header.extend(abstain.then_some("abstain"));
                writer.write_record(&header)?;
                for r in rows {
                    let (product, score) = match &r.score {
                        Some(s) => (s.product_id.clone(), format!("{}", s.score)),
                        None => (String::new(), String::new()),
                    };
                    let mut record = vec![
                        r.fold.clone().unwrap_or_default(),
                        r.record_id.clone(),
                        product,
                        score,
                    ];
                    record.extend(confidence.then(|| number(r.confidence)));
                    record.extend(abstain.then(|| flag(r.abstain)));
                    writer.write_record(&record)?;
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
        assert_eq!(p[0].estimate, Some(Estimate::Position(3.5)));
        assert_eq!((p[0].confidence, p[0].abstain), (None, None));
        let Predictions::Rsm(p) = parse(
            "record_id,matched_record_id\nC1-P01/000001,C1-P02/000007\n",
            "rsm",
        )
        .unwrap() else {
            panic!()
        };
        assert_eq!(
            p[0].estimate,
            Some(Estimate::Matched("C1-P02/000007".into()))
        );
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

    #[test]
    fn files_without_the_new_columns_still_read() {
        let rsm = parse("fold,record_id,position_m\nC1,a,1\n", "rsm").unwrap();
        let short = parse("record_id,product_id,score\nq,prd001,0.5\n", "short").unwrap();
        assert!(!rsm.is_selective() && !short.is_selective());
        let Predictions::Short(rows) = short else {
            panic!()
        };
        assert_eq!(
            rows[0].score,
            Some(ProductScore {
                product_id: "prd001".into(),
                score: 0.5
            })
        );
        assert_eq!((rows[0].confidence, rows[0].abstain), (None, None));
        // And what is written of them has no new column either.
        let written = write_predictions(&rsm);
        assert_eq!(
            std::str::from_utf8(&written).unwrap(),
            "fold,record_id,position_m\nC1,a,1\n"
        );
    }

    #[test]
    fn confidence_and_abstain_columns() {
        let p = parse(
            "record_id,position_m,confidence,abstain\n\
             a,1.5,0.9,0\n\
             b,,,1\n\
             c,2,0.25,true\n\
             d,3,,\n\
             e,4,-2,false\n",
            "rsm",
        )
        .unwrap();
        assert!(p.is_selective());
        let Predictions::Rsm(rows) = &p else { panic!() };
        let got: Vec<_> = rows
            .iter()
            .map(|r| (r.estimate.clone(), r.confidence, r.abstain))
            .collect();
        assert_eq!(
            got,
            [
                (Some(Estimate::Position(1.5)), Some(0.9), Some(false)),
                (None, None, Some(true)),
                (Some(Estimate::Position(2.0)), Some(0.25), Some(true)),
                (Some(Estimate::Position(3.0)), None, None),
                (Some(Estimate::Position(4.0)), Some(-2.0), Some(false)),
            ]
        );
        let again = parse(std::str::from_utf8(&write_predictions(&p)).unwrap(), "rsm").unwrap();
        assert_eq!(again, p);

        let p = parse(
            "record_id,product_id,score,abstain,confidence\n\
             q1,prd001,0.5,,0.7\n\
             q1,prd002,0.2,,0.7\n\
             q2,,,1,\n",
            "short",
        )
        .unwrap();
        let Predictions::Short(rows) = &p else {
            panic!()
        };
        assert_eq!(rows[2].score, None);
        assert_eq!(rows[2].abstain, Some(true));
        assert_eq!(rows[0].confidence, Some(0.7));
        let again = parse(
            std::str::from_utf8(&write_predictions(&p)).unwrap(),
            "short",
        )
        .unwrap();
        assert_eq!(again, p);
    }

    #[test]
    fn bad_confidence_and_abstain_are_named() {
        let cases = [
            (
                "record_id,position_m,confidence\na,1,0.5\nb,2,high\n",
                "rsm",
                "p.csv:3",
                "confidence: expected a finite number",
            ),
            (
                "record_id,position_m,confidence\na,1,inf\n",
                "rsm",
                "p.csv:2",
                "\"inf\"",
            ),
            (
                "record_id,position_m,abstain\na,1,yes\n",
                "rsm",
                "p.csv:2",
                "abstain: expected 0, 1, true or false, found \"yes\"",
            ),
            (
                "record_id,position_m,abstain\na,,0\n",
                "rsm",
                "p.csv:2",
                "position_m",
            ),
            (
                "record_id,product_id,score,abstain\nq,prd001,1,2\n",
                "short",
                "p.csv:2",
                "abstain",
            ),
            (
                "record_id,product_id,score,abstain\nq,,,0\n",
                "short",
                "p.csv:2",
                "product_id is empty",
            ),
            (
                "record_id,product_id,score,abstain\nq,,,1\nq,,,1\n",
                "short",
                "p.csv:3",
                "a second row without a product",
            ),
            (
                "record_id,product_id,score,confidence\nq,prd001,1,NaN\n",
                "short",
                "p.csv:2",
                "confidence",
            ),
        ];
        for (text, dataset, at, what) in cases {
            let e = parse(text, dataset).unwrap_err().to_string();
            assert!(e.contains(at) && e.contains(what), "{text:?}: {e}");
        }
    }

    #[test]
    fn lines_are_counted_after_blank_lines_and_in_crlf_files() {
        let e = parse("record_id,position_m\n\n\na,1\n\nb,x\n", "rsm")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:6:"), "{e}");
        let e = parse("record_id,position_m\r\na,1\r\nb,x\r\n", "rsm")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:3:"), "{e}");
        let e = parse("record_id,position_m\r\n\r\na,1,2\r\n", "rsm")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("p.csv:3:") && e.contains("expected 2 fields as in the header, found 3"),
            "{e}"
        );
        let Predictions::Rsm(rows) =
            parse("\u{feff}record_id,position_m\r\n\r\na,1\r\n", "rsm").unwrap()
        else {
            panic!()
        };
        assert_eq!(rows[0].line, 3);
        let e = parse_predictions(
            Path::new("p.csv"),
            b"record_id,position_m\na,1\nb,\xff\n",
            Dataset::Rsm,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("p.csv:3:") && e.contains("UTF-8"), "{e}");
        let e = parse("", "rsm").unwrap_err().to_string();
        assert!(e.starts_with("p.csv:1:"), "{e}");
        // A header after blank lines is named on its own line too.
        let e = parse("\n\nrecord_id,estimate\na,1\n", "rsm")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:3:") && e.contains("position_m"), "{e}");
    }

    #[test]
    fn the_fuzzers_selective_seeds_read_and_round_trip() {
        let seeds = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/seeds/predictions");
        for (name, dataset) in [
            ("rsm-selective.csv", Dataset::Rsm),
            ("short-selective.csv", Dataset::Short),
        ] {
            let path = seeds.join(name);
            let parsed = read_predictions(&path, dataset).unwrap();
            assert!(parsed.is_selective(), "{name}");
            let written = write_predictions(&parsed);
            let mut again = parse_predictions(&path, &written, dataset).unwrap();
            let mut parsed = parsed;
            for predictions in [&mut parsed, &mut again] {
                match predictions {
                    Predictions::Rsm(rows) => rows.iter_mut().for_each(|r| r.line = 0),
                    Predictions::Short(rows) => rows.iter_mut().for_each(|r| r.line = 0),
                }
            }
            assert_eq!(again, parsed, "{name}");
        }
    }
}
