//! The words of the domain that more than one crate speaks, each declared once: the datasets,
//! the benchmark names and device slugs. Exports, diffs, pages and the command line parse and
//! print them through these types only, so two spellings of one fold cannot happen.
//!
//! The SHORT words that belong to the model-view grid and the queries (`QueryGroup`,
//! `Elevation`, `Condition`, `FirstRelease`) live in `short.rs` beside the rest of SPEC §2.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::short::{FirstRelease, QueryGroup};

/// The two datasets curator knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dataset {
    Rsm,
    Short,
}

/// A dataset name that is neither `rsm` nor `short`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected a dataset, rsm or short, found {0:?}")]
pub struct ParseDatasetError(String);

impl Dataset {
    /// Both datasets, in the order the documents list them.
    pub const ALL: [Dataset; 2] = [Dataset::Rsm, Dataset::Short];

    /// `rsm` or `short`, as release names and the command line spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Rsm => "rsm",
            Self::Short => "short",
        }
    }

    /// `RSM` or `SHORT`, as people write it.
    pub fn title(self) -> &'static str {
        match self {
            Self::Rsm => "RSM",
            Self::Short => "SHORT",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.as_str() == text)
    }
}

impl FromStr for Dataset {
    type Err = ParseDatasetError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::parse(text).ok_or_else(|| ParseDatasetError(text.chars().take(40).collect()))
    }
}

impl fmt::Display for Dataset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A named benchmark: which records of a release go on which side of which fold is decided
/// by its protocol (the `export` crate's `benchmarks` module); this is only its identity.
///
/// The names are `rsm-loo`, `rsm-cross-device`, `rsm-cross-device-folds`, `rsm-db-size`,
/// `rsm-path-id`, `short30-<group>` and `short100-<group>` for the four query groups
/// (`short30-st-sg`, …), `short30-<group>-ts1|ts2|ts3`, `short30-vf-vote` and
/// `short-by-volunteer`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BenchmarkId {
    /// Leave one journey out, the published RSM protocol.
    RsmLoo,
    /// Cross-device as the source ran it: the database from one device's passes of a
    /// corridor, queries from every remaining pass of both devices.
    RsmCrossDevice,
    /// Every ordered pair of devices of a corridor: the database every pass of one device,
    /// the queries every pass of the other (the arrangement `rsm-cross-device` had before).
    RsmCrossDeviceFolds,
    /// The number of database passes per corridor varied from 1 to 9, drawn by seed.
    RsmDbSize,
    /// Path identification: which corridor a query comes from, every corridor in the
    /// database.
    RsmPathId,
    /// One query group against the model views of a product set.
    ShortGroup {
        /// `Short30`: the 30 SHORT-30 products; `Short100`: all 100 products.
        products: FirstRelease,
        group: QueryGroup,
    },
    /// One query group against a training subset of the SHORT-30 model views.
    ShortSubset {
        group: QueryGroup,
        subset: TrainingSubset,
    },
    /// SHORT-30 videos classified by the majority vote of their first frames (Table 5).
    ShortVfVote,
    /// The queries split into train, validation and test by volunteer, with a seed.
    ShortByVolunteer,
}

/// The published training subsets of the model views (SPEC §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TrainingSubset {
    /// All 36 views.
    Ts1,
    /// 18 views: every 60° (even rotations) at the three elevations.
    Ts2,
    /// The 12 rotations at one elevation (47 cm unless the export asks for another).
    Ts3,
}

impl TrainingSubset {
    pub const ALL: [TrainingSubset; 3] = [Self::Ts1, Self::Ts2, Self::Ts3];

    /// `ts1`, `ts2`, `ts3`, as benchmark names spell it.
    pub fn slug(self) -> &'static str {
        match self {
            Self::Ts1 => "ts1",
            Self::Ts2 => "ts2",
            Self::Ts3 => "ts3",
        }
    }

    /// `TS1`, `TS2`, `TS3`, as the source writes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ts1 => "TS1",
            Self::Ts2 => "TS2",
            Self::Ts3 => "TS3",
        }
    }

    /// Whether the view at `elevation_cm` and `rotation_deg` is in the subset; `ts3_elevation_cm`
    /// is TS3's elevation.
    pub fn holds(self, elevation_cm: u16, rotation_deg: u16, ts3_elevation_cm: u16) -> bool {
        match self {
            Self::Ts1 => true,
            Self::Ts2 => (rotation_deg / 30).is_multiple_of(2),
            Self::Ts3 => elevation_cm == ts3_elevation_cm,
        }
    }
}

