//! The RSM commands: `ingest corridors`, `ingest journey`, `align`, `journey list|show`:
//! resolving what the argument names, calling `curator_ops::journey`, and printing.

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use curator_ingest::align::prepared::serde_name;
use curator_ingest::align::{AlignOptions, Alignment, FrameStatus};
use curator_ingest::corridors::read_corridors_csv;
use curator_ops::journey::{
    self as ops, AlignOutcome, AlignRequest, AlignSettings, AlignedJourney, JourneyError,
};
use curator_schema::{Access, Store};
use serde::Serialize;

use crate::flags::journey::{AlignArgs, JourneyCommand};
use crate::output::{exit_for, open, write_atomically};

pub async fn ingest_corridors(store: &Store, path: &Path) -> Result<ExitCode> {
    let written = ops::ingest_corridors(store, path).await?;
    println!("corridors: {written} written");
    Ok(ExitCode::SUCCESS)
}

/// `curator ingest journey DIR...`: each folder whole or not at all; a bad one is reported and
/// the others still go in.
pub async fn ingest_journeys(store: &Store, dirs: &[PathBuf], json: bool) -> Result<ExitCode> {
    let summary = ops::ingest_folders(store, dirs)
        .await
        .context("writing the journey to the store")?;
    if json {
        println!("{}", serde_json::to_string(&summary)?);
        return Ok(exit_for(summary.rejected.is_empty()));
    }
    for (dir, result) in &summary.order {
        match *result {
            Ok(index) => {
                let outcome = &summary.journeys[index];
                println!(
                    "{} journey {} from {} ({} frames)",
                    if outcome.added {
                        "stored"
                    } else {
                        "already stored:"
                    },
                    outcome.journey_id,
                    dir.display(),
                    outcome.frames
                );
                for note in &outcome.notes {
                    println!("  note: {note}");
                }
            }
            Err(index) => {
                eprintln!(
                    "rejected {}: {}",
                    dir.display(),
                    summary.rejected[index].reason
                );
            }
        }
    }
    println!(
        "journeys: {} added, {} already stored, {} rejected",
        summary.added,
        summary.duplicates,
        summary.rejected.len()
    );
    Ok(exit_for(summary.rejected.is_empty()))
}

/// The settings of `curator align`: its options and the lengths of `--corridors`.
fn settings(args: &AlignArgs) -> Result<AlignSettings> {
    Ok(AlignSettings {
        options: AlignOptions {
            offset_override_s: args.offset,
            search_window_s: args.search_window,
            max_gap_s: args.max_gap,
            scale_to_length: args.scale_to_length,
        },
        extra_corridors: match &args.corridors {
            Some(path) => read_corridors_csv(path)?,
            None => Vec::new(),
        },
    })
}

/// A journey error in the command's words.
fn explain(error: JourneyError, journey: &str) -> anyhow::Error {
    match error {
        JourneyError::NoCorridorLength { corridor } => anyhow::anyhow!(
            "--scale-to-length needs the surveyed length of {corridor}: give --corridors FILE (corridor,length_m) or run `curator ingest corridors`"
        )
        .context(format!("aligning {journey}")),
        error if error.is_alignment() => {
            anyhow::Error::new(error).context(format!("aligning {journey}"))
        }
        error => error.into(),
    }
}

/// `curator align JOURNEY`: a stored journey's id (the result is stored too), a folder, or
/// `all`.
pub async fn align(store_path: &Path, args: &AlignArgs) -> Result<ExitCode> {
    let folder = Path::new(&args.journey);
    if args.journey == "all" && !folder.is_dir() {
        return align_all(store_path, args).await;
    }
    if folder.is_dir() {
        let settings = settings(args)?;
        let outcome = tokio::task::block_in_place(|| ops::align_folder(folder, &settings))
            .map_err(|e| explain(e, &args.journey))?;
        let title = format!("{} {}", outcome.prepared.corridor, args.journey);
        return report(&outcome, &title, args, false);
    }
    let Ok(id) = args.journey.parse::<i64>() else {
        bail!(
            "{}: neither a journey folder, nor the id of a stored journey, nor `all`",
            args.journey
        );
    };
    let store = open(store_path, Access::Write).await?;
    let aligned = align_stored(&store, id, args, false).await;
    store.close().await;
    match aligned {
        Err(error) => match error.downcast::<JourneyError>() {
            Ok(JourneyError::NoJourney(id)) => {
                bail!("no journey {id} in the store at {}", store_path.display())
            }
            Ok(error) => Err(error.into()),
            Err(error) => Err(error),
        },
        Ok(code) => Ok(code),
    }
}

/// Aligns the stored journey `id` with the options of `args`, stores the result, and
/// reports it (`quiet`: no summary on stderr, the caller reports).
pub async fn align_stored(
    store: &Store,
    id: i64,
    args: &AlignArgs,
    quiet: bool,
) -> Result<ExitCode> {
    let request = AlignRequest {
        journey_id: id,
        settings: settings(args)?,
    };
    let outcome = match ops::align_stored(store, &request).await {
        Ok(outcome) => outcome,
        Err(error @ JourneyError::NoJourney(_)) => return Err(error.into()),
        Err(error) => return Err(explain(error, &args.journey)),
    };
    let title = format!("{} journey {id}", outcome.prepared.corridor);
    report(&outcome, &title, args, quiet)
}

