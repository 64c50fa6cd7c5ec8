//! `curator stats rsm`: the source's corridor summary (per corridor: passes, devices, length,
//! frames, duration) over the journeys in the store, and the published corridor table of
//! SPEC §3 to print beside it.
//!
//! A journey's length is what its wheel measured: the distance from the wheel log's first
//! sample to its last (so it needs no alignment); its duration is from its first frame's
//! presentation time to its last's. Every stored journey counts, whatever its review state.

use std::collections::BTreeMap;

use curator_schema::{Store, StoreError};
use serde::Serialize;

/// Mean, minimum and maximum of a figure over a corridor's journeys.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        Some(Self {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// One corridor's journeys in the store.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorridorStats {
    pub corridor: String,
    /// Journeys (passes) stored.
    pub passes: usize,
    /// Journeys per device, as declared.
    pub devices: BTreeMap<String, usize>,
    /// From the corridors catalogue, when it has the corridor.
    pub surveyed_length_m: Option<f64>,
    /// Wheel-measured length per journey; `None` when no journey has a wheel span.
    pub length_m: Option<Spread>,
    pub frames: Option<Spread>,
    pub frames_total: usize,
    pub duration_s: Option<Spread>,
    pub duration_total_s: f64,
}

/// The corridor summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RsmStats {
    pub corridors: Vec<CorridorStats>,
    pub journeys: usize,
    pub frames: usize,
    /// Sum of the journeys' wheel-measured lengths.
    pub length_total_m: f64,
    pub duration_total_s: f64,
    pub devices: BTreeMap<String, usize>,
    /// How length and duration are measured.
    pub rule: &'static str,
}

const RULE: &str = "every stored journey, whatever its review state; length: the wheel log's \
     distance from its first sample to its last; duration: first to last frame's presentation \
     time";

/// The corridor summary of every journey in the store.
pub async fn rsm_stats(store: &Store) -> Result<RsmStats, StoreError> {
    let surveyed = store.corridors().await?;
    #[derive(Default)]
    struct Acc {
        devices: BTreeMap<String, usize>,
        lengths: Vec<f64>,
        frames: Vec<f64>,
        durations: Vec<f64>,
    }
    let mut by_corridor: BTreeMap<String, Acc> = BTreeMap::new();
    for summary in store.list_journeys().await? {
        let Some(journey) = store.journey(summary.journey_id).await? else {
            continue;
        };
        let acc = by_corridor.entry(summary.corridor.clone()).or_default();
        *acc.devices.entry(summary.device.clone()).or_default() += 1;
        if let Some((_, metres)) = journey.wheel.span() {
            acc.lengths.push(metres);
        }
        acc.frames.push(journey.frames.len() as f64);
        let duration = match (journey.frames.first(), journey.frames.last()) {
            (Some(a), Some(b)) => b.pts_s - a.pts_s,
            _ => 0.0,
        };
        acc.durations.push(duration);
    }
    let mut corridors = Vec::new();
    let mut devices: BTreeMap<String, usize> = BTreeMap::new();
    for (corridor, acc) in by_corridor {
        for (device, n) in &acc.devices {
            *devices.entry(device.clone()).or_default() += n;
        }
        corridors.push(CorridorStats {
            surveyed_length_m: surveyed.get(&corridor).copied(),
            passes: acc.frames.len(),
            devices: acc.devices,
            length_m: Spread::of(&acc.lengths),
            frames: Spread::of(&acc.frames),
            frames_total: acc.frames.iter().sum::<f64>() as usize,
            duration_s: Spread::of(&acc.durations),
            duration_total_s: acc.durations.iter().sum(),
            corridor,
        });
    }
    Ok(RsmStats {
        journeys: corridors.iter().map(|c| c.passes).sum(),
        frames: corridors.iter().map(|c| c.frames_total).sum(),
        length_total_m: corridors
            .iter()
            .filter_map(|c| c.length_m.map(|l| l.mean * c.passes as f64))
            .sum(),
        duration_total_s: corridors.iter().map(|c| c.duration_total_s).sum(),
        devices,
        corridors,
        rule: RULE,
    })
}