/// TS3's elevation unless an export asks for another: the source says "the same elevation"
/// without naming it; 47 cm (the middle one) is curator's choice.
pub const DEFAULT_TS3_ELEVATION_CM: u16 = 47;

/// A benchmark name curator does not know.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("no benchmark {name:?}; the benchmarks are: {known}")]
pub struct UnknownBenchmark {
    pub name: String,
    pub known: String,
}

impl BenchmarkId {
    /// Every benchmark, in the fixed order of `curator benchmarks` and of the diff's report.
    pub fn all() -> Vec<BenchmarkId> {
        let mut all = vec![
            Self::RsmLoo,
            Self::RsmCrossDevice,
            Self::RsmCrossDeviceFolds,
            Self::RsmDbSize,
            Self::RsmPathId,
        ];
        for products in [FirstRelease::Short30, FirstRelease::Short100] {
            for group in QueryGroup::ALL {
                all.push(Self::ShortGroup { products, group });
            }
        }
        for group in QueryGroup::ALL {
            for subset in TrainingSubset::ALL {
                all.push(Self::ShortSubset { group, subset });
            }
        }
        all.push(Self::ShortVfVote);
        all.push(Self::ShortByVolunteer);
        all
    }

    /// The benchmarks of one dataset, in the same order as [`BenchmarkId::all`].
    pub fn of(dataset: Dataset) -> Vec<BenchmarkId> {
        Self::all()
            .into_iter()
            .filter(|b| b.dataset() == dataset)
            .collect()
    }

    pub fn dataset(self) -> Dataset {
        match self {
            Self::RsmLoo
            | Self::RsmCrossDevice
            | Self::RsmCrossDeviceFolds
            | Self::RsmDbSize
            | Self::RsmPathId => Dataset::Rsm,
            Self::ShortGroup { .. }
            | Self::ShortSubset { .. }
            | Self::ShortVfVote
            | Self::ShortByVolunteer => Dataset::Short,
        }
    }

    /// Whether the benchmark's folds are drawn with a seed (the volunteer split, and the
    /// database passes of `rsm-db-size`).
    pub fn is_seeded(self) -> bool {
        matches!(self, Self::ShortByVolunteer | Self::RsmDbSize)
    }

    /// The names of every benchmark, comma-separated, for error messages.
    pub fn known() -> String {
        Self::all()
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl fmt::Display for BenchmarkId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::RsmLoo => f.write_str("rsm-loo"),
            Self::RsmCrossDevice => f.write_str("rsm-cross-device"),
            Self::RsmCrossDeviceFolds => f.write_str("rsm-cross-device-folds"),
            Self::RsmDbSize => f.write_str("rsm-db-size"),
            Self::RsmPathId => f.write_str("rsm-path-id"),
            Self::ShortGroup { products, group } => {
                write!(f, "{}-{}", products.slug(), group.slug())
            }
            Self::ShortSubset { group, subset } => write!(
                f,
                "{}-{}-{}",
                FirstRelease::Short30.slug(),
                group.slug(),
                subset.slug()
            ),
            Self::ShortVfVote => f.write_str("short30-vf-vote"),
            Self::ShortByVolunteer => f.write_str("short-by-volunteer"),
        }
    }
}

impl FromStr for BenchmarkId {
    type Err = UnknownBenchmark;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::all()
            .into_iter()
            .find(|b| b.to_string() == text)
            .ok_or_else(|| UnknownBenchmark {
                name: text.chars().take(60).collect(),
                known: Self::known(),
            })
    }
}

