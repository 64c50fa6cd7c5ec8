//! `README.md` of an export: the dataset card a researcher reads first. It says what the data
//! is, how it was collected, what this export holds, the protocol and the metrics, the
//! licence and consent, the folder layout, the columns, and how to cite the release.
//!
//! Facts about the published collections come from the specification; figures about this
//! export come only from the description, so the card never claims more than the folder has.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::description::{ColumnType, Dataset, ExportDescription};
use crate::published::{missing_note, published_elsewhere, published_for_export};

/// The dataset card of the export `d`, in Markdown, ending with a newline.
pub fn dataset_card(d: &ExportDescription) -> String {
    let mut card = String::new();
    title(&mut card, d);
    what_it_is(&mut card, d.dataset);
    how_collected(&mut card, d.dataset);
    counts(&mut card, d);
    protocol(&mut card, d);
    licence_and_consent(&mut card, d);
    layout(&mut card, d);
    columns(&mut card, d);
    notes(&mut card, d);
    citation(&mut card, d);
    card
}

fn title(card: &mut String, d: &ExportDescription) {
    let _ = writeln!(
        card,
        "# {} {}: benchmark `{}`\n",
        d.dataset.title(),
        d.release,
        d.benchmark
    );
    let _ = writeln!(
        card,
        "Release `{}` (version {}), created {}, benchmark `{}`.",
        d.release, d.version, d.release_date, d.benchmark
    );
    if let Some(parent) = &d.parent {
        let _ = writeln!(card, "It follows release `{parent}`.");
    }
    card.push('\n');
}

fn what_it_is(card: &mut String, dataset: Dataset) {
    card.push_str("## What it is\n\n");
    card.push_str(match dataset {
        Dataset::Rsm => {
            "RSM is a dataset of *visual paths*: video of indoor journeys along the corridors \
             of one large building, each frame labelled with how far along the corridor (in \
             metres) the camera was when it was taken. Positions are one-dimensional: metres \
             from the corridor's start along the walked path.\n\n\
             The published collection has 6 corridors (C1–C6) with 10 passes each (60 \
             journeys), 3.042 km and 90,302 frames. 30 journeys were filmed on an LG Nexus 4 \
             phone (Android 4.4.2; 1280×720 or 1920×1080; about 24–30 fps, variable frame \
             rate) and 30 on Google Glass Explorer (1280×720, 30 fps). Published experiments \
             used frames downsampled to 208×117. This release's own figures are under \
             *This export*.\n\n"
        }
        Dataset::Short => {
            "SHORT (Small Hand-held Object Recognition Test) has grocery products photographed \
             on a turntable in a studio (the *model views*, used for training or as the \
             database) and the same products photographed and filmed by volunteers with their \
             own phones (the *queries*), some of them blindfolded, as a proxy for blind and \
             partially sighted users.\n\n\
             There are 100 products (`prd001` … `prd100`). The first release, SHORT-30, had \
             30 of them (acquired in summer 2013); SHORT-100 (June 2014) added 70 more. The \
             queries cover the 30 SHORT-30 products only; the other 70 appear only as model \
             views (distractors). This release's own figures are under *This export*.\n\n"
        }
    });
}

