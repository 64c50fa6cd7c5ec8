//! The RSM commands: `ingest corridors`, `ingest journey`, `align`, `journey list|show`.

use std::collections::HashMap;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use curator_ingest::align::prepared::{
    Prepared, plot_wheel, serde_name, to_stored, wheel_from_store,
};
use curator_ingest::align::{AlignOptions, Alignment, FrameStatus};
use curator_ingest::journey;
use curator_schema::{Store, StoredAlignment};
use serde::Serialize;

/// Options of `curator align`.
#[derive(Debug, Clone)]
pub struct AlignArgs {
    pub journey: String,
    pub offset: Option<f64>,
    pub scale_to_length: bool,
    pub corridors: Option<PathBuf>,
    pub search_window_s: f64,
    pub max_gap_s: f64,
    pub json: bool,
    pub out: Option<PathBuf>,
    pub plot: Option<PathBuf>,
    /// Print no summary on stderr (the caller reports).
    pub quiet: bool,
}

/// Reads `corridors.csv` (`corridor,length_m`).
pub fn read_corridors_csv(path: &Path) -> Result<Vec<(String, f64)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, header))
            if header.trim().trim_start_matches('\u{feff}') == "corridor,length_m" => {}
        found => bail!(
            "{}:1: expected the header \"corridor,length_m\", found {:?}",
            path.display(),
            found.map_or("", |(_, l)| l)
        ),
    }
    let mut corridors = Vec::new();
    for (number, line) in lines {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let Some((corridor, length)) = line.split_once(',') else {
            bail!(
                "{}:{}: expected corridor,length_m, found {line:?}",
                path.display(),
                number + 1
            );
        };
        let length: f64 = length
            .trim()
            .parse()
            .ok()
            .filter(|l: &f64| l.is_finite() && *l > 0.0)
            .with_context(|| {
                format!(
                    "{}:{}: length_m {length:?} is not a positive number of metres",
                    path.display(),
                    number + 1
                )
            })?;
        corridors.push((corridor.trim().to_string(), length));
    }
    Ok(corridors)
}

pub async fn ingest_corridors(store: &Store, path: &Path) -> Result<ExitCode> {
    let corridors = read_corridors_csv(path)?;
    store.upsert_corridors(&corridors).await?;
    println!("corridors: {} written", corridors.len());
    Ok(ExitCode::SUCCESS)
}

#[derive(Debug, Serialize)]
struct JourneyRejection {
    path: String,
    reason: String,
}

#[derive(Debug, Default, Serialize)]
struct JourneyIngestSummary {
    added: usize,
    duplicates: usize,
    journeys: Vec<journey::JourneyOutcome>,
    rejected: Vec<JourneyRejection>,
}

/// `curator ingest journey DIR...`: each folder whole or not at all; a bad one is reported and
/// the others still go in.
pub async fn ingest_journeys(store: &Store, dirs: &[PathBuf], json: bool) -> Result<ExitCode> {
    let mut summary = JourneyIngestSummary::default();
    for dir in dirs {
        match journey::ingest_journey(store, dir).await {
            Ok(outcome) => {
                if outcome.added {
                    summary.added += 1;
                } else {
                    summary.duplicates += 1;
                }
                if !json {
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
                summary.journeys.push(outcome);
            }
            Err(journey::JourneyError::Store(error)) => {
                return Err(error).context("writing the journey to the store");
            }
            Err(error) => {
                if !json {
                    eprintln!("rejected {}: {error}", dir.display());
                }
                summary.rejected.push(JourneyRejection {
                    path: dir.display().to_string(),
                    reason: error.to_string(),
                });
            }
        }
    }
    if json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "journeys: {} added, {} already stored, {} rejected",
            summary.added,
            summary.duplicates,
            summary.rejected.len()
        );
    }
    Ok(crate::exit_for(summary.rejected.is_empty()))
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

/// Runs the alignment of one prepared journey with the command's options.
fn run_alignment(
    loaded: &Prepared,
    corridors: &HashMap<String, f64>,
    args: &AlignArgs,
) -> Result<Alignment> {
    let corridor_length_m = corridors.get(&loaded.corridor).copied();
    if args.scale_to_length && corridor_length_m.is_none() {
        bail!(
            "--scale-to-length needs the surveyed length of {}: give --corridors FILE (corridor,length_m) or run `curator ingest corridors`",
            loaded.corridor
        );
    }
    let options = AlignOptions {
        offset_override_s: args.offset,
        search_window_s: args.search_window_s,
        max_gap_s: args.max_gap_s,
        scale_to_length: args.scale_to_length,
    };
    Ok(loaded.align(corridor_length_m, &options)?)
}