impl Serialize for BenchmarkId {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for BenchmarkId {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// A size pictures are published at: RSM frames, or SHORT model views (SPEC §7,
/// "Renditions"). Printed `208x117`, as the command line and the documents spell it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Rendition {
    pub width_px: u32,
    pub height_px: u32,
}

impl Rendition {
    pub const fn new(width_px: u32, height_px: u32) -> Self {
        Self {
            width_px,
            height_px,
        }
    }

    /// The published sizes of a dataset's pictures: RSM frames "from the native 1920×1080
    /// to the lightest 208×117", SHORT model views as 4928×3264 originals and 986×653.
    pub fn published(dataset: Dataset) -> &'static [Rendition] {
        const RSM: [Rendition; 6] = [
            Rendition::new(1920, 1080),
            Rendition::new(1280, 720),
            Rendition::new(1024, 576),
            Rendition::new(640, 360),
            Rendition::new(416, 234),
            Rendition::new(208, 117),
        ];
        const SHORT: [Rendition; 2] = [Rendition::new(4928, 3264), Rendition::new(986, 653)];
        match dataset {
            Dataset::Rsm => &RSM,
            Dataset::Short => &SHORT,
        }
    }
}

/// The largest side a rendition may have: well above the published 4928×3264 originals,
/// and small enough that a mistyped size cannot ask for gigabytes of frames.
pub const MAX_RENDITION_SIDE_PX: u32 = 8192;

/// A size that is not `WxH` with two whole numbers from 1 to [`MAX_RENDITION_SIDE_PX`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "expected a size WxH such as 1024x576 (width and height 1 to {MAX_RENDITION_SIDE_PX}){also}, found {found:?}"
)]
pub struct ParseRenditionError {
    found: String,
    /// The other words the flag takes, as `, or native`.
    also: &'static str,
}

impl Rendition {
    /// Parses `WxH`; `also` names the other words of the flag for the error message.
    fn parse_size(text: &str, also: &'static str) -> Result<Self, ParseRenditionError> {
        let error = || ParseRenditionError {
            found: text.chars().take(40).collect(),
            also,
        };
        let (width, height) = text.split_once('x').ok_or_else(error)?;
        let side = |t: &str| {
            t.parse::<u32>()
                .ok()
                .filter(|_| t.bytes().all(|b| b.is_ascii_digit()))
                .filter(|v| (1..=MAX_RENDITION_SIDE_PX).contains(v))
        };
        match (side(width), side(height)) {
            (Some(width_px), Some(height_px)) => Ok(Self::new(width_px, height_px)),
            _ => Err(error()),
        }
    }
}

impl FromStr for Rendition {
    type Err = ParseRenditionError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::parse_size(text, "")
    }
}

/// The frames an RSM export holds (`--rendition`): a size made from each journey's video, or
/// the video's own size. `208x117` is the size stored at ingest, which needs no video.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameRendition {
    Size(Rendition),
    /// The coded size of each journey's video (journeys may differ).
    Native,
}

impl FrameRendition {
    /// The size of the frames stored at ingest, and the default of an export.
    pub const STORED: FrameRendition = FrameRendition::Size(Rendition::new(208, 117));
}

impl Default for FrameRendition {
    fn default() -> Self {
        Self::STORED
    }
}

impl FromStr for FrameRendition {
    type Err = ParseRenditionError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        if text == "native" {
            return Ok(Self::Native);
        }
        Rendition::parse_size(text, ", or native").map(Self::Size)
    }
}

impl fmt::Display for FrameRendition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Size(size) => size.fmt(f),
            Self::Native => f.write_str("native"),
        }
    }
}

/// The model views a SHORT export holds (`--views`): the published 986×653 rendition (larger
/// views resized to it), or the originals as stored, which must be at the camera's 4928×3264.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum ViewRendition {
    #[default]
    Published,
    Original,
}

impl ViewRendition {
    /// The size of the views it holds.
    pub const fn size(self) -> Rendition {
        match self {
            Self::Published => Rendition::new(986, 653),
            Self::Original => Rendition::new(4928, 3264),
        }
    }
}

