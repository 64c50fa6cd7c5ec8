//! Flags of `review`, `release` and `export`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use curator_schema::{BenchmarkId, Dataset, FrameRendition, StillRendition, ViewRendition};

#[derive(Debug, Subcommand)]
pub enum ReviewCommand {
    /// Contributions with their state, volunteer, consent and what they hold.
    List {
        /// Only those in this state: pending, accepted or rejected.
        #[arg(long)]
        state: Option<String>,
        /// One JSON object per line.
        #[arg(long)]
        json: bool,
    },
    /// Accept contributions: they may enter the next release (if their consent is recorded).
    Accept {
        #[arg(required = true)]
        ids: Vec<i64>,
        #[arg(long)]
        reason: Option<String>,
        /// Accept the contribution without this file (its path, as `review list --json` and
        /// the review page show it); repeat for more. With one contribution id only.
        #[arg(long = "leave-out", value_name = "PATH")]
        leave_out: Vec<String>,
        /// Who decides (default: $USER).
        #[arg(long)]
        by: Option<String>,
    },
    /// Reject contributions, saying why: they enter no release.
    Reject {
        #[arg(required = true)]
        ids: Vec<i64>,
        #[arg(long, required = true)]
        reason: String,
        /// Who decides (default: $USER).
        #[arg(long)]
        by: Option<String>,
    },
}

#[derive(Debug, Subcommand)]
pub enum ReleaseCommand {
    /// Freeze the accepted, consented records of a dataset into a new, immutable release.
    Create(CreateArgs),
    /// Every release.
    List {
        /// One JSON object per line.
        #[arg(long)]
        json: bool,
    },
    /// One release: what it holds, its validation summary and contributions.
    Show {
        /// The release's name, like rsm-1.0.0.
        release: String,
        /// One JSON object: the release's facts and counts.
        #[arg(long)]
        json: bool,
    },
    /// What changed between two releases of a dataset: records, moved ground truth, counts,
    /// and which benchmarks' results are no longer comparable.
    Diff {
        from: String,
        to: String,
        /// One JSON object: records, ground_truth, counts, benchmarks, withdrawn, notes.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
pub struct CreateArgs {
    /// The dataset to release: rsm or short.
    #[arg(long)]
    pub dataset: Dataset,
    /// X.Y.Z.
    #[arg(long)]
    pub version: String,
    /// Release notes.
    #[arg(long)]
    pub notes: String,
    /// The licence the release is published under (text or SPDX id).
    #[arg(long)]
    pub license: Option<String>,
    /// How to cite the dataset.
    #[arg(long)]
    pub citation: Option<String>,
    /// Error codes allowed to remain (each names a finding code; several after one flag, or
    /// separated by commas).
    #[arg(long = "allow-findings", num_args = 1.., value_delimiter = ',')]
    pub allow_findings: Vec<String>,
    /// Who creates the release (default: $USER).
    #[arg(long)]
    pub by: Option<String>,
    /// SHORT: the settings of the checks, as `validate short` takes them.
    #[command(flatten)]
    pub checks: super::validate::CheckOptions,
    /// Print the created release as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// A TS3 elevation in cm: one of the rig's three.
fn ts3_elevation(text: &str) -> Result<u16, String> {
    text.parse::<u16>()
        .ok()
        .filter(|cm| curator_schema::Elevation::HEIGHTS_CM.contains(cm))
        .ok_or_else(|| format!("expected 17, 47 or 68 (cm), found {text:?}"))
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The release, like short-1.0.0 (see `curator release list`).
    pub release: String,
    /// The benchmark (see `curator benchmarks`).
    #[arg(long)]
    pub benchmark: BenchmarkId,
    /// The folder to create (it must not exist).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of seeded splits (short-by-volunteer, and the database passes of rsm-db-size).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The short30-<group>-ts3 benchmarks: the elevation of TS3's views, 17, 47 or 68 cm. The
    /// source says "the same elevation" without naming it; the default 47 is curator's choice.
    #[arg(long, value_name = "17|47|68", value_parser = ts3_elevation)]
    pub ts3_elevation: Option<u16>,
    /// Hard-link files that need no change instead of copying them. The export then shares
    /// those bytes with the store: never edit such an export in place.
    #[arg(long)]
    pub link: bool,
    /// Compute the reference baselines (random and appearance) on the export and put their
    /// scores in baselines.json beside the published ones; scores the store already has for
    /// this release and benchmark are reused (and are included even without this flag).
    #[arg(long)]
    pub with_baselines: bool,
    /// Keep the records of volunteers who withdrew their consent after the release (for the
    /// maintainers' own audits; never for publication). Without it they are left out.
    #[arg(long)]
    pub include_withdrawn: bool,
    /// RSM: the frames' size. 208x117 (the default) is the frames stored at ingest; native
    /// (each journey video's own size) or any WxH is decoded from the journey's stored video,
    /// once per video and size (kept in the store), with the same frames and indices. The
    /// published renditions: 1920x1080 1280x720 1024x576 640x360 416x234 208x117. A journey
    /// ingested as a frames folder has 208x117 only.
    #[arg(long, value_name = "WxH|native")]
    pub rendition: Option<FrameRendition>,
    /// SHORT: the model views' size: 986x653 (the default; larger views resized) or original
    /// (the stored originals, which must be at 4928x3264).
    #[arg(long, value_name = "986x653|original")]
    pub views: Option<ViewRendition>,
    /// SHORT: the query stills: as-captured (the default: each in its own format, HEIC
    /// included, with GPS, serial numbers and owner names removed in place) or jpeg (every
    /// still that is not a JPEG, such as an iPhone's HEIC, as a JPEG rendition: decoded,
    /// turned upright, encoded at quality 92, with no metadata).
    #[arg(long, value_name = "jpeg|as-captured")]
    pub stills: Option<StillRendition>,
    /// Print the export's summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}
