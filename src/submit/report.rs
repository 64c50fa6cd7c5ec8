//! What `curator submit` prints: each file's verdict, the findings and the upload figures,
//! or with `--json` the service's answer with the figures under `"upload"`.

use std::fmt::Write as _;
use std::io::Write;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use serde_json::Value;

use super::upload::UploadReport;
use crate::output::exit_for;
use curator_ops::wire::{FileVerdict, SubmissionAnswer, Verdict};

pub(super) fn print_answer(
    mut answer: Value,
    report: &UploadReport,
    files: usize,
    total_bytes: u64,
    json: bool,
) -> Result<ExitCode> {
    let parsed: SubmissionAnswer = serde_json::from_value(answer.clone())
        .context("reading the server's answer to the contribution")?;
    let rejected =
        parsed.rejected > 0 || parsed.files.iter().any(|f| f.verdict == Verdict::Rejected);
    if json {
        let Some(object) = answer.as_object_mut() else {
            bail!("the server's answer to the contribution is not a JSON object");
        };
        object.insert("upload".into(), serde_json::to_value(report)?);
        write_stdout(&format!("{}\n", serde_json::to_string(&answer)?))?;
        return Ok(exit_for(!rejected));
    }
    let mut out = String::new();
    for file in parsed
        .files
        .iter()
        .filter(|f| f.verdict == Verdict::Rejected)
    {
        let _ = writeln!(
            out,
            "rejected {}: {}",
            file.path,
            file.reason.as_deref().unwrap_or("no reason given")
        );
    }
    let ignored: Vec<&FileVerdict> = parsed
        .files
        .iter()
        .filter(|f| f.verdict == Verdict::Ignored)
        .collect();
    for file in &ignored {
        let _ = writeln!(
            out,
            "ignored {}: {}",
            file.path,
            file.reason.as_deref().unwrap_or("not a contribution")
        );
    }
    let _ = writeln!(
        out,
        "{files} files: {} accepted, {} duplicate, {} rejected; uploaded {:.1} MB of {:.1} MB, \
         {} already on the server, resumed {} uploads",
        parsed.accepted,
        parsed.duplicates,
        parsed.rejected,
        report.uploaded_bytes as f64 / 1e6,
        total_bytes as f64 / 1e6,
        report.skipped,
        report.resumed.len()
    );
    match &parsed.contribution {
        Some(contribution) => {
            let _ = writeln!(
                out,
                "contribution {}: {}",
                contribution.id,
                if contribution.state.is_empty() {
                    "state not given"
                } else {
                    &contribution.state
                }
            );
        }
        None => out.push_str("no contribution: nothing new to store\n"),
    }
    for finding in &parsed.findings {
        let about = finding.path().map(|p| format!(" {p}")).unwrap_or_default();
        let _ = writeln!(
            out,
            "finding {} {}{about}: {}",
            finding.severity(),
            finding.code(),
            finding.message()
        );
    }
    write_stdout(&out)?;
    Ok(exit_for(!rejected))
}

/// Writes the results; a closed pipe (`curator submit … | head`) is the reader's choice.
fn write_stdout(text: &str) -> Result<()> {
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(error) if error.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(error).context("writing the report")
        }
        _ => Ok(()),
    }
}
