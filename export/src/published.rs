//! The baseline scores published with RSM and SHORT, as data, and `baselines.json`, which
//! attaches the ones that apply to a benchmark beside the scores curator computed itself.
//!
//! Every figure is copied as printed in the source (SPEC §7). A cell the source left empty
//! ("–") has no figure at all: it is not reported, which is not the same as zero.
//!
//! The figures are grouped in entries, one per source table (or section) and per part of it
//! that was measured on its own terms: a query group, a rendition. An entry carries its source,
//! the protocol as the source states it, the facts of that protocol a benchmark must share to
//! be compared with it ([`ProtocolKey`]), the rendition it was measured on, the benchmarks it
//! applies to, and notes for what the source leaves ambiguous. A figure attaches to a benchmark
//! only through an entry that names it; the tests check that every such benchmark has the
//! entry's protocol.

use curator_schema::{BenchmarkId, FirstRelease, QueryGroup, Rendition, TrainingSubset};
use serde::Serialize;

use crate::benchmarks::{Arrangement, ProtocolKey};
use crate::description::{Dataset, ExportRendition};

mod rsm;
mod short;

use rsm::{
    rsm_lsd_slam, rsm_random, rsm_table_8, rsm_table_9, rsm_table_11_lsd_slam,
    rsm_table_11_place_cells,
};
use short::{short_table_2, short_table_3, short_table_5};

/// One published table, or the part of it measured on one protocol and rendition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PublishedEntry {
    /// Where in the source the figures are printed: `Table 3`, `§4.7 text`, `Fig. 26`.
    pub source: &'static str,
    /// What the table reports, in a few words.
    pub title: &'static str,
    /// The protocol as the source states it.
    pub protocol: &'static str,
    pub dataset: Dataset,
    /// SHORT: the products whose model views were the database.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub products: Option<FirstRelease>,
    /// SHORT: the query group the figures are of.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub group: Option<QueryGroup>,
    pub arrangement: Arrangement,
    /// The size of the pictures the figures were measured on; `null` where the source does
    /// not state it or no picture is involved (a note says which).
    pub rendition: Option<Rendition>,
    /// The benchmarks whose protocol is the entry's; empty where curator has none yet.
    pub applies_to: Vec<BenchmarkId>,
    /// What the source leaves ambiguous, and how the figures were read.
    pub notes: Vec<&'static str>,
    pub figures: Vec<PublishedFigure>,
}

impl PublishedEntry {
    /// The facts of the source's protocol a benchmark must share to be compared with it.
    pub fn key(&self) -> ProtocolKey {
        ProtocolKey {
            dataset: self.dataset,
            products: self.products,
            group: self.group,
            // Every SHORT figure of the source was measured against all 36 views of each
            // product ("the database of 1,080 models"): TS1.
            subset: (self.dataset == Dataset::Short
                && self.arrangement != Arrangement::SplitByVolunteer)
                .then_some(TrainingSubset::Ts1),
            arrangement: self.arrangement,
        }
    }
}

/// One published figure, or one published statement (the RANDOM sanity check has no value).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PublishedFigure {
    pub method: &'static str,
    /// `mAP`, `accuracy`, `vote_accuracy`, `mean_abs_error_m`, `sigma_epsilon_m`,
    /// `plus_minus_m`, `std_abs_error_m`, `min_abs_error_m`, `max_abs_error_m`,
    /// `auc_percent_min`, `auc_percent_max`, `p_abs_error_le_x`, `percent_abs_error_below_x`
    /// or `sanity_check`.
    pub metric: &'static str,
    /// `percent`, `m` or `fraction`; absent for a statement without a value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<&'static str>,
    /// The variant of the method where the table has more than one (place cells).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variant: Option<&'static str>,
    /// The product of a per-product figure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub product: Option<&'static str>,
    /// The number of frames voted on, for a vote accuracy.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames: Option<u32>,
    /// The error bound x of a `p_abs_error_le_x` or `percent_abs_error_below_x` row, in
    /// metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_m: Option<f64>,
    /// A single figure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// The average of a figure given with its range (over products for SHORT, over
    /// Monte-Carlo runs for the RSM CDF table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub average: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// The spread printed beside a vote accuracy (the std across videos).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub std: Option<f64>,
    /// What the figure is read as, where the source does not define it exactly (the AP rule,
    /// the kind of accuracy, what σε spreads over).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reading: Option<&'static str>,
    /// Where the figure is printed, when not in the entry's own source (text beside a table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<&'static str>,
}

impl PublishedFigure {
    fn new(method: &'static str, metric: &'static str, unit: &'static str) -> Self {
        Self {
            method,
            metric,
            unit: Some(unit),
            variant: None,
            product: None,
            frames: None,
            x_m: None,
            value: None,
            average: None,
            min: None,
            max: None,
            std: None,
            reading: None,
            source: None,
            note: None,
        }
    }

    fn value(mut self, value: f64) -> Self {
        self.value = Some(value);
        self
    }

    /// Sets min, max and average from a `[min, max, average]` triple, the order the SHORT
    /// methods table prints them in.
    fn range(mut self, [min, max, average]: [f64; 3]) -> Self {
        self.min = Some(min);
        self.max = Some(max);
        self.average = Some(average);
        self
    }

    fn reading(mut self, reading: &'static str) -> Self {
        self.reading = Some(reading);
        self
    }

    fn note(mut self, note: &'static str) -> Self {
        self.note = Some(note);
        self
    }
}

// ---------------------------------------------------------------------------------------------
// Attaching