impl FromStr for ViewRendition {
    type Err = ParseRenditionError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "986x653" => Ok(Self::Published),
            "original" | "4928x3264" => Ok(Self::Original),
            _ => Err(ParseRenditionError {
                found: text.chars().take(40).collect(),
                also: ": 986x653 or original (4928x3264)",
            }),
        }
    }
}

impl fmt::Display for ViewRendition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Published => f.write_str("986x653"),
            Self::Original => f.write_str("original"),
        }
    }
}

/// The query stills a SHORT export holds (`--stills`): as captured (each in its own format,
/// HEIC included, stripped of private metadata in place), or every still that is not a JPEG
/// (HEIC, HEIF, AVIF, PNG) as a JPEG rendition, for protocols that read JPEG only.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum StillRendition {
    #[default]
    AsCaptured,
    Jpeg,
}

impl StillRendition {
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::AsCaptured => "as-captured",
            Self::Jpeg => "jpeg",
        }
    }
}

/// A `--stills` value that is neither `jpeg` nor `as-captured`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected jpeg or as-captured, found {0:?}")]
pub struct ParseStillRenditionError(String);

impl FromStr for StillRendition {
    type Err = ParseStillRenditionError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "as-captured" => Ok(Self::AsCaptured),
            "jpeg" => Ok(Self::Jpeg),
            _ => Err(ParseStillRenditionError(text.chars().take(40).collect())),
        }
    }
}

impl fmt::Display for StillRendition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for StillRendition {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.as_str())
    }
}

impl fmt::Display for Rendition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.width_px, self.height_px)
    }
}

