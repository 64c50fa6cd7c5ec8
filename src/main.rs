//! The `curator` command line: parse arguments, resolve settings, call the libraries, print.

use std::io::{self, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use curator_ingest::{IngestOptions, IngestSummary, InspectReport, TreeKind};
use curator_schema::{Access, Store};

mod demo;
mod evaluate;
mod journeys;
mod progress;
mod release;
mod serve;
mod submit;
mod validate;

/// Exit status when a run finished but rejected some input.
pub(crate) const EXIT_REJECTED: u8 = 3;

#[derive(Debug, Parser)]
#[command(
    name = "curator",
    version,
    about = "Dataset toolkit and curation service for the RSM and SHORT benchmarks"
)]
struct Cli {
    #[command(flatten)]
    global: Global,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Args)]
struct Global {
    /// The store folder: curator.db and the blob folder.
    #[arg(
        long,
        global = true,
        env = "CURATOR_STORE",
        default_value = "./curator-store"
    )]
    store: PathBuf,
    /// Reader threads (default: one per core).
    #[arg(long, global = true)]
    jobs: Option<usize>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Create a store (or upgrade an existing store's schema).
    Init,
    /// Print what curator reads from files: hash, type, pixel size, camera, capture time, GPS.
    Inspect {
        /// Print one JSON object per file per line.
        #[arg(long)]
        json: bool,
        /// Descend into folders (files in name order).
        #[arg(short, long)]
        recursive: bool,
        /// For videos, list every frame's presentation time (`video.frames_pts_s`).
        #[arg(long)]
        frames: bool,
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Add files to the store.
    #[command(subcommand)]
    Ingest(IngestCommand),
    /// List what is stored.
    #[command(subcommand)]
    List(ListCommand),
    /// Align a journey's frames to its wheel log: a stored journey's id, a journey folder, or
    /// `all` (every stored journey).
    ///
    /// Prints `index,pts_s,t_wheel_unix_s,position_m,uncertainty_m,status` as CSV (or one JSON
    /// report with --json). The clock offset comes from --offset, else the journey's sync
    /// events, else its clock_offset_s, else it is estimated from the video's motion.
    Align {
        journey: String,
        /// Use exactly this offset (phone clock minus wheel clock, seconds): wheel-clock time of
        /// frame i = the container's start time + pts_i − S.
        #[arg(long, allow_hyphen_values = true)]
        offset: Option<f64>,
        /// Rescale distances to the corridor's surveyed length (from the corridors catalogue).
        #[arg(long)]
        scale_to_length: bool,
        /// A corridors catalogue (corridor,length_m), added to the store's.
        #[arg(long)]
        corridors: Option<PathBuf>,
        /// Half-width of the window searched when estimating the offset, seconds.
        #[arg(long, default_value_t = 5.0)]
        search_window: f64,
        /// Longest gap between wheel samples still interpolated across, seconds.
        #[arg(long, default_value_t = 1.0)]
        max_gap: f64,
        #[arg(long)]
        json: bool,
        /// Write the CSV or JSON here instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also draw the alignment plot (SVG) here.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Stored RSM journeys.
    #[command(subcommand)]
    Journey(JourneyCommand),
    /// Check what is stored: SHORT coverage, views, masks, duplicates and queries.
    Validate {
        /// Explain a finding code and exit.
        #[arg(long, value_name = "CODE")]
        explain: Option<String>,
        #[command(subcommand)]
        what: Option<ValidateCommand>,
    },
    /// Figures of what is stored, in the shape of the published tables.
    #[command(subcommand)]
    Stats(StatsCommand),
    /// Review contributions: list them, accept or reject them.
    #[command(subcommand)]
    Review(release::ReviewCommand),
    /// Releases: create (immutable), list, show, diff.
    #[command(subcommand)]
    Release(release::ReleaseCommand),
    /// Write a benchmark's splits of a release to a folder, with files, ground truth,
    /// documentation, published baselines and checksums.
    Export(release::ExportArgs),
    /// The benchmarks curator can export, with their protocols.
    Benchmarks,
    /// Score a method's predictions against an export's ground truth with the pinned metrics
    /// (SPEC §6), per fold, per corridor or group, and pooled.
    Evaluate(evaluate::EvaluateArgs),
    /// Run a reference method (random or appearance) on every fold of a release's benchmark,
    /// score it, and keep the scores for the release's exports.
    Baseline(evaluate::BaselineArgs),
    /// Access tokens for the curation service: create, list, revoke.
    #[command(subcommand)]
    Token(TokenCommand),
    /// Run the curation service (HTTP API, tus uploads and review pages) over the store. The
    /// service is the store's writer while it runs: stop it before writing with other commands.
    Serve(serve::ServeArgs),
    /// Re-check an export folder against its SHA256SUMS.
    Verify {
        dir: PathBuf,
        /// Print the report as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Send a contribution to the curation service: upload what it lacks (resuming unfinished
    /// uploads), then show each file's verdict. The token comes from CURATOR_TOKEN.
    #[command(subcommand)]
    Submit(submit::SubmitCommand),
    /// Build a sample store from the files shipped in the repository and show what happened.
    Demo {
        /// Where the sample files are (default: the `sample/` folder of this checkout).
        #[arg(long)]
        sample: Option<PathBuf>,
    },
}

#[derive(Debug, Subcommand)]
enum IngestCommand {
    /// The SHORT product catalogue: products.csv with product_id,name,first_release.
    Products {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// SHORT model views: DIR/prdNNN/prdNNN_eE_rRR.jpg with prdNNN_eE_rRR_mask.png beside.
    Models {
        dir: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// SHORT queries: DIR/<volunteer>/<sighted|blindfolded>/prdNNN/<photo or video>.
    Queries {
        dir: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// RSM corridors catalogue: corridors.csv with corridor,length_m (surveyed lengths).
    Corridors { file: PathBuf },
    /// RSM journey folders: journey.toml, video.mp4 (or frames/ with frames.csv), wheel.csv.
    Journey {
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Subcommand)]
enum TokenCommand {
    /// Make a token. It is printed once, alone on the last line; only its hash is stored.
    Create {
        /// volunteer (sends and sees their own contributions) or maintainer (reviews, releases).
        #[arg(long)]
        role: String,
        /// A unique name; for a volunteer, the pseudonym their contributions are recorded under.
        #[arg(long)]
        name: String,
    },
    /// Every token's name, role and state (never the tokens themselves).
    List {
        #[arg(long)]
        json: bool,
    },
    /// Revoke a token: it never authenticates again.
    Revoke { name: String },
}

#[derive(Debug, Subcommand)]
enum JourneyCommand {
    /// Every stored journey with its alignment state.
    List {
        #[arg(long)]
        json: bool,
    },
    /// One journey: its facts, alignment, findings, and optionally the alignment plot.
    Show {
        id: i64,
        #[arg(long)]
        json: bool,
        /// Draw the alignment plot (SVG) here.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
}

#[derive(Debug, Subcommand)]
enum ValidateCommand {
    /// SHORT: every product's 3 × 12 grid of model views, view and mask soundness, exact and
    /// perceptual duplicates (views against views and against queries), and the query checks.
    /// Exits 3 when a finding blocks a release.
    Short {
        #[arg(long)]
        json: bool,
        /// Draw the coverage picture (SVG) here.
        #[arg(long)]
        picture: Option<PathBuf>,
        #[command(flatten)]
        checks: validate::CheckOptions,
    },
}

#[derive(Debug, Subcommand)]
enum StatsCommand {
    /// SHORT queries per group (ST-SG, VF-SG, ST-BF, VF-BF, all): images, and per product
    /// min / max / mean over the SHORT-30 products, as in SPEC §2.
    Short {
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Subcommand)]
enum ListCommand {
    /// Every stored record with its metadata and dataset role.
    Assets {
        /// One JSON object per line (the default prints a table).
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Command::Serve(args) = &cli.command {
        let served = serve::prepare(args).and_then(|config| {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .build()
                .context("starting the async runtime")?;
            runtime.block_on(serve::run(&cli.global.store, config))
        });
        return served.unwrap_or_else(|error| {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        });
    }
    progress::init_logging();
    match run(cli) {
        Ok(code) => code,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    let jobs = cli
        .global
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()))
        .max(1);
    if let Command::Inspect {
        json,
        recursive,
        frames,
        files,
    } = &cli.command
    {
        let files = if *recursive {
            expand_folders(files)
        } else {
            files.clone()
        };
        let options = curator_ingest::InspectOptions { frames: *frames };
        return inspect(&files, *json, options, jobs);
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(run_async(cli, jobs))
}

async fn run_async(cli: Cli, jobs: usize) -> Result<ExitCode> {
    let store_path = &cli.global.store;
    match cli.command {
        Command::Inspect { .. } => unreachable!("handled without a runtime"),
        Command::Review(command) => release::review(store_path, command).await,
        Command::Release(command) => release::release(store_path, command, jobs).await,
        Command::Export(args) => release::export(store_path, args, jobs).await,
        Command::Benchmarks => Ok(release::list_benchmarks()),
        Command::Evaluate(args) => tokio::task::block_in_place(|| evaluate::run_evaluate(&args)),
        Command::Baseline(args) => evaluate::run_baseline_command(store_path, &args, jobs).await,
        Command::Verify { dir, json } => release::verify(&dir, json),
        Command::Token(command) => token(store_path, command).await,
        Command::Submit(command) => submit::run(command, jobs).await,
        Command::Serve(_) => unreachable!("handled with its own runtime"),
        Command::Init => {
            let (store, created) = Store::init(store_path)
                .await
                .with_context(|| format!("creating the store at {}", store_path.display()))?;
            let version = store.schema_version().await?;
            println!(
                "{} store at {} (schema version {version})",
                if created { "created" } else { "opened" },
                store_path.display()
            );
            store.close().await;
            Ok(ExitCode::SUCCESS)
        }
        Command::Ingest(command) => {
            let store = open(store_path, Access::Write).await?;
            let code = ingest(&store, command, jobs).await;
            store.close().await;
            code
        }
        Command::List(ListCommand::Assets { json }) => {
            let store = open(store_path, Access::Read).await?;
            list_assets(&store, json).await?;
            store.close().await;
            Ok(ExitCode::SUCCESS)
        }
        Command::Demo { sample } => demo::run(store_path, sample.as_deref(), jobs).await,
        Command::Align {
            journey,
            offset,
            scale_to_length,
            corridors,
            search_window,
            max_gap,
            json,
            out,
            plot,
        } => {
            let args = journeys::AlignArgs {
                journey,
                offset,
                scale_to_length,
                corridors,
                search_window_s: search_window,
                max_gap_s: max_gap,
                json,
                out,
                plot,
                quiet: false,
            };
            journeys::align(store_path, &args).await
        }
        Command::Validate { explain, what } => match (explain, what) {
            (Some(code), _) => validate::explain(&code),
            (
                None,
                Some(ValidateCommand::Short {
                    json,
                    picture,
                    checks,
                }),
            ) => {
                let store = open(store_path, Access::Write).await?;
                let args = validate::ShortArgs {
                    json,
                    picture,
                    checks,
                    jobs,
                };
                let code = validate::short(&store, &args).await;
                store.close().await;
                code
            }
            (None, None) => {
                anyhow::bail!(
                    "say what to validate (`curator validate short`) or give --explain CODE"
                )
            }
        },
        Command::Stats(StatsCommand::Short { json }) => {
            let store = open(store_path, Access::Read).await?;
            let code = stats_short(&store, json).await;
            store.close().await;
            code
        }
        Command::Journey(command) => {
            let store = open(store_path, Access::Read).await?;
            let code = match command {
                JourneyCommand::List { json } => journeys::list(&store, json).await,
                JourneyCommand::Show { id, json, plot } => {
                    journeys::show(&store, id, json, plot.as_deref()).await
                }
            };
            store.close().await;
            code
        }
    }
}

async fn token(store_path: &Path, command: TokenCommand) -> Result<ExitCode> {
    match command {
        TokenCommand::Create { role, name } => {
            let role = curator_schema::Role::parse(&role)
                .with_context(|| format!("--role {role:?}: expected volunteer or maintainer"))?;
            let store = open(store_path, Access::Write).await?;
            let created = store.create_token(&name, role).await;
            store.close().await;
            let (token, info) = created?;
            println!(
                "created the {} token {:?} (id {}); it is shown once, below, and only its hash is kept:",
                info.role.as_str(),
                info.name,
                info.token_id
            );
            println!("{token}");
        }
        TokenCommand::List { json } => {
            let store = open(store_path, Access::Read).await?;
            let tokens = store.tokens().await;
            store.close().await;
            for t in tokens? {
                if json {
                    println!("{}", serde_json::to_string(&t)?);
                } else {
                    println!(
                        "{:>4}  {:<11} {:<24} {}",
                        t.token_id,
                        t.role.as_str(),
                        t.name,
                        if t.revoked_unix_ns.is_some() {
                            "revoked"
                        } else {
                            "live"
                        }
                    );
                }
            }
        }
        TokenCommand::Revoke { name } => {
            let store = open(store_path, Access::Write).await?;
            let revoked = store.revoke_token(&name).await;
            store.close().await;
            let info = revoked?;
            println!("revoked the {} token {:?}", info.role.as_str(), info.name);
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Writes a file whole or not at all: a temporary file beside it, synced, then renamed.
pub(crate) fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let folder = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(folder)
        .with_context(|| format!("creating a temporary file in {}", folder.display()))?;
    file.write_all(bytes)
        .and_then(|()| file.as_file().sync_all())
        .with_context(|| format!("writing {}", path.display()))?;
    file.persist(path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

pub(crate) async fn open(path: &Path, access: Access) -> Result<Store> {
    Store::open(path, access)
        .await
        .with_context(|| format!("opening the store at {}", path.display()))
}

async fn ingest(store: &Store, command: IngestCommand, jobs: usize) -> Result<ExitCode> {
    let (kind, dir, json) = match command {
        IngestCommand::Products { file, json } => {
            let summary = curator_ingest::ingest_products(store, &file)
                .await
                .with_context(|| format!("ingesting the product catalogue {}", file.display()))?;
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                println!(
                    "products: {} added, {} updated, {} unchanged, {} rejected",
                    summary.added,
                    summary.updated,
                    summary.unchanged,
                    summary.rejected.len()
                );
                for rejection in &summary.rejected {
                    eprintln!(
                        "rejected {}:{}: {}",
                        rejection.path,
                        rejection.line.unwrap_or(0),
                        rejection.reason
                    );
                }
            }
            return Ok(exit_for(summary.rejected.is_empty()));
        }
        IngestCommand::Corridors { file } => {
            return journeys::ingest_corridors(store, &file).await;
        }
        IngestCommand::Journey { dirs, json } => {
            return journeys::ingest_journeys(store, &dirs, json).await;
        }
        IngestCommand::Models { dir, json } => (TreeKind::Models, dir, json),
        IngestCommand::Queries { dir, json } => (TreeKind::Queries, dir, json),
    };
    let summary = ingest_tree(store, kind, &dir, jobs).await?;
    if json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print_summary(&summary, kind);
    }
    Ok(exit_for(summary.rejected.is_empty()))
}

/// Ingests one tree with a progress bar on a terminal.
async fn ingest_tree(
    store: &Store,
    kind: TreeKind,
    dir: &Path,
    jobs: usize,
) -> Result<IngestSummary> {
    let options = IngestOptions {
        jobs,
        ..IngestOptions::default()
    };
    let bar = progress::Bar::new(match kind {
        TreeKind::Models => "model views",
        TreeKind::Queries => "queries",
    });
    curator_ingest::ingest_tree(store, kind, dir, &options, &bar)
        .await
        .with_context(|| format!("ingesting {}", dir.display()))
}

fn print_summary(summary: &IngestSummary, kind: TreeKind) {
    let what = match kind {
        TreeKind::Models => "model views and masks",
        TreeKind::Queries => "queries",
    };
    println!(
        "{what}: {} added, {} already stored, {} rejected ({} new blobs, {:.1} MB written)",
        summary.added,
        summary.duplicates,
        summary.rejected.len(),
        summary.blobs_written,
        summary.bytes_written as f64 / 1e6
    );
    if !summary.ignored.is_empty() {
        println!(
            "ignored {} files that are not contributions (hidden files, Thumbs.db)",
            summary.ignored.len()
        );
    }
    if summary.video_frames > 0 {
        println!(
            "extracted {} frames from query videos (the VF queries)",
            summary.video_frames
        );
    }
    for pending in &summary.videos_pending {
        eprintln!("frames pending for {}: {}", pending.path, pending.reason);
    }
    for rejection in &summary.rejected {
        eprintln!("rejected {}: {}", rejection.path, rejection.reason);
    }
}

pub(crate) fn exit_for(clean: bool) -> ExitCode {
    if clean {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_REJECTED)
    }
}

/// Replaces each folder by the files under it, in name order.
fn expand_folders(paths: &[PathBuf]) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for path in paths {
        if !path.is_dir() {
            files.push(path.clone());
            continue;
        }
        let mut stack = vec![path.clone()];
        let mut found = Vec::new();
        while let Some(folder) = stack.pop() {
            match std::fs::read_dir(&folder) {
                Ok(entries) => {
                    for entry in entries.flatten() {
                        let entry_path = entry.path();
                        if entry.file_type().is_ok_and(|t| t.is_dir()) {
                            stack.push(entry_path);
                        } else {
                            found.push(entry_path);
                        }
                    }
                }
                // Reported as an unreadable file by inspect itself.
                Err(_) => found.push(folder),
            }
        }
        found.sort();
        files.extend(found);
    }
    files
}

fn inspect(
    files: &[PathBuf],
    json: bool,
    options: curator_ingest::InspectOptions,
    jobs: usize,
) -> Result<ExitCode> {
    let stdout = io::stdout();
    let mut out = io::BufWriter::new(stdout.lock());
    let mut failed = false;
    let mut write_error = None;
    curator_ingest::inspect_files(files, jobs, options, |report| {
        if write_error.is_some() {
            return;
        }
        failed |= report.metadata.error.is_some();
        let written = if json {
            serde_json::to_writer(&mut out, &report)
                .map_err(io::Error::from)
                .and_then(|()| out.write_all(b"\n"))
        } else {
            write_inspect_text(&mut out, &report)
        };
        if let Err(error) = written {
            write_error = Some(error);
        }
    });
    if let Some(error) = write_error {
        // A closed pipe (`curator inspect … | head`) is the reader's choice, not a failure.
        if error.kind() != io::ErrorKind::BrokenPipe {
            return Err(error).context("writing the report");
        }
        return Ok(ExitCode::SUCCESS);
    }
    match out.flush() {
        Err(error) if error.kind() != io::ErrorKind::BrokenPipe => {
            return Err(error).context("writing the report");
        }
        _ => {}
    }
    Ok(exit_for(!failed))
}

fn write_inspect_text(out: &mut impl Write, report: &InspectReport) -> io::Result<()> {
    let m = &report.metadata;
    let text = |v: &Option<String>| v.clone().unwrap_or_else(|| "-".into());
    writeln!(out, "{}", report.path.display())?;
    if let Some(error) = &m.error {
        writeln!(out, "  error:        {error}")?;
    }
    writeln!(
        out,
        "  sha256:       {}",
        report.sha256.map_or_else(|| "-".into(), |s| s.to_hex())
    )?;
    writeln!(
        out,
        "  bytes:        {}",
        report.bytes.map_or_else(|| "-".into(), |b| b.to_string())
    )?;
    writeln!(out, "  type:         {}", text(&m.media_type))?;
    if let (Some(w), Some(h)) = (m.width, m.height) {
        writeln!(out, "  size:         {w}×{h}")?;
    }
    if let Some(o) = m.orientation {
        writeln!(out, "  orientation:  {o}")?;
    }
    if m.camera_make.is_some() || m.camera_model.is_some() {
        writeln!(
            out,
            "  camera:       {} / {}",
            text(&m.camera_make),
            text(&m.camera_model)
        )?;
    }
    if let Some(at) = &m.captured_at {
        let offset = m.captured_at_offset.as_deref().unwrap_or("");
        let utc = m
            .captured_at_utc
            .as_ref()
            .map(|u| format!(" ({u})"))
            .unwrap_or_default();
        writeln!(out, "  captured:     {at}{offset}{utc}")?;
    }
    if let (Some(lat), Some(lon)) = (m.gps_latitude, m.gps_longitude) {
        let alt = m
            .gps_altitude_m
            .map(|a| format!(", {a:.1} m"))
            .unwrap_or_default();
        writeln!(out, "  gps:          {lat:.6}, {lon:.6}{alt}")?;
    }
    if let Some(video) = &report.video {
        writeln!(
            out,
            "  video:        {} frames over {:.3} s ({}, timescale {}){}",
            video.frame_count,
            video.duration_s,
            video.codec.as_deref().unwrap_or("?"),
            video.timescale,
            video
                .rotation_deg
                .filter(|r| *r != 0)
                .map(|r| format!(", rotated {r}°"))
                .unwrap_or_default()
        )?;
        if let Some(created) = &video.creation_time {
            writeln!(out, "  created:      {created} (container creation_time)")?;
        }
        if let Some(frames) = &video.frames_pts_s {
            for (index, pts) in frames.iter().enumerate() {
                writeln!(out, "  frame {index:>6}: {pts:.6} s")?;
            }
        }
    }
    for warning in &m.warnings {
        writeln!(out, "  warning:      {warning}")?;
    }
    Ok(())
}

async fn stats_short(store: &Store, json: bool) -> Result<ExitCode> {
    let (counts, pending) = store.query_image_counts().await?;
    let catalogue = store.products().await?;
    // The query set covers the SHORT-30 products (SPEC §2); a catalogue without them falls back
    // to the products that have queries.
    let mut products: Vec<String> = catalogue
        .values()
        .filter(|p| p.first_release == curator_schema::FirstRelease::Short30)
        .map(|p| p.product_id.to_string())
        .collect();
    if products.is_empty() {
        products = counts.iter().map(|(p, _, _)| p.clone()).collect();
        products.dedup();
    }
    products.sort();
    products.dedup();
    let stats = curator_validate::short_stats::short_stats(&counts, &products, pending);
    if json {
        println!("{}", serde_json::to_string(&stats)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{:<6}  {:>9}  {:>8}  {:>8}  {:>9}   (per product, over {} products)",
        "group", "images", "min", "max", "mean", stats.products
    );
    let names = curator_schema::QueryGroup::ALL.map(|g| g.name());
    for group in names.iter().chain(&["all"]) {
        let g = &stats.groups[*group];
        println!(
            "{group:<6}  {:>9}  {:>8}  {:>8}  {:>9.2}",
            g.images, g.per_product_min, g.per_product_max, g.per_product_mean
        );
    }
    if stats.videos_pending_frames > 0 {
        println!(
            "note: {} query videos have their frames pending, so their VF images are not counted",
            stats.videos_pending_frames
        );
    }
    Ok(ExitCode::SUCCESS)
}

async fn list_assets(store: &Store, json: bool) -> Result<()> {
    let stdout = io::stdout();
    let mut out = io::BufWriter::new(stdout.lock());
    let mut after = 0;
    let mut result = Ok(());
    if !json {
        result = writeln!(
            out,
            "{:>6}  {:<11}  {:<7}  {:<10}  {:<9}  {:<64}  path",
            "id", "role", "product", "cell/group", "size", "sha256"
        );
    }
    while result.is_ok() {
        let page = store.list_assets(after, 1000).await?;
        let Some(last) = page.last() else { break };
        after = last.asset_id;
        for record in &page {
            result = if json {
                serde_json::to_writer(&mut out, record)
                    .map_err(io::Error::from)
                    .and_then(|()| out.write_all(b"\n"))
            } else {
                let cell = match (record.elevation_cm, record.rotation_deg, &record.group) {
                    (Some(e), Some(r), _) => format!("{e}cm/{r}°"),
                    (_, _, Some(group)) => group.to_string(),
                    _ => "-".into(),
                };
                let size = match (record.metadata.width, record.metadata.height) {
                    (Some(w), Some(h)) => format!("{w}×{h}"),
                    _ => "-".into(),
                };
                writeln!(
                    out,
                    "{:>6}  {:<11}  {:<7}  {:<10}  {:<9}  {}  {}",
                    record.asset_id,
                    record.role.as_str(),
                    record.product_id,
                    cell,
                    size,
                    record.sha256,
                    record.path
                )
            };
            if result.is_err() {
                break;
            }
        }
    }
    let result = result.and_then(|()| out.flush());
    match result {
        Err(error) if error.kind() != io::ErrorKind::BrokenPipe => {
            Err(error).context("writing the listing")
        }
        _ => Ok(()),
    }
}

/// Whether stderr is a terminal (progress bars only go there).
pub(crate) fn stderr_is_terminal() -> bool {
    io::stderr().is_terminal()
}