fn how_collected(card: &mut String, dataset: Dataset) {
    card.push_str("## How it was collected\n\n");
    card.push_str(match dataset {
        Dataset::Rsm => {
            "Volunteers walked each corridor filming with a phone or Google Glass while a \
             surveyor's wheel (10 cm precision, ±5 % error) was pushed alongside. The wheel's \
             encoder is wired to a Raspberry Pi whose clock is kept on network time (NTP); the \
             phone's clock is not the Pi's. Because the frame rate varies, each frame's own \
             presentation timestamp is placed on the wheel clock (video start + frame time − \
             clock offset, plus drift where two or more sync events allow fitting it), and the \
             distance at that time is interpolated linearly from the wheel log. A frame outside \
             the log's time range, or inside a gap in it, gets no position and a reason; it is \
             never extrapolated. Every aligned frame records the offset used, how it was found \
             and an uncertainty in metres.\n\n"
        }
        Dataset::Short => {
            "**Model views.** 36 per product: 3 camera elevations (17, 47 and 68 cm above the \
             object's base, camera 1 m from the object) × 12 turntable rotations 30° apart. \
             Nikon D7000 with an 18–105 mm lens; JPEG at 4928×3264 plus a 986×653 copy; a \
             chroma-key background (blue or green cloth, chosen per product colour); a binary \
             mask of the object for each view. Named training subsets: TS1 = all 36 views, \
             TS2 = 18 views (every 60° at all three elevations), TS3 = the 12 rotations at one \
             elevation.\n\n\
             **Queries.** About 30 volunteers with 30 different phones (320×240 to 3264×2448) \
             were asked for at least five stills and one five-second video per product, with \
             no other instructions, in two sessions: sighted and blindfolded. Video frames keep \
             their video and frame index, so a video can be classified as a sequence. The \
             published query groups:\n\n\
             | group | meaning | images | per product min | max | mean |\n\
             |---|---|---|---|---|---|\n\
             | ST-SG | stills, sighted | 2,797 | 75 | 115 | 93.23 |\n\
             | VF-SG | video frames, sighted | 91,293 | 2,115 | 4,033 | 3,043.10 |\n\
             | ST-BF | stills, blindfolded | 1,225 | 32 | 57 | 40.83 |\n\
             | VF-BF | video frames, blindfolded | 39,209 | 832 | 1,884 | 1,306.97 |\n\
             | all | | 134,524 | 3,054 | 6,089 | 4,213.9 (as published) |\n\n"
        }
    });
}

fn counts(card: &mut String, d: &ExportDescription) {
    card.push_str("## This export\n\n");
    if !d.counts.is_empty() {
        card.push_str("| what | count |\n|---|---|\n");
        for (what, count) in &d.counts {
            let _ = writeln!(card, "| {} | {} |", cell(what), thousands(*count));
        }
        card.push('\n');
    }

    let mut by_role: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for table in &d.tables {
        let entry = by_role.entry(table.role.as_str()).or_default();
        entry.0 += 1;
        entry.1 += table.rows;
    }
    let files_bytes: u64 = d.files.iter().map(|f| f.bytes).sum();
    let _ = writeln!(
        card,
        "{} split tables and {} files under `files/` ({} bytes).\n",
        thousands(d.tables.len() as u64),
        thousands(d.files.len() as u64),
        thousands(files_bytes)
    );
    if !by_role.is_empty() {
        card.push_str("| role | tables | rows |\n|---|---|---|\n");
        for (role, (tables, rows)) in &by_role {
            let _ = writeln!(
                card,
                "| {} | {} | {} |",
                cell(role),
                thousands(*tables as u64),
                thousands(*rows as u64)
            );
        }
        card.push('\n');
        let mut tables: Vec<_> = d.tables.iter().collect();
        tables.sort_by(|a, b| a.file.path.cmp(&b.file.path));
        card.push_str("| fold | role | rows | table |\n|---|---|---|---|\n");
        for table in tables {
            let _ = writeln!(
                card,
                "| {} | {} | {} | `{}` |",
                cell(&table.fold),
                cell(&table.role),
                thousands(table.rows as u64),
                table.file.path
            );
        }
        card.push('\n');
    }
}

