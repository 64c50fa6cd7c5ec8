//! SHORT domain types: product ids, the model-view grid, query conditions and groups (SPEC §2).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A SHORT product id, `prd001` to `prd999` (the catalogue has `prd001`..`prd100`).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct ProductId(u16);

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected a product id like prd001, found {0:?}")]
pub struct ParseProductIdError(String);

impl ProductId {
    /// The product's number, 1 for `prd001`.
    pub fn number(self) -> u16 {
        self.0
    }

    pub fn new(number: u16) -> Option<Self> {
        (1..=999).contains(&number).then_some(Self(number))
    }
}

impl FromStr for ProductId {
    type Err = ParseProductIdError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let digits = text
            .strip_prefix("prd")
            .filter(|d| d.len() == 3 && d.bytes().all(|b| b.is_ascii_digit()));
        digits
            .and_then(|d| d.parse().ok())
            .and_then(Self::new)
            .ok_or_else(|| ParseProductIdError(text.chars().take(40).collect()))
    }
}

impl TryFrom<String> for ProductId {
    type Error = ParseProductIdError;
    fn try_from(text: String) -> Result<Self, Self::Error> {
        text.parse()
    }
}

impl From<ProductId> for String {
    fn from(id: ProductId) -> String {
        id.to_string()
    }
}

impl fmt::Display for ProductId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "prd{:03}", self.0)
    }
}

impl fmt::Debug for ProductId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ProductId({self})")
    }
}

/// The release a product first appeared in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum FirstRelease {
    #[serde(rename = "SHORT-30")]
    Short30,
    #[serde(rename = "SHORT-100")]
    Short100,
}

impl FirstRelease {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Short30 => "SHORT-30",
            Self::Short100 => "SHORT-100",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "SHORT-30" => Some(Self::Short30),
            "SHORT-100" => Some(Self::Short100),
            _ => None,
        }
    }

    /// `short30` or `short100`, as benchmark names spell the product set of a release: the
    /// products that first appeared in SHORT-30, or all products up to SHORT-100.
    pub fn slug(self) -> &'static str {
        match self {
            Self::Short30 => "short30",
            Self::Short100 => "short100",
        }
    }

    /// Whether a product that first appeared in `first` is in this release's product set.
    pub fn includes(self, first: FirstRelease) -> bool {
        match self {
            Self::Short30 => first == Self::Short30,
            Self::Short100 => true,
        }
    }
}

/// A SHORT query group (SPEC §2): stills or video frames, taken sighted or blindfolded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum QueryGroup {
    StSg,
    VfSg,
    StBf,
    VfBf,
}

/// A query group name other than `ST-SG`, `VF-SG`, `ST-BF` and `VF-BF`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected a query group, ST-SG, VF-SG, ST-BF or VF-BF, found {0:?}")]
pub struct ParseQueryGroupError(String);

impl QueryGroup {
    /// The four groups in the order SPEC §2 lists them.
    pub const ALL: [QueryGroup; 4] = [Self::StSg, Self::VfSg, Self::StBf, Self::VfBf];

    /// The published name: `ST-SG`, `VF-SG`, `ST-BF`, `VF-BF`.
    pub fn name(self) -> &'static str {
        match self {
            Self::StSg => "ST-SG",
            Self::VfSg => "VF-SG",
            Self::StBf => "ST-BF",
            Self::VfBf => "VF-BF",
        }
    }

    /// The benchmark-name form: `st-sg`, `vf-sg`, `st-bf`, `vf-bf`.
    pub fn slug(self) -> &'static str {
        match self {
            Self::StSg => "st-sg",
            Self::VfSg => "vf-sg",
            Self::StBf => "st-bf",
            Self::VfBf => "vf-bf",
        }
    }

    /// The group of a query: a still or a video, taken in `condition`.
    pub fn of(video: bool, condition: Condition) -> Self {
        match (video, condition) {
            (false, Condition::Sighted) => Self::StSg,
            (true, Condition::Sighted) => Self::VfSg,
            (false, Condition::Blindfolded) => Self::StBf,
            (true, Condition::Blindfolded) => Self::VfBf,
        }
    }

    /// Whether the group's queries are video frames (VF) rather than stills (ST).
    pub fn is_video(self) -> bool {
        matches!(self, Self::VfSg | Self::VfBf)
    }

    pub fn condition(self) -> Condition {
        match self {
            Self::StSg | Self::VfSg => Condition::Sighted,
            Self::StBf | Self::VfBf => Condition::Blindfolded,
        }
    }

    /// The group's position in SPEC order, for sorting.
    pub fn rank(self) -> usize {
        self as usize
    }
}

