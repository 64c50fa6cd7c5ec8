//! Domain types of curator, the SQLite store and the content-addressed blob folder.
//!
//! This crate owns every SQL statement and the on-disk layout of a store. It depends on no
//! other crate of the workspace, and knows nothing of command lines or HTTP.

mod analysis;
mod blobs;
mod consent;
pub mod csv_lines;
pub mod durable;
pub mod heif;
mod invitations;
mod journeys;
pub mod jpeg;
pub mod layout;
pub mod media;
mod ownership;
pub mod random;
mod records;
mod review;
mod sessions;
mod settings;
mod sha256;
mod short;
mod store;
mod submissions;
pub mod svg;
mod tokens;
mod vocabulary;

pub use analysis::{AnalysisKind, BlobAnalysis, MaskStats};
pub use blobs::{BlobStore, Staged, StagingFile};
pub use consent::{
    ConsentChannel, ConsentError, ConsentForm, ConsentRecord, WITHDRAWN_REASON, WithdrawOutcome,
    Withdrawal, valid_version,
};
pub use invitations::{Enrolled, Enrolment, Invitation, InvitationError, InvitationState};
pub use journeys::{
    BlobRef, JourneyFields, JourneySummary, NewFrame, NewJourney, StoredAlignment, StoredFinding,
    StoredFrame, StoredJourney, StoredPosition, StoredWheelSample, WheelExtent,
};
pub use media::{MediaMetadata, is_still_image_type, is_video_type};
pub use ownership::BlobOwners;
pub use records::{
    AssetRecord, CatalogueChange, DeviceSource, NewAsset, Placement, Product, Volunteer,
};
pub use review::{
    BaselineResult, Contribution, ContributionCounts, ContributionKind, Decision, NewRelease,
    ReleaseRow, ReviewError, ReviewState,
};
pub use sessions::{Session, SessionLifetime, SessionRow};
pub use settings::StoredSetting;
pub use sha256::{Hasher, ParseSha256Error, Sha256};
pub use short::{
    AssetRole, Condition, Elevation, FirstRelease, ParseProductIdError, ParseQueryGroupError,
    ProductId, QueryGroup, Rotation,
};
pub use store::{Access, DATABASE_FILE, MIGRATOR, Store, StoreError};
pub use submissions::{NewSubmission, SubmissionRow, SubmittedFile};
pub use tokens::{Role, TOKEN_PREFIX, TokenError, TokenInfo, constant_time_eq};
pub use vocabulary::{
    BenchmarkId, DEFAULT_TS3_ELEVATION_CM, Dataset, DeviceSlug, FrameRendition,
    MAX_RENDITION_SIDE_PX, ParseDatasetError, ParseRenditionError, ParseStillRenditionError,
    Rendition, StillRendition, TrainingSubset, UnknownBenchmark, ViewRendition,
};