fn protocol(card: &mut String, d: &ExportDescription) {
    card.push_str("## Protocol\n\n");
    let _ = writeln!(card, "{}\n", d.protocol.trim());
    card.push_str(
        "### Metrics\n\nThe definitions `curator` scores with, pinned so that figures compare:\n\n",
    );
    card.push_str(match d.dataset {
        Dataset::Rsm => {
            "- A query frame's estimate is the position of the database frame it matched; \
             the error ε = estimate − ground truth, in metres.\n\
             - Mean |ε|, standard deviation (population form, dividing by n), median (mean of \
             the two middle values for an even count) and maximum, over the queries that have \
             an estimate, with the number of failures beside them.\n\
             - P(|ε| ≤ x) for x = 0.25, 0.50, …, 2.50 m; a query without an estimate counts as \
             |ε| = ∞ and is never dropped.\n\
             - AUC = mean over queries of max(0, 1 − |ε|/L), L the corridor's surveyed length \
             (or, where the release has none, the largest ground-truth position of that \
             corridor's frames); a query without an estimate scores 0.\n\
             - Bootstrap bands: 1,000 runs of 10,000 queries drawn with replacement, fixed \
             seed; the minimum and maximum of each figure, the average over runs of each \
             P(|ε| ≤ x) (the form of averages over Monte-Carlo runs), and the standard \
             deviation over runs of the mean |ε| (the std of the mean, beside the per-query \
             std).\n\
             - Results per query device as well as per corridor; with a confidence or \
             abstentions in the predictions, risk–coverage (mean |ε| of the accepted queries \
             against coverage), its area and the figures at 90 % and 80 % coverage, an \
             abstention counting as a failure everywhere else.\n\
             - Published protocol: leave one journey out; nothing learnt (dictionary, \
             codebook) may see the held-out journey.\n\n"
        }
        Dataset::Short => {
            "- For each product, all queries of the evaluated group are ranked by the \
             method's score for that product. AP is the area under the interpolated \
             precision/recall curve (VOC 2010+, every recall point): queries with equal scores \
             enter together as one threshold, and AP = Σ_k (R_k − R_{k−1}) · max_{j ≥ k} P_j.\n\
             - A query with no score for a product ranks last for it (all such queries tied). \
             A product with no positive query has no AP and is left out of the mean.\n\
             - mAP = mean AP over products, reported with the minimum and maximum, by both \
             rules, each labelled: VOC 2010+ and the VOC 2007 11-point variant.\n\
             - Top-1: the product with the highest score, ties broken by the lowest product \
             id; a query with no scores counts as wrong. Per product, both readings of the \
             published accuracy: balanced one-against-all ((TPR + TNR) / 2 over top-1 \
             answers) and top-1 recall; top-1 accuracy over queries is reported as well.\n\
             - Results per query device as well as per query group; with a confidence or \
             abstentions in the predictions, risk–coverage (top-1 accuracy of the accepted \
             queries against coverage), its area and the figures at 90 % and 80 % coverage, \
             an abstention counting as a failure everywhere else.\n\n"
        }
    });
    if let Some(figures) = own_figures(d.benchmark) {
        let _ = writeln!(card, "{figures}\n");
    }
    published(card, d);
}

/// What `curator evaluate` reports beside the usual figures for the benchmarks that have
/// figures of their own.
fn own_figures(benchmark: curator_schema::BenchmarkId) -> Option<&'static str> {
    use curator_schema::BenchmarkId;
    Some(match benchmark {
        BenchmarkId::RsmPathId => {
            "This benchmark's own figures (`path_identification`): the correct-corridor rate \
             (queries whose matched database frame is of their own corridor ÷ queries; a query \
             without a match is wrong), per corridor and per query device, with the confusion \
             of corridors, and the RSM figures over the queries whose corridor is right; in the \
             usual figures a wrong corridor counts as a failure."
        }
        BenchmarkId::RsmDbSize => {
            "This benchmark's own figures (`by_database_passes`): the RSM figures pooled over \
             corridors for each number of database passes."
        }
        BenchmarkId::RsmCrossDevice => {
            "This benchmark's own figures: the RSM figures per query device (`by_device`) and \
             per database device (`by_database_device`), beside the pooled ones."
        }
        BenchmarkId::ShortVfVote => {
            "This benchmark's own figures (`vote`): for N = 10, 30, 50, 70 and 90, each video \
             classified by the majority vote of the top-1 answers of its first N frames (ties \
             to the lowest product id); per product the accuracy over its videos and the \
             population std across them, and the single-frame accuracy (top-1 recall over its \
             frames); pooled and per query device."
        }
        _ => return None,
    })
}

/// What `baselines.json` holds of the published figures: one line per entry with its source
/// and the rendition it was measured on, or why there are none.
fn published(card: &mut String, d: &ExportDescription) {
    let pictures = match d.dataset {
        Dataset::Rsm => "frames",
        Dataset::Short => "model views",
    };
    let _ = writeln!(
        card,
        "This export's {pictures} are at the {} rendition; published figures attach only to \
         the rendition they were measured on.\n",
        d.rendition
    );
    if let Some(why) = missing_note(d.benchmark) {
        let _ = writeln!(
            card,
            "`baselines.json` holds no published figures for this benchmark; its `note` \
             says why: \"{why}\". Scores computed by `curator` are under `computed`.\n"
        );
        return;
    }
    let entries = published_for_export(d.benchmark, &d.rendition);
    let figures: usize = entries.iter().map(|e| e.figures.len()).sum();
    let _ = writeln!(
        card,
        "`baselines.json` lists {figures} published figures for this benchmark in {} \
         entries, each with its source, the protocol as the source states it, the rendition \
         it was measured on and notes on what the source leaves ambiguous, apart from the \
         scores computed by `curator` (under `computed`).\n",
        entries.len(),
    );
    let line = |card: &mut String, entry: &crate::published::PublishedEntry| {
        let rendition = entry.rendition.map_or_else(
            || "rendition not stated".to_owned(),
            |r| format!("measured on {r}"),
        );
        let count = entry.figures.len();
        let figures = if count == 1 { "figure" } else { "figures" };
        let _ = writeln!(
            card,
            "- {}: {} ({count} {figures}, {rendition})",
            entry.source, entry.title
        );
    };
    for entry in &entries {
        line(card, entry);
    }
    card.push('\n');
    let elsewhere = published_elsewhere(d.benchmark, &d.rendition);
    if !elsewhere.is_empty() {
        let _ = writeln!(
            card,
            "Left out, for being measured on another rendition (`other_renditions` in \
             `baselines.json`; export at that rendition to have them):\n"
        );
        for entry in &elsewhere {
            line(card, entry);
        }
        card.push('\n');
    }
}