async fn corridor_lengths(store: Option<&Store>, args: &AlignArgs) -> Result<HashMap<String, f64>> {
    let mut corridors = match store {
        Some(store) => store.corridors().await?,
        None => HashMap::new(),
    };
    if let Some(path) = &args.corridors {
        corridors.extend(read_corridors_csv(path)?);
    }
    Ok(corridors)
}

/// `curator align JOURNEY`: a stored journey's id (the result is stored too), or a folder.
pub async fn align(store_path: &Path, args: &AlignArgs) -> Result<ExitCode> {
    if args.journey == "all" && !Path::new("all").is_dir() {
        return align_all(store_path, args).await;
    }
    let stored_id: Option<i64> = args.journey.parse().ok();
    let folder = Path::new(&args.journey);
    if !folder.is_dir()
        && let Some(id) = stored_id
    {
        let store = crate::open(store_path, curator_schema::Access::Write).await?;
        if store.journey(id).await?.is_none() {
            bail!("no journey {id} in the store at {}", store_path.display());
        }
        let code = align_stored(&store, args).await;
        store.close().await;
        return code;
    }
    align_with(None, args).await
}

/// `curator align ID` on an open store (the result is stored).
pub async fn align_stored(store: &Store, args: &AlignArgs) -> Result<ExitCode> {
    align_with(Some(store), args).await
}