/// One row of the published corridor table (SPEC §3): length and frames, average, minimum and
/// maximum over the corridor's passes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PublishedCorridor {
    pub corridor: &'static str,
    pub length_m: [f64; 3],
    pub frames: [f64; 3],
}

/// The published corridor table as SPEC §3 prints it: `[average, min, max]`.
pub const PUBLISHED_CORRIDORS: [PublishedCorridor; 6] = [
    PublishedCorridor {
        corridor: "C1",
        length_m: [57.9, 57.7, 58.7],
        frames: [2157.0, 1860.0, 2338.0],
    },
    PublishedCorridor {
        corridor: "C2",
        length_m: [31.0, 30.6, 31.5],
        frames: [909.0, 687.0, 1168.0],
    },
    PublishedCorridor {
        corridor: "C3",
        length_m: [52.7, 51.4, 53.3],
        frames: [1427.0, 1070.0, 1777.0],
    },
    PublishedCorridor {
        corridor: "C4",
        length_m: [49.3, 46.4, 56.2],
        frames: [1583.0, 1090.0, 2154.0],
    },
    PublishedCorridor {
        corridor: "C5",
        length_m: [54.3, 49.3, 58.4],
        frames: [1782.0, 1326.0, 1900.0],
    },
    PublishedCorridor {
        corridor: "C6",
        length_m: [55.9, 55.4, 56.4],
        frames: [1471.0, 1180.0, 1817.0],
    },
];

/// What SPEC says of the published table, and what it leaves out.
pub const PUBLISHED_SOURCE: &str = "SPEC §3's corridor table (length and frames per corridor, \
     average / min / max over its passes), which the issue calls the source's Table 6; SPEC does \
     not number it. SPEC §3's text gives 10 passes per corridor, 30 journeys per device in all \
     (LG Nexus 4 and Google Glass), 3.042 km and 90,302 frames; SPEC has no devices per \
     corridor and no durations, so those columns are not available to compare";

/// The published side of `--compare-published`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Published {
    pub source: &'static str,
    pub passes_per_corridor: usize,
    pub corridors: &'static [PublishedCorridor],
    pub journeys: usize,
    pub journeys_per_device: BTreeMap<&'static str, usize>,
    pub length_total_km: f64,
    pub frames: usize,
    /// Columns of the store's summary the published table has no figure for.
    pub not_available: [&'static str; 2],
    /// Where SPEC's figures disagree among themselves.
    pub note: &'static str,
}

pub fn published() -> Published {
    Published {
        source: PUBLISHED_SOURCE,
        passes_per_corridor: 10,
        corridors: &PUBLISHED_CORRIDORS,
        journeys: 60,
        journeys_per_device: [("LG Nexus 4", 30), ("Google Glass Explorer", 30)].into(),
        length_total_km: 3.042,
        frames: 90_302,
        not_available: ["devices per corridor", "duration"],
        note: "the table's averages times 10 passes give 93,290 frames and 3.011 km, not the \
               90,302 frames and 3.042 km of SPEC §3's text; both are printed as SPEC gives them",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_published_table_is_spec_s() {
        let c4 = PUBLISHED_CORRIDORS[3];
        assert_eq!(c4.corridor, "C4");
        assert_eq!(c4.length_m, [49.3, 46.4, 56.2]);
        assert_eq!(c4.frames, [1583.0, 1090.0, 2154.0]);
        // The averages times 10 passes do not make up SPEC §3's totals (93,290 frames and
        // 3.011 km against 90,302 and 3.042 km): the note says so rather than choosing.
        let frames: f64 = PUBLISHED_CORRIDORS.iter().map(|c| c.frames[0] * 10.0).sum();
        assert_eq!(frames, 93_290.0);
        assert!(published().note.contains("93,290"));
        assert_eq!(Spread::of(&[]), None);
        assert_eq!(
            Spread::of(&[1.0, 3.0]),
            Some(Spread {
                mean: 2.0,
                min: 1.0,
                max: 3.0
            })
        );
    }
}