fn licence_and_consent(card: &mut String, d: &ExportDescription) {
    card.push_str("## Licence\n\n");
    match d
        .license
        .as_deref()
        .map(str::trim)
        .filter(|l| !l.is_empty())
    {
        Some(licence) => {
            let _ = writeln!(card, "{licence}\n");
        }
        None => card.push_str("Not stated in this release; ask the maintainers.\n\n"),
    }

    card.push_str("## Consent and privacy\n\n");
    if d.consent_forms.is_empty() {
        card.push_str("No consent form versions are listed for this export.");
    } else {
        let forms: Vec<String> = d.consent_forms.iter().map(|f| format!("`{f}`")).collect();
        let _ = write!(
            card,
            "Every released contribution has a recorded consent; the consent form versions \
             they were given under: {}.",
            forms.join(", ")
        );
    }
    card.push_str(
        " Volunteers are pseudonymous. GPS positions, device serial numbers and owner names \
         are removed from the metadata (EXIF, container) of every released file; the \
         originals stay in the maintainers' store, and `privacy.json` records what was \
         removed from which file.\n\n",
    );
}

fn layout(card: &mut String, d: &ExportDescription) {
    card.push_str("## Folder layout\n\n```\n");
    card.push_str(
        "README.md              this card\n\
         metadata.json          MLCommons Croissant 1.0 description of the files and tables\n\
         benchmark.json         the benchmark, its folds and tables, and what scoring needs\n\
         baselines.json         published baseline scores, apart from scores computed by curator\n\
         privacy.json           what was removed from each file's metadata\n\
         SHA256SUMS             SHA-256 of every other file\n\
         splits/<fold>/<role>.csv  one table per fold and role, with a header row\n\
         files/...              the pictures and videos the tables name\n",
    );
    card.push_str("```\n\n");
    card.push_str(
        "Check the folder with `curator verify DIR`, or without curator: \
         `cd DIR && sha256sum -c SHA256SUMS`.\n\n",
    );
    // The example reads what a method is scored on, where the export has it.
    let has = |role: &str| d.tables.iter().any(|t| t.role == role);
    let example_role = ["query", "test", "train"]
        .into_iter()
        .find(|role| has(role))
        .or_else(|| d.tables.iter().map(|t| t.role.as_str()).min())
        .unwrap_or("query");
    let _ = writeln!(
        card,
        "Croissant loaders read the tables directly; each role is a record set, with a `fold` \
         and a `split` field beside the columns:\n\n\
         ```python\n\
         import mlcroissant as mlc\n\
         dataset = mlc.Dataset(\"metadata.json\")\n\
         for record in dataset.records(\"{example_role}\"):\n    \
         print(record)\n\
         ```\n"
    );
}

fn columns(card: &mut String, d: &ExportDescription) {
    card.push_str("## Columns\n\nEvery table has the same columns:\n\n");
    card.push_str("| column | type | description |\n|---|---|---|\n");
    for column in &d.columns {
        let kind = match column.data_type {
            ColumnType::Text => "text",
            ColumnType::Integer => "integer",
            ColumnType::Float => "float",
            ColumnType::Boolean => "boolean",
        };
        let _ = writeln!(
            card,
            "| `{}` | {kind} | {} |",
            column.name,
            cell(column.description)
        );
    }
    card.push('\n');
}

fn notes(card: &mut String, d: &ExportDescription) {
    let notes = d.notes.trim();
    if !notes.is_empty() {
        let _ = writeln!(card, "## Release notes\n\n{notes}\n");
    }
}