async fn align_with(open_store: Option<&Store>, args: &AlignArgs) -> Result<ExitCode> {
    let stored_id: Option<i64> = args.journey.parse().ok();
    let folder = Path::new(&args.journey);
    let (loaded, store) = if folder.is_dir() {
        let journey = journey::read_journey_folder(folder)?;
        let need_motion = args.offset.is_none()
            && journey.sync.is_empty()
            && journey.manifest.clock_offset_s.is_none();
        (Prepared::from_folder(journey, need_motion)?, None)
    } else if let (Some(id), Some(store)) = (stored_id, open_store) {
        let journey = store
            .journey(id)
            .await?
            .with_context(|| format!("no journey {id} in the store"))?;
        (Prepared::from_store(store, journey)?, Some(store))
    } else {
        bail!(
            "{}: neither a journey folder, nor the id of a stored journey, nor `all`",
            args.journey
        );
    };
    let corridors = corridor_lengths(store, args).await?;
    let alignment = run_alignment(&loaded, &corridors, args)
        .with_context(|| format!("aligning {}", args.journey))?;
    let stored = to_stored(&alignment);
    if let (Some(store), Some(id)) = (store, loaded.journey_id) {
        store.save_alignment(id, &stored).await?;
    }
    if let Some(plot) = &args.plot {
        let title = match loaded.journey_id {
            Some(id) => format!("{} journey {id}", loaded.corridor),
            None => format!("{} {}", loaded.corridor, args.journey),
        };
        let svg =
            curator_validate::journey_plot::render_svg(&title, &plot_wheel(&loaded.wheel), &stored);
        crate::write_atomically(plot, svg.as_bytes())?;
    }

    let mut out: Box<dyn Write> = match &args.out {
        Some(path) => Box::new(io::BufWriter::new(
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
        )),
        None => Box::new(io::BufWriter::new(io::stdout().lock())),
    };
    if args.json {
        let report = AlignReport {
            journey_id: loaded.journey_id,
            corridor: &loaded.corridor,
            video_start_unix_s: loaded.video_start_unix_s,
            start_rule: &loaded.start_rule,
            alignment: &alignment,
        };
        serde_json::to_writer(&mut out, &report)?;
        writeln!(out)?;
    } else {
        write_csv(&mut out, &alignment)?;
    }
    out.flush()?;
    if args.quiet {
        return Ok(ExitCode::SUCCESS);
    }
    eprintln!(
        "offset {:.3} s ({}, confidence {:.2}), drift {:.1} ppm, scale {:.4}; {} of {} frames placed; {} findings",
        alignment.offset_s,
        serde_name(&alignment.offset_source),
        alignment.confidence,
        alignment.drift_ppm,
        alignment.scale,
        alignment
            .frames
            .iter()
            .filter(|f| f.status == FrameStatus::Ok)
            .count(),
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

/// `curator align all`: every stored journey, each result stored; one that cannot be aligned
/// is reported and the others still are.
async fn align_all(store_path: &Path, args: &AlignArgs) -> Result<ExitCode> {
    let store = crate::open(store_path, curator_schema::Access::Write).await?;
    let corridors = corridor_lengths(Some(&store), args).await?;
    let started = std::time::Instant::now();
    let mut lines = Vec::new();
    for summary in store.list_journeys().await? {
        let id = summary.journey_id;
        let journey = store
            .journey(id)
            .await?
            .with_context(|| format!("journey {id} vanished while aligning"))?;
        let loaded = Prepared::from_store(&store, journey)?;
        let line = match run_alignment(&loaded, &corridors, args) {
            Ok(alignment) => {
                store.save_alignment(id, &to_stored(&alignment)).await?;
                AlignAllLine {
                    journey_id: id,
                    corridor: summary.corridor,
                    pass: summary.pass,
                    offset_s: Some(alignment.offset_s),
                    offset_source: Some(serde_name(&alignment.offset_source)),
                    confidence: Some(alignment.confidence),
                    frames: alignment.frames.len(),
                    placed: alignment
                        .frames
                        .iter()
                        .filter(|f| f.status == FrameStatus::Ok)
                        .count(),
                    findings: alignment.findings.len(),
                    error: None,
                }
            }
            Err(error) => AlignAllLine {
                journey_id: id,
                corridor: summary.corridor,
                pass: summary.pass,
                offset_s: None,
                offset_source: None,
                confidence: None,
                frames: summary.frame_count,
                placed: 0,
                findings: 0,
                error: Some(format!("{error:#}")),
            },
        };
        lines.push(line);
    }
    let elapsed = started.elapsed();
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
    store.close().await;
    Ok(crate::exit_for(failed == 0))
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

/// `curator journey list`.
pub async fn list(store: &Store, json: bool) -> Result<ExitCode> {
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

#[derive(Debug, Serialize)]
struct ShowReport<'a> {
    journey_id: i64,
    corridor: &'a str,
    pass: u32,
    device: &'a str,
    volunteer: &'a str,
    consent: Option<&'a str>,
    frames: usize,
    duration_s: f64,
    wheel_samples: usize,
    measured_length_m: Option<f64>,
    start_rule: &'a str,
    alignment: Option<&'a StoredAlignment>,
}

/// `curator journey show ID`: the journey, its alignment and findings, and the plot.
pub async fn show(store: &Store, id: i64, json: bool, plot: Option<&Path>) -> Result<ExitCode> {
    let journey = store
        .journey(id)
        .await?
        .with_context(|| format!("no journey {id} in the store"))?;
    let alignment = store.alignment(id).await?;
    let distances: Vec<f64> = journey.wheel_samples.iter().map(|s| s.distance_m).collect();
    let measured_length_m = match (distances.first(), distances.last()) {
        (Some(first), Some(last)) => Some(last - first),
        _ => None,
    };
    let duration_s = match (journey.frames.first(), journey.frames.last()) {
        (Some(first), Some(last)) => last.pts_s - first.pts_s,
        _ => 0.0,
    };
    if let Some(plot) = plot {
        let Some(alignment) = &alignment else {
            bail!("journey {id} is not aligned yet: run `curator align {id}` first");
        };
        let svg = curator_validate::journey_plot::render_svg(
            &format!(
                "{} pass {} (journey {id})",
                journey.fields.corridor, journey.fields.pass
            ),
            &plot_wheel(&wheel_from_store(store, &journey)?),
            alignment,
        );
        crate::write_atomically(plot, svg.as_bytes())?;
    }
    let report = ShowReport {
        journey_id: id,
        corridor: &journey.fields.corridor,
        pass: journey.fields.pass,
        device: &journey.fields.device,
        volunteer: &journey.fields.volunteer,
        consent: journey.fields.consent.as_deref(),
        frames: journey.frames.len(),
        duration_s,
        wheel_samples: journey.wheel_samples.len(),
        measured_length_m,
        start_rule: &journey.fields.start_rule,
        alignment: alignment.as_ref(),
    };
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
        report.consent.unwrap_or("none recorded")
    );
    println!(
        "  {} frames over {:.2} s; wheel log of {} samples, {:.2} m; start: {}",
        report.frames,
        duration_s,
        report.wheel_samples,
        measured_length_m.unwrap_or(0.0),
        report.start_rule
    );
    match &alignment {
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
