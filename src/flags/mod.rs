//! The command line's definitions: every command, flag, default and help text (clap derive).
//! `main.rs` dispatches on them; the command modules take the parsed arguments. Users' scripts
//! rely on these names, so a rename here is a breaking change.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

pub mod evaluate;
pub mod journey;
pub mod release;
pub mod store;
pub mod submit;
pub mod validate;
pub mod volunteers;

#[derive(Debug, Parser)]
#[command(
    name = "curator",
    version,
    about = "Dataset toolkit and curation service for the RSM and SHORT benchmarks"
)]
pub struct Cli {
    #[command(flatten)]
    pub global: Global,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Args)]
pub struct Global {
    /// The store folder: curator.db and the blob folder.
    #[arg(
        long,
        global = true,
        env = "CURATOR_STORE",
        default_value = "./curator-store"
    )]
    pub store: PathBuf,
    /// Reader threads (default: one per core).
    #[arg(long, global = true)]
    pub jobs: Option<usize>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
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
    Ingest(store::IngestCommand),
    /// List what is stored.
    #[command(subcommand)]
    List(store::ListCommand),
    /// Align a journey's frames to its wheel log: a stored journey's id, a journey folder, or
    /// `all` (every stored journey).
    ///
    /// Prints `index,pts_s,t_wheel_unix_s,position_m,uncertainty_m,status` as CSV (or one JSON
    /// report with --json). The clock offset comes from --offset, else the journey's sync
    /// events, else its clock_offset_s, else it is estimated from the video's motion.
    Align(journey::AlignArgs),
    /// Stored RSM journeys.
    #[command(subcommand)]
    Journey(journey::JourneyCommand),
    /// Check what is stored: SHORT coverage, views, masks, duplicates and queries.
    Validate {
        /// Explain a finding code and exit.
        #[arg(long, value_name = "CODE")]
        explain: Option<String>,
        #[command(subcommand)]
        what: Option<validate::ValidateCommand>,
    },
    /// Figures of what is stored, in the shape of the published tables.
    #[command(subcommand)]
    Stats(store::StatsCommand),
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
    /// Invitations to join a dataset as a volunteer: create (prints the /join link), list,
    /// revoke.
    #[command(subcommand)]
    Invite(volunteers::InviteCommand),
    /// Consent forms: add a version, list them, show a volunteer's consent records.
    #[command(subcommand)]
    Consent(volunteers::ConsentCommand),
    /// Volunteers: record a withdrawal of consent on their request.
    #[command(subcommand)]
    Volunteer(volunteers::VolunteerCommand),
    /// Access tokens for the curation service: create, list, revoke (also while `serve` runs).
    #[command(subcommand)]
    Token(store::TokenCommand),
    /// The settings the store keeps for every command and the service that open it (the
    /// SHORT checks' view sizes, mask levels and thresholds): show, set, reset.
    #[command(subcommand)]
    Settings(validate::SettingsCommand),
    /// Run the curation service (HTTP API, tus uploads and review pages) over the store. The
    /// service is the store's writer while it runs: stop it before writing with other commands.
    Serve(crate::serve::ServeArgs),
    /// Check the store: the database's own integrity, every recorded blob present (with
    /// --blobs, hashed again), files no record names, and what unfinished runs left behind.
    /// Exits 3 when it finds something. With --repair, puts missing or damaged blobs back
    /// from --from (matched by content) and removes orphans and leftovers.
    Check {
        /// Hash every stored blob again (parallel, on --jobs threads).
        #[arg(long)]
        blobs: bool,
        /// Repair what can be repaired (needs the writer lock: stop `curator serve` first).
        #[arg(long)]
        repair: bool,
        /// A folder of original files to take missing or damaged blobs from.
        #[arg(long, requires = "repair")]
        from: Option<PathBuf>,
        /// Print the report as one JSON object.
        #[arg(long)]
        json: bool,
    },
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
