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

/// The settings of the SHORT checks, shared by `validate short`, `release create` and
/// `settings set`. Each one given overrides the store's own (`curator settings show`); those
/// not given are the store's, else the defaults.
#[derive(Debug, Clone, Default, Args)]
pub struct CheckOptions {
    /// An accepted model-view size, WIDTHxHEIGHT (repeatable; default 4928x3264 and 986x653).
    #[arg(long = "view-size", value_name = "WxH")]
    pub view_sizes: Vec<String>,
    /// Accepted mask grey levels, comma-separated (default 0,255).
    #[arg(long, value_name = "LEVELS")]
    pub mask_levels: Option<String>,
    /// Stills requested per volunteer, product and session (default 5).
    #[arg(long, value_name = "N")]
    pub min_stills: Option<usize>,
    /// Largest Hamming distance of difference hashes that counts as the same picture
    /// (default 6).
    #[arg(long, value_name = "BITS")]
    pub dhash_threshold: Option<u32>,
}

impl CheckOptions {
    /// The settings for the shipped sample, whose views are a tenth of the 986×653 rendition.
    pub fn sample() -> Self {
        Self {
            view_sizes: vec!["99x65".into()],
            ..Self::default()
        }
    }

    /// Whether any setting is given.
    pub fn any(&self) -> bool {
        !self.view_sizes.is_empty()
            || self.mask_levels.is_some()
            || self.min_stills.is_some()
            || self.dhash_threshold.is_some()
    }
}

/// `curator settings`: what the store keeps for every command and the service that open it.
#[derive(Debug, Subcommand)]
pub enum SettingsCommand {
    /// Print the settings in force: the store's own, else the defaults.
    Show {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Keep the given settings in the store; those not given stay as they are. `validate
    /// short`, `release create` and `serve` use them unless told otherwise.
    Set {
        #[command(flatten)]
        checks: CheckOptions,
    },
    /// Forget the store's settings: the defaults apply again.
    Reset,
}