fn citation(card: &mut String, d: &ExportDescription) {
    card.push_str("## How to cite\n\n");
    match d
        .citation
        .as_deref()
        .map(str::trim)
        .filter(|c| !c.is_empty())
    {
        Some(citation) => {
            let _ = writeln!(card, "```\n{citation}\n```\n");
        }
        None => card.push_str("No citation was given with this release.\n\n"),
    }
    card.push_str("Name the exact data with the release identity:\n\n");
    let _ = writeln!(card, "- release: `{}`", d.release);
    let _ = writeln!(card, "- version: {}", d.version);
    let _ = writeln!(card, "- created: {}", d.release_date);
    let _ = writeln!(card, "- manifest SHA-256: `{}`", d.manifest_sha256);
    let _ = writeln!(card, "- benchmark: `{}`", d.benchmark);
    let _ = writeln!(card, "- curator version: {}", d.tool_version);
}

/// Text fit for one Markdown table cell: no line breaks, no bare `|`.
fn cell(text: &str) -> String {
    text.split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace('|', "\\|")
}

/// `134524` as `134,524`.
fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, digit) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(digit);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::croissant::tests::rsm_sample;
    use curator_schema::BenchmarkId;

    #[test]
    fn card_names_the_release_counts_licence_and_citation() {
        let d = rsm_sample().description;
        let card = dataset_card(&d);
        assert!(card.starts_with("# RSM rsm-1.0.0: benchmark `rsm-loo`\n"));
        assert!(card.contains("| corridor C3 | 3 |"));
        assert!(card.contains("| journeys | 2 |"));
        assert!(card.contains("| query | 2 | 3 |"), "per-role rows");
        assert!(card.contains("| C3-P04 | query | 2 | `splits/C3-P04/query.csv` |"));
        assert!(card.contains("## Licence\n\nCC-BY-4.0\n"));
        assert!(card.contains("```\n@misc{rsm, title={RSM}}\n```"));
        assert!(card.contains(&d.manifest_sha256.to_hex()));
        assert!(card.contains("`consent-v1`"));
        assert!(card.contains("privacy.json"));
        assert!(card.contains("sha256sum -c SHA256SUMS"));
        assert!(card.contains("| `position_m` | float | Metres from the corridor's start"));
        assert!(card.contains("Leave one journey out."));
        assert!(card.contains("surveyor's wheel"));
        assert!(card.contains("frames are at the 208x117 rendition"));
        assert!(card.contains("published figures for this benchmark in 3 entries"));
        assert!(card.contains("Left out, for being measured on another rendition"));
        assert!(card.contains("- Table 8: RSM best-match localisation"));
        assert!(card.contains(
            "- §4.7 text: RSM LSD-SLAM localisation error and AUC (4 figures, measured on 1024x576)"
        ));
        assert!(card.ends_with('\n'));
        assert_eq!(card, dataset_card(&d.clone()));
    }

    #[test]
    fn missing_licence_and_citation_are_said_so() {
        let mut d = rsm_sample().description;
        d.license = None;
        d.citation = None;
        d.benchmark = BenchmarkId::RsmCrossDevice;
        let card = dataset_card(&d);
        assert!(card.contains("Not stated in this release; ask the maintainers."));
        assert!(card.contains("No citation was given with this release."));
        assert!(card.contains("- Table 11: RSM artificial place cells"));

        d.dataset = Dataset::Short;
        d.benchmark = "short100-st-sg".parse().unwrap();
        let card = dataset_card(&d);
        assert!(card.contains("holds no published figures"));
        assert!(card.contains("the source never evaluated SHORT-100"));
    }

    #[test]
    fn short_card_describes_the_studio_and_the_volunteers() {
        let mut d = rsm_sample().description;
        d.dataset = Dataset::Short;
        d.columns[0].description = "a | b\nc";
        let card = dataset_card(&d);
        assert!(card.contains("3 camera elevations"));
        assert!(card.contains("blindfolded"));
        assert!(card.contains("VOC 2010+"));
        assert!(card.contains("| `path` | text | a \\| b c |"));
    }

    #[test]
    fn thousands_groups_digits() {
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1000), "1,000");
        assert_eq!(thousands(134_524), "134,524");
        assert_eq!(thousands(1_234_567), "1,234,567");
    }
}