/// The JSON report of `curator align`.
#[derive(Debug, Serialize)]
struct AlignReport<'a> {
    journey_id: Option<i64>,
    corridor: &'a str,
    video_start_unix_s: f64,
    start_rule: &'a str,
    #[serde(flatten)]
    alignment: &'a Alignment,
}

/// Writes the plot, the CSV or JSON report, and (unless `quiet`) the summary on stderr.
fn report(outcome: &AlignOutcome, title: &str, args: &AlignArgs, quiet: bool) -> Result<ExitCode> {
    let AlignOutcome {
        prepared,
        alignment,
        ..
    } = outcome;
    if let Some(plot) = &args.plot {
        write_atomically(plot, outcome.plot_svg(title).as_bytes())?;
    }
    let mut out: Box<dyn Write> = match &args.out {
        Some(path) => Box::new(io::BufWriter::new(
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
        )),
        None => Box::new(io::BufWriter::new(io::stdout().lock())),
    };
    if args.json {
        let report = AlignReport {
            journey_id: prepared.journey_id,
            corridor: &prepared.corridor,
            video_start_unix_s: prepared.video_start_unix_s,
            start_rule: &prepared.start_rule,
            alignment,
        };
        serde_json::to_writer(&mut out, &report)?;
        writeln!(out)?;
    } else {
        write_csv(&mut out, alignment)?;
    }
    out.flush()?;
    if quiet {
        return Ok(ExitCode::SUCCESS);
    }
    eprintln!(
        "offset {:.3} s ({}, confidence {:.2}), drift {:.1} ppm, scale {:.4}; {} of {} frames placed; {} findings",
        alignment.offset_s,
        serde_name(&alignment.offset_source),
        alignment.confidence,
        alignment.drift_ppm,
        alignment.scale,
        placed(alignment),
        alignment.frames.len(),
        alignment.findings.len()
    );
    for finding in &alignment.findings {
        eprintln!(
            "  {} {}: {}",
            serde_name(&finding.severity),
            finding.code,
            finding.message
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn placed(alignment: &Alignment) -> usize {
    alignment
        .frames
        .iter()
        .filter(|f| f.status == FrameStatus::Ok)
        .count()
}

#[derive(Debug, Serialize)]
struct AlignAllLine {
    journey_id: i64,
    corridor: String,
    pass: u32,
    offset_s: Option<f64>,
    offset_source: Option<String>,
    confidence: Option<f64>,
    frames: usize,
    placed: usize,
    findings: usize,
    error: Option<String>,
}

impl AlignAllLine {
    fn new(aligned: AlignedJourney) -> Self {
        let AlignedJourney {
            journey_id,
            corridor,
            pass,
            frame_count,
            result,
        } = aligned;
        match result {
            Ok(alignment) => Self {
                journey_id,
                corridor,
                pass,
                offset_s: Some(alignment.offset_s),
                offset_source: Some(serde_name(&alignment.offset_source)),
                confidence: Some(alignment.confidence),
                frames: alignment.frames.len(),
                placed: placed(&alignment),
                findings: alignment.findings.len(),
                error: None,
            },
            Err(error) => Self {
                journey_id,
                corridor,
                pass,
                offset_s: None,
                offset_source: None,
                confidence: None,
                frames: frame_count,
                placed: 0,
                findings: 0,
                error: Some(format!("{:#}", explain_in_line(error))),
            },
        }
    }
}

/// An error of one journey of `align all`, in the command's words but without the
/// "aligning …" prefix (the line names the journey).
fn explain_in_line(error: JourneyError) -> anyhow::Error {
    match error {
        JourneyError::NoCorridorLength { corridor } => anyhow::anyhow!(
            "--scale-to-length needs the surveyed length of {corridor}: give --corridors FILE (corridor,length_m) or run `curator ingest corridors`"
        ),
        error => error.into(),
    }
}

/// `curator align all`: every stored journey, each result stored; one that cannot be aligned
/// is reported and the others still are.
async fn align_all(store_path: &Path, args: &AlignArgs) -> Result<ExitCode> {
    let store = open(store_path, Access::Write).await?;
    let settings = settings(args)?;
    let started = std::time::Instant::now();
    let aligned = ops::align_all(&store, &settings).await;
    let elapsed = started.elapsed();
    store.close().await;
    let lines: Vec<AlignAllLine> = aligned?.into_iter().map(AlignAllLine::new).collect();
    let mut out = io::BufWriter::new(io::stdout().lock());
    for line in &lines {
        if args.json {
            serde_json::to_writer(&mut out, line)?;
            writeln!(out)?;
        } else if let Some(error) = &line.error {
            writeln!(
                out,
                "journey {} ({} pass {}): not aligned: {error}",
                line.journey_id, line.corridor, line.pass
            )?;
        } else {
            writeln!(
                out,
                "journey {} ({} pass {}): offset {:.3} s ({}, confidence {:.2}), {} of {} frames placed, {} findings",
                line.journey_id,
                line.corridor,
                line.pass,
                line.offset_s.unwrap_or(0.0),
                line.offset_source.as_deref().unwrap_or("?"),
                line.confidence.unwrap_or(0.0),
                line.placed,
                line.frames,
                line.findings
            )?;
        }
    }
    out.flush()?;
    let failed = lines.iter().filter(|l| l.error.is_some()).count();
    eprintln!(
        "aligned {} of {} journeys in {:.2} s",
        lines.len() - failed,
        lines.len(),
        elapsed.as_secs_f64()
    );
    Ok(exit_for(failed == 0))
}

fn write_csv(out: &mut dyn Write, alignment: &Alignment) -> io::Result<()> {
    writeln!(
        out,
        "index,pts_s,t_wheel_unix_s,position_m,uncertainty_m,status"
    )?;
    for frame in &alignment.frames {
        let optional = |v: Option<f64>| v.map(|v| format!("{v:.4}")).unwrap_or_default();
        writeln!(
            out,
            "{},{:.6},{:.6},{},{},{}",
            frame.index,
            frame.pts_s,
            frame.t_wheel_unix_s,
            optional(frame.position_m),
            optional(frame.uncertainty_m),
            serde_name(&frame.status)
        )?;
    }
    Ok(())
}

/// `curator journey list|show`.
pub async fn journey(store_path: &Path, command: JourneyCommand) -> Result<ExitCode> {
    let store = open(store_path, Access::Read).await?;
    let code = match command {
        JourneyCommand::List { json } => list(&store, json).await,
        JourneyCommand::Show { id, json, plot } => show(&store, id, json, plot.as_deref()).await,
    };
    store.close().await;
    code
}

/// `curator journey list`.
async fn list(store: &Store, json: bool) -> Result<ExitCode> {
    let journeys = store.list_journeys().await?;
    let mut out = io::BufWriter::new(io::stdout().lock());
    if !json {
        writeln!(
            out,
            "{:>4}  {:<8}  {:>4}  {:<10}  {:<10}  {:>6}  {:<10}  findings",
            "id", "corridor", "pass", "device", "volunteer", "frames", "offset"
        )?;
    }
    for j in &journeys {
        if json {
            serde_json::to_writer(&mut out, j)?;
            writeln!(out)?;
        } else {
            let offset = match (&j.offset_source, j.offset_s) {
                (Some(source), Some(offset)) => format!("{offset:.3} s {source}"),
                _ => "not aligned".into(),
            };
            writeln!(
                out,
                "{:>4}  {:<8}  {:>4}  {:<10}  {:<10}  {:>6}  {:<10}  {}",
                j.journey_id,
                j.corridor,
                j.pass,
                j.device,
                j.volunteer,
                j.frame_count,
                offset,
                j.findings
            )?;
        }
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

/// `curator journey show ID`: the journey, its alignment and findings, and the plot.
async fn show(store: &Store, id: i64, json: bool, plot: Option<&Path>) -> Result<ExitCode> {
    let report = ops::show(store, id, plot.is_some()).await?;
    if let Some(plot) = plot {
        let Some(svg) = &report.plot_svg else {
            bail!("journey {id} is not aligned yet: run `curator align {id}` first");
        };
        write_atomically(plot, svg.as_bytes())?;
    }
    if json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "journey {id}: {} pass {}, {} by {} (consent {})",
        report.corridor,
        report.pass,
        report.device,
        report.volunteer,
        report.consent.as_deref().unwrap_or("none recorded")
    );
    println!(
        "  {} frames over {:.2} s; wheel log of {} samples, {:.2} m; start: {}",
        report.frames,
        report.duration_s,
        report.wheel_samples,
        report.measured_length_m.unwrap_or(0.0),
        report.start_rule
    );
    match &report.alignment {
        None => println!("  not aligned: run `curator align {id}`"),
        Some(a) => {
            let placed = a.frames.iter().filter(|(_, s)| s == "ok").count();
            println!(
                "  aligned: offset {:.3} s ({}), confidence {:.2}, drift {:.1} ppm, scale {:.4}; {placed} of {} frames placed",
                a.offset_s,
                a.offset_source,
                a.confidence,
                a.drift_ppm,
                a.scale,
                a.frames.len()
            );
            for f in &a.findings {
                let span = match (f.first_frame, f.last_frame) {
                    (Some(first), Some(last)) => format!(" (frames {first}–{last})"),
                    _ => String::new(),
                };
                println!("  {} {}: {}{span}", f.severity, f.code, f.message);
            }
        }
    }
    if let Some(plot) = plot {
        println!("  plot written to {}", plot.display());
    }
    Ok(ExitCode::SUCCESS)
}
