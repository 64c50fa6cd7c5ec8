//! Flags of `curator validate` and the settings of the SHORT checks (shared with
//! `release create`).

use std::path::PathBuf;

use clap::{Args, Subcommand};

#[derive(Debug, Subcommand)]
pub enum ValidateCommand {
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
        checks: CheckOptions,
    },
}

/// The settings of the SHORT checks, shared by `validate short` and `release create`.
#[derive(Debug, Clone, Args)]
pub struct CheckOptions {
    /// An accepted model-view size, WIDTHxHEIGHT (repeatable; default 4928x3264 and 986x653).
    #[arg(long = "view-size")]
    pub view_sizes: Vec<String>,
    /// Accepted mask grey levels, comma-separated (default 0,255).
    #[arg(long)]
    pub mask_levels: Option<String>,
    /// Stills requested per volunteer, product and session.
    #[arg(long, default_value_t = 5)]
    pub min_stills: usize,
    /// Largest Hamming distance of difference hashes that counts as the same picture.
    #[arg(long, default_value_t = 6)]
    pub dhash_threshold: u32,
}

impl CheckOptions {
    /// The settings for the shipped sample, whose views are a tenth of the 986×653 rendition.
    pub fn sample() -> Self {
        Self {
            view_sizes: vec!["99x65".into()],
            mask_levels: None,
            min_stills: 5,
            dhash_threshold: 6,
        }
    }
}
