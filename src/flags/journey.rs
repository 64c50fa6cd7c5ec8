//! Flags of the RSM journey commands: `align` and `journey list|show`.

use std::path::PathBuf;

use clap::{Args, Subcommand};

// The help of `curator align` is the doc comment of its variant in `Command`.
#[derive(Debug, Args)]
pub struct AlignArgs {
    pub journey: String,
    /// Use exactly this offset (phone clock minus wheel clock, seconds): wheel-clock time of
    /// frame i = the container's start time + pts_i − S.
    #[arg(long, allow_hyphen_values = true)]
    pub offset: Option<f64>,
    /// Rescale distances to the corridor's surveyed length (from the corridors catalogue).
    #[arg(long)]
    pub scale_to_length: bool,
    /// A corridors catalogue (corridor,length_m), added to the store's.
    #[arg(long)]
    pub corridors: Option<PathBuf>,
    /// Half-width of the window searched when estimating the offset, seconds.
    #[arg(long, default_value_t = 5.0)]
    pub search_window: f64,
    /// Longest gap between wheel samples still interpolated across, seconds.
    #[arg(long, default_value_t = 1.0)]
    pub max_gap: f64,
    #[arg(long)]
    pub json: bool,
    /// Write the CSV or JSON here instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also draw the alignment plot (SVG) here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
pub enum JourneyCommand {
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