impl FromStr for QueryGroup {
    type Err = ParseQueryGroupError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|g| g.name() == text)
            .ok_or_else(|| ParseQueryGroupError(text.chars().take(40).collect()))
    }
}

impl fmt::Display for QueryGroup {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for QueryGroup {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for QueryGroup {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// One camera elevation of the model-view rig, as named in files (`e1`..`e3`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Elevation(u8);

impl Elevation {
    /// Camera heights above the object's base, in centimetres, for `e1`, `e2`, `e3`.
    pub const HEIGHTS_CM: [u16; 3] = [17, 47, 68];

    pub fn from_index(index: u8) -> Option<Self> {
        (1..=3).contains(&index).then_some(Self(index))
    }

    pub fn index(self) -> u8 {
        self.0
    }

    pub fn height_cm(self) -> u16 {
        Self::HEIGHTS_CM[usize::from(self.0 - 1)]
    }
}

/// One turntable rotation of the model-view rig, as named in files (`r00`..`r11`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Rotation(u8);

impl Rotation {
    pub fn from_index(index: u8) -> Option<Self> {
        (index <= 11).then_some(Self(index))
    }

    pub fn index(self) -> u8 {
        self.0
    }

    pub fn degrees(self) -> u16 {
        u16::from(self.0) * 30
    }
}

/// The session a query was taken in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Condition {
    Sighted,
    Blindfolded,
}

impl Condition {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Sighted => "sighted",
            Self::Blindfolded => "blindfolded",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "sighted" => Some(Self::Sighted),
            "blindfolded" => Some(Self::Blindfolded),
            _ => None,
        }
    }
}

/// What a stored file is in the dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssetRole {
    /// A studio view of a product at one elevation and rotation.
    ModelView,
    /// The binary object mask of one model view.
    ModelMask,
    /// A volunteer's still photo of a product (ST groups).
    QueryStill,
    /// A volunteer's video of a product, whose frames are the VF queries.
    QueryVideo,
}

impl AssetRole {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::ModelView => "model_view",
            Self::ModelMask => "model_mask",
            Self::QueryStill => "query_still",
            Self::QueryVideo => "query_video",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "model_view" => Some(Self::ModelView),
            "model_mask" => Some(Self::ModelMask),
            "query_still" => Some(Self::QueryStill),
            "query_video" => Some(Self::QueryVideo),
            _ => None,
        }
    }

    /// The query group (`ST-SG`, `VF-SG`, ...) for a query taken in `condition`.
    pub fn query_group(self, condition: Condition) -> Option<QueryGroup> {
        match self {
            Self::QueryStill => Some(QueryGroup::of(false, condition)),
            Self::QueryVideo => Some(QueryGroup::of(true, condition)),
            Self::ModelView | Self::ModelMask => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_ids_parse_strictly() {
        assert_eq!("prd001".parse::<ProductId>().unwrap().number(), 1);
        assert_eq!("prd100".parse::<ProductId>().unwrap().to_string(), "prd100");
        for bad in [
            "prd000", "prd1", "prd0001", "PRD001", "prd00a", "", "prd-01",
        ] {
            assert!(
                bad.parse::<ProductId>().is_err(),
                "{bad} should be rejected"
            );
        }
    }

    #[test]
    fn grid_geometry_follows_the_spec() {
        let heights: Vec<u16> = (1..=3)
            .map(|i| Elevation::from_index(i).unwrap().height_cm())
            .collect();
        assert_eq!(heights, [17, 47, 68]);
        assert_eq!(Rotation::from_index(11).unwrap().degrees(), 330);
        assert!(Rotation::from_index(12).is_none());
        assert!(Elevation::from_index(0).is_none());
        assert_eq!(
            AssetRole::QueryVideo
                .query_group(Condition::Blindfolded)
                .map(QueryGroup::name),
            Some("VF-BF")
        );
    }
}