/// Every published entry of SPEC §7, in the order of the source: the SHORT tables, then the
/// RSM ones.
pub fn catalogue() -> Vec<PublishedEntry> {
    let mut entries: Vec<PublishedEntry> = QueryGroup::ALL.into_iter().map(short_table_2).collect();
    entries.push(short_table_3(false));
    entries.push(short_table_3(true));
    entries.push(short_table_5());
    entries.push(rsm_table_8());
    entries.push(rsm_lsd_slam());
    entries.push(rsm_table_9(false));
    entries.push(rsm_table_9(true));
    entries.push(rsm_table_11_place_cells());
    entries.push(rsm_table_11_lsd_slam());
    entries.push(rsm_random());
    entries
}

/// The published entries that apply to `benchmark`, in the order of the source; empty for a
/// benchmark whose protocol the source never ran.
pub fn published_for(benchmark: BenchmarkId) -> Vec<PublishedEntry> {
    catalogue()
        .into_iter()
        .filter(|e| e.applies_to.contains(&benchmark))
        .collect()
}

impl PublishedEntry {
    /// Whether the entry's figures were measured on the pictures of `rendition`: an entry of
    /// a stated size only on an export whose every picture is that size (LSD-SLAM's 1024×576
    /// figures only beside 1024×576 frames); an entry of no stated size on any.
    pub fn measured_on(&self, rendition: &ExportRendition) -> bool {
        match self.rendition {
            None => true,
            Some(size) => rendition.single() == Some(size),
        }
    }
}

/// The published entries that apply to an export of `benchmark` at `rendition`: those of
/// [`published_for`] measured on that rendition.
pub fn published_for_export(
    benchmark: BenchmarkId,
    rendition: &ExportRendition,
) -> Vec<PublishedEntry> {
    published_for(benchmark)
        .into_iter()
        .filter(|e| e.measured_on(rendition))
        .collect()
}

/// The entries that apply to `benchmark` but were measured on another rendition than
/// `rendition`, so that an export can say what it leaves out and why.
pub fn published_elsewhere(
    benchmark: BenchmarkId,
    rendition: &ExportRendition,
) -> Vec<PublishedEntry> {
    published_for(benchmark)
        .into_iter()
        .filter(|e| !e.measured_on(rendition))
        .collect()
}

/// How many published figures apply to an export of `benchmark` at `rendition`.
pub fn published_figure_count(benchmark: BenchmarkId, rendition: &ExportRendition) -> usize {
    published_for_export(benchmark, rendition)
        .iter()
        .map(|e| e.figures.len())
        .sum()
}

/// Why a benchmark has no published figures, for the note in `baselines.json` and the card;
/// `None` for a benchmark that has some.
pub fn missing_note(benchmark: BenchmarkId) -> Option<&'static str> {
    if !published_for(benchmark).is_empty() {
        return None;
    }
    Some(match benchmark {
        BenchmarkId::ShortGroup {
            products: FirstRelease::Short100,
            ..
        } => {
            "no published figure applies: the source never evaluated SHORT-100. Its SHORT \
             figures (Tables 2 and 3) rank the queries against \"the database of 1,080 \
             models\", the model views of the 30 SHORT-30 products, not against the model \
             views of all 100 products with 70 distractors; they attach to the short30 \
             benchmarks only"
        }
        BenchmarkId::ShortByVolunteer => {
            "no published figure applies: the published SHORT figures rank a whole query group \
             against the model views, not train/validation/test splits of the queries by \
             volunteer"
        }
        BenchmarkId::ShortSubset { .. } => {
            "no published figure applies: SPEC §7 holds no figure measured with the TS2 or TS3 \
             training subsets; Tables 2 and 3 were measured against all 36 views (TS1)"
        }
        BenchmarkId::RsmCrossDeviceFolds => {
            "no published figure applies: the source's cross-device figures (Table 11) pooled \
             queries of both devices against a database of one; they attach to \
             rsm-cross-device, not to device pairs"
        }
        BenchmarkId::RsmDbSize | BenchmarkId::RsmPathId => {
            "no published figure applies: SPEC §7 holds no figure of this protocol"
        }
        _ => "no published figure applies: the source did not evaluate this protocol",
    })
}

/// `baselines.json`: the published entries for `benchmark` and the scores curator computed,
/// kept apart, as pretty JSON with a trailing newline. A benchmark without published figures
/// carries a `note` saying why. `rendition` is the size of the export's own pictures, beside
/// the one each entry was measured on: only entries measured on it are listed, and
/// `other_renditions` names the ones left out for being measured on another.
pub fn baselines_json(
    benchmark: BenchmarkId,
    rendition: &ExportRendition,
    computed: &[serde_json::Value],
) -> String {
    #[derive(Serialize)]
    struct Elsewhere {
        source: &'static str,
        title: &'static str,
        rendition: Option<Rendition>,
        figures: usize,
    }
    #[derive(Serialize)]
    struct Baselines<'a> {
        benchmark: BenchmarkId,
        rendition: String,
        rendition_sizes: &'a [Rendition],
        #[serde(skip_serializing_if = "Option::is_none")]
        note: Option<&'static str>,
        published: Vec<PublishedEntry>,
        #[serde(skip_serializing_if = "Vec::is_empty")]
        other_renditions: Vec<Elsewhere>,
        computed: &'a [serde_json::Value],
    }
    let baselines = Baselines {
        benchmark,
        rendition: rendition.asked.clone(),
        rendition_sizes: &rendition.sizes,
        note: missing_note(benchmark),
        published: published_for_export(benchmark, rendition),
        other_renditions: published_elsewhere(benchmark, rendition)
            .into_iter()
            .map(|e| Elsewhere {
                source: e.source,
                title: e.title,
                rendition: e.rendition,
                figures: e.figures.len(),
            })
            .collect(),
        computed,
    };
    let mut text = serde_json::to_string_pretty(&baselines).expect("baselines serialise to JSON");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests;
