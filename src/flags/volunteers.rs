//! `curator invite`, `curator consent` and `curator volunteer`: invitations to join, the
//! versioned consent forms, and withdrawals of consent.

use std::path::PathBuf;

use clap::Subcommand;
use curator_schema::Dataset;

#[derive(Debug, Subcommand)]
pub enum InviteCommand {
    /// Make an invitation to join a dataset as a volunteer. Its link, /join/<code>, is printed
    /// once, alone on the last line; only the code's hash is stored.
    Create {
        /// The dataset the volunteers join: short or rsm.
        #[arg(long)]
        dataset: Dataset,
        /// How many volunteers may join with it.
        #[arg(long, default_value_t = 1)]
        uses: u64,
        /// How long it stays open: a whole number and m, h or d (7d, 12h, 30m).
        #[arg(long, default_value = "7d")]
        expires: String,
        /// The service's address, printed before the link's path (http://host:port).
        #[arg(long)]
        base_url: Option<String>,
        /// Who makes it (default: $USER).
        #[arg(long)]
        by: Option<String>,
        /// Print one JSON object (the link included).
        #[arg(long)]
        json: bool,
    },
    /// Every invitation with its dataset, uses and state (never its code).
    List {
        #[arg(long)]
        json: bool,
    },
    /// Revoke an invitation: its link admits no one from then on.
    Revoke { id: i64 },
}

#[derive(Debug, Subcommand)]
pub enum ConsentCommand {
    /// Add a version of a dataset's consent form (Markdown); from then on the join page shows
    /// it. A version never changes: new text takes a new version.
    Add {
        #[arg(long)]
        dataset: Dataset,
        /// The form's version, like short-consent-v3.
        #[arg(long)]
        version: String,
        /// Who adds it (default: $USER).
        #[arg(long)]
        by: Option<String>,
        /// The form, a Markdown file.
        form: PathBuf,
    },
    /// The consent forms with their SHA-256, oldest first.
    List {
        #[arg(long)]
        dataset: Option<Dataset>,
        #[arg(long)]
        json: bool,
    },
    /// A volunteer's consent records (form, time, channel) and withdrawal.
    Show {
        volunteer: String,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Subcommand)]
pub enum VolunteerCommand {
    /// Record that a volunteer withdrew their consent (acting on their request): no new
    /// release holds their records, exports of earlier releases leave them out, and their
    /// pending contributions are rejected. Nothing is deleted, and it cannot be undone.
    Withdraw {
        /// The volunteer's pseudonym.
        volunteer: String,
        /// What they asked, or how (kept with the withdrawal).
        #[arg(long)]
        reason: Option<String>,
        /// Who records it (default: $USER).
        #[arg(long)]
        by: Option<String>,
    },
}
