//! Flags of the store commands: `ingest`, `list`, `stats` and `token`.

use std::path::PathBuf;

use clap::Subcommand;

#[derive(Debug, Subcommand)]
pub enum IngestCommand {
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
pub enum ListCommand {
    /// Every stored record with its metadata and dataset role.
    Assets {
        /// One JSON object per line (the default prints a table).
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Subcommand)]
pub enum StatsCommand {
    /// SHORT queries per group (ST-SG, VF-SG, ST-BF, VF-BF, all): images, and per product
    /// min / max / mean over the SHORT-30 products, as in SPEC §2.
    Short {
        #[arg(long)]
        json: bool,
    },
    /// RSM journeys per corridor: passes, devices, and the mean, minimum and maximum of the
    /// wheel-measured length, frames and duration, over every stored journey.
    Rsm {
        #[arg(long)]
        json: bool,
        /// Print the published corridor table (SPEC §3) beside the store's.
        #[arg(long)]
        compare_published: bool,
    },
}

#[derive(Debug, Subcommand)]
pub enum TokenCommand {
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