impl Serialize for Rendition {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

/// The fold-name form of a recording device: lower case ASCII letters and digits, one `-` for
/// each run of anything else, `unknown` when nothing is left ("Google Glass (Explorer)" →
/// `google-glass-explorer`). Exports, `release diff` and the pages all name devices by it.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(transparent)]
pub struct DeviceSlug(String);

impl DeviceSlug {
    pub fn of(device: &str) -> Self {
        let mut slug = String::new();
        for c in device.trim().chars() {
            if c.is_ascii_alphanumeric() {
                slug.push(c.to_ascii_lowercase());
            } else if !slug.ends_with('-') {
                slug.push('-');
            }
        }
        let slug = slug.trim_matches('-');
        Self(if slug.is_empty() {
            "unknown".to_owned()
        } else {
            slug.to_owned()
        })
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for DeviceSlug {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_benchmark_name_parses_back_to_itself() {
        let all = BenchmarkId::all();
        assert_eq!(all.len(), 27);
        for id in &all {
            assert_eq!(id.to_string().parse::<BenchmarkId>().unwrap(), *id);
        }
        let names: Vec<String> = all.iter().map(ToString::to_string).collect();
        assert_eq!(
            names[..5],
            [
                "rsm-loo",
                "rsm-cross-device",
                "rsm-cross-device-folds",
                "rsm-db-size",
                "rsm-path-id"
            ]
        );
        assert_eq!(names[5], "short30-st-sg");
        assert_eq!(names[12], "short100-vf-bf");
        assert_eq!(names[13], "short30-st-sg-ts1");
        assert_eq!(names[18], "short30-vf-sg-ts3");
        assert_eq!(names[25], "short30-vf-vote");
        assert_eq!(names[26], "short-by-volunteer");
        let e = "short30-xx".parse::<BenchmarkId>().unwrap_err();
        assert!(e.to_string().contains("no benchmark \"short30-xx\""));
        assert!(
            e.to_string()
                .contains("rsm-loo, rsm-cross-device, rsm-cross-device-folds, rsm-db-size")
        );
    }

    #[test]
    fn benchmarks_belong_to_their_dataset() {
        assert_eq!(
            BenchmarkId::of(Dataset::Rsm),
            [
                BenchmarkId::RsmLoo,
                BenchmarkId::RsmCrossDevice,
                BenchmarkId::RsmCrossDeviceFolds,
                BenchmarkId::RsmDbSize,
                BenchmarkId::RsmPathId
            ]
        );
        assert_eq!(BenchmarkId::of(Dataset::Short).len(), 22);
        assert!(BenchmarkId::ShortByVolunteer.is_seeded());
        assert!(BenchmarkId::RsmDbSize.is_seeded());
        let ts2 = BenchmarkId::ShortSubset {
            group: QueryGroup::StBf,
            subset: TrainingSubset::Ts2,
        };
        assert_eq!(ts2.to_string(), "short30-st-bf-ts2");
        assert!(TrainingSubset::Ts2.holds(17, 60, 47) && !TrainingSubset::Ts2.holds(17, 30, 47));
        assert!(TrainingSubset::Ts3.holds(47, 30, 47) && !TrainingSubset::Ts3.holds(68, 0, 47));
        assert!(!BenchmarkId::RsmLoo.is_seeded());
        let json = serde_json::to_string(&BenchmarkId::RsmCrossDevice).unwrap();
        assert_eq!(json, "\"rsm-cross-device\"");
        let back: BenchmarkId = serde_json::from_str("\"short100-vf-sg\"").unwrap();
        assert_eq!(back.to_string(), "short100-vf-sg");
    }

    #[test]
    fn renditions_print_as_the_command_line_spells_them() {
        assert_eq!(Rendition::new(1024, 576).to_string(), "1024x576");
        let rsm = Rendition::published(Dataset::Rsm);
        assert_eq!(rsm.len(), 6);
        assert_eq!(rsm.first(), Some(&Rendition::new(1920, 1080)));
        assert_eq!(rsm.last(), Some(&Rendition::new(208, 117)));
        assert!(Rendition::published(Dataset::Short).contains(&Rendition::new(986, 653)));
        let json = serde_json::to_string(&Rendition::new(4928, 3264)).unwrap();
        assert_eq!(json, "\"4928x3264\"");
    }

    #[test]
    fn renditions_parse_strictly() {
        assert_eq!(
            "1024x576".parse::<Rendition>(),
            Ok(Rendition::new(1024, 576))
        );
        for bad in [
            "1024",
            "1024x",
            "x576",
            "0x576",
            "1024x576x1",
            "+1024x576",
            "99999x1",
        ] {
            assert!(bad.parse::<Rendition>().is_err(), "{bad}");
            assert!(bad.parse::<FrameRendition>().is_err(), "{bad}");
        }
        assert_eq!(
            "native".parse::<FrameRendition>(),
            Ok(FrameRendition::Native)
        );
        assert_eq!(FrameRendition::default().to_string(), "208x117");
        let error = "1024".parse::<FrameRendition>().unwrap_err().to_string();
        assert_eq!(
            error,
            "expected a size WxH such as 1024x576 (width and height 1 to 8192), or native, \
             found \"1024\""
        );
        assert_eq!(
            "original".parse::<ViewRendition>(),
            Ok(ViewRendition::Original)
        );
        assert_eq!(
            "986x653".parse::<ViewRendition>(),
            Ok(ViewRendition::Published)
        );
        assert!("640x480".parse::<ViewRendition>().is_err());
        assert_eq!("jpeg".parse::<StillRendition>(), Ok(StillRendition::Jpeg));
        assert_eq!(StillRendition::default().to_string(), "as-captured");
        assert!("JPEG".parse::<StillRendition>().is_err());
        assert_eq!(ViewRendition::Original.size(), Rendition::new(4928, 3264));
    }

    #[test]
    fn datasets_parse_strictly() {
        assert_eq!("rsm".parse::<Dataset>().unwrap(), Dataset::Rsm);
        assert_eq!(Dataset::Short.to_string(), "short");
        assert!("RSM".parse::<Dataset>().is_err());
    }

    #[test]
    fn device_slugs() {
        assert_eq!(DeviceSlug::of("nexus4").as_str(), "nexus4");
        assert_eq!(DeviceSlug::of("Google Glass").as_str(), "google-glass");
        assert_eq!(
            DeviceSlug::of("Google Glass (Explorer)").as_str(),
            "google-glass-explorer"
        );
        assert_eq!(DeviceSlug::of("  ").as_str(), "unknown");
        assert_eq!(DeviceSlug::of("Ünïcode").as_str(), "n-code");
    }
}
