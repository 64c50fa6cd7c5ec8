//! Flags of `curator submit`.

use std::path::PathBuf;

use clap::{Args, Subcommand};

/// Bytes sent per upload request unless `--chunk-size` says otherwise.
const DEFAULT_CHUNK_BYTES: u64 = 8 * 1024 * 1024;

#[derive(Debug, Subcommand)]
pub enum SubmitCommand {
    /// An RSM journey folder: journey.toml, wheel.csv, and video.mp4 (or frames.csv with
    /// frames/), sent with paths relative to the folder.
    Journey {
        dir: PathBuf,
        #[command(flatten)]
        options: SubmitOptions,
    },
    /// SHORT queries: ROOT/<volunteer>/volunteer.toml and
    /// ROOT/<volunteer>/<sighted|blindfolded>/prdNNN/<photo or video>.
    Queries {
        root: PathBuf,
        #[command(flatten)]
        options: SubmitOptions,
    },
    /// SHORT model views: ROOT/prdNNN/prdNNN_eE_rRR.jpg with prdNNN_eE_rRR_mask.png beside.
    Models {
        root: PathBuf,
        #[command(flatten)]
        options: SubmitOptions,
    },
}

#[derive(Debug, Args)]
pub struct SubmitOptions {
    /// The curation service, e.g. https://curator.example.org (the token comes from the
    /// CURATOR_TOKEN environment variable).
    #[arg(long, env = "CURATOR_SERVER")]
    pub server: String,
    /// Bytes sent per upload request.
    #[arg(long, value_name = "BYTES", default_value_t = DEFAULT_CHUNK_BYTES,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub chunk_size: u64,
    /// Print the service's answer and the upload figures as one JSON object.
    #[arg(long)]
    pub json: bool,
}
