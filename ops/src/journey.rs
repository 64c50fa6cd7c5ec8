//! RSM journeys: aligning a stored journey (the one copy of that orchestration, used by
//! `curator align` and by the service right after a journey is submitted), aligning every
//! stored journey or a journey folder, ingesting journey folders, and the read model of one
//! stored journey (`curator journey show`).
//!
//! Aligning a stored journey means: find it, parse its wheel log again from its blob, take the
//! corridor's surveyed length from the store's catalogue (plus any lengths the caller adds),
//! align (SPEC §5), and store the result.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use curator_ingest::align::prepared::{
    PrepareError, Prepared, plot_wheel, to_stored, wheel_from_store,
};
use curator_ingest::align::{AlignError, AlignOptions, Alignment};
use curator_ingest::corridors::{CorridorsError, read_corridors_csv};
use curator_ingest::journey::{self, JourneyOutcome};
use curator_schema::{Store, StoreError, StoredAlignment};
use serde::Serialize;

/// Why a journey could not be aligned, ingested or shown.
#[derive(Debug, thiserror::Error)]
pub enum JourneyError {
    #[error("no journey {0} in the store")]
    NoJourney(i64),
    #[error("journey {0} vanished while aligning")]
    Vanished(i64),
    /// Scaling to the corridor's length was asked for, but no length is known for it.
    #[error("scaling to the corridor's length needs the surveyed length of {corridor}")]
    NoCorridorLength { corridor: String },
    #[error(transparent)]
    Prepare(#[from] PrepareError),
    #[error(transparent)]
    Align(#[from] AlignError),
    #[error(transparent)]
    Folder(#[from] journey::JourneyError),
    #[error(transparent)]
    Corridors(#[from] CorridorsError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl JourneyError {
    /// Whether the alignment itself failed (as opposed to finding or reading the journey):
    /// the store holds the journey, it just cannot be aligned with these settings.
    pub fn is_alignment(&self) -> bool {
        matches!(self, Self::Align(_) | Self::NoCorridorLength { .. })
    }
}

/// How to align: the options of SPEC §5 and corridor lengths added to the store's catalogue.
#[derive(Debug, Clone, Default)]
pub struct AlignSettings {
    pub options: AlignOptions,
    /// `(corridor, length_m)` pairs that override the store's catalogue.
    pub extra_corridors: Vec<(String, f64)>,
}

/// Align the stored journey `journey_id` with `settings`, and store the result.
#[derive(Debug, Clone)]
pub struct AlignRequest {
    pub journey_id: i64,
    pub settings: AlignSettings,
}

impl AlignRequest {
    /// The journey aligned as `curator align ID` does without options: the offset from sync
    /// events, the recorded clock offset or the motion estimate, no rescaling.
    pub fn with_defaults(journey_id: i64) -> Self {
        Self {
            journey_id,
            settings: AlignSettings::default(),
        }
    }
}

/// One aligned journey: what it was aligned from, the alignment, and its stored form.
#[derive(Debug, Clone)]
pub struct AlignOutcome {
    pub prepared: Prepared,
    pub alignment: Alignment,
    pub stored: StoredAlignment,
}

impl AlignOutcome {
    /// The alignment plot (SVG) under `title`.
    pub fn plot_svg(&self, title: &str) -> String {
        curator_validate::journey_plot::render_svg(
            title,
            &plot_wheel(&self.prepared.wheel),
            &self.stored,
        )
    }
}

/// Reads a `corridors.csv` into the store's catalogue (new corridors added, lengths updated).
/// Gives how many corridors it lists.
pub async fn ingest_corridors(store: &Store, path: &Path) -> Result<usize, JourneyError> {
    let corridors = read_corridors_csv(path)?;
    store.upsert_corridors(&corridors).await?;
    Ok(corridors.len())
}

/// The corridors catalogue of the store with the caller's lengths added.
async fn corridor_lengths(
    store: Option<&Store>,
    settings: &AlignSettings,
) -> Result<HashMap<String, f64>, JourneyError> {
    let mut corridors = match store {
        Some(store) => store.corridors().await?,
        None => HashMap::new(),
    };
    corridors.extend(settings.extra_corridors.iter().cloned());
    Ok(corridors)
}

/// Aligns one prepared journey against the corridor lengths.
fn run_alignment(
    prepared: &Prepared,
    corridors: &HashMap<String, f64>,
    options: &AlignOptions,
) -> Result<Alignment, JourneyError> {
    let corridor_length_m = corridors.get(&prepared.corridor).copied();
    if options.scale_to_length && corridor_length_m.is_none() {
        return Err(JourneyError::NoCorridorLength {
            corridor: prepared.corridor.clone(),
        });
    }
    Ok(prepared.align(corridor_length_m, options)?)
}

/// Aligns the stored journey of the request and stores the alignment (replacing any earlier
/// one). A journey that cannot be aligned is left as it was: [`JourneyError::Store`] is a
/// failure of the store itself, [`JourneyError::NoJourney`] names a missing journey, and
/// every other error means the stored journey could not be aligned (its wheel log or sync
/// events unreadable, or the alignment refused), which a caller may report as a finding.
pub async fn align_stored(
    store: &Store,
    request: &AlignRequest,
) -> Result<AlignOutcome, JourneyError> {
    let id = request.journey_id;
    let journey = store
        .journey(id)
        .await?
        .ok_or(JourneyError::NoJourney(id))?;
    let prepared = Prepared::from_store(store, journey)?;
    let corridors = corridor_lengths(Some(store), &request.settings).await?;
    let alignment = run_alignment(&prepared, &corridors, &request.settings.options)?;
    let stored = to_stored(&alignment);
    store.save_alignment(id, &stored).await?;
    Ok(AlignOutcome {
        prepared,
        alignment,
        stored,
    })
}

/// Aligns a journey folder that is not in the store; nothing is stored. Its frames are decoded
/// for their motion energy only when the offset has to be estimated from it.
pub fn align_folder(folder: &Path, settings: &AlignSettings) -> Result<AlignOutcome, JourneyError> {
    let journey = journey::read_journey_folder(folder)?;
    let need_motion = settings.options.offset_override_s.is_none()
        && journey.sync.is_empty()
        && journey.manifest.clock_offset_s.is_none();
    let prepared = Prepared::from_folder(journey, need_motion)?;
    let corridors: HashMap<String, f64> = settings.extra_corridors.iter().cloned().collect();
    let alignment = run_alignment(&prepared, &corridors, &settings.options)?;
    let stored = to_stored(&alignment);
    Ok(AlignOutcome {
        prepared,
        alignment,
        stored,
    })
}

/// One stored journey of [`align_all`], aligned (and stored) or not.
#[derive(Debug)]
pub struct AlignedJourney {
    pub journey_id: i64,
    pub corridor: String,
    pub pass: u32,
    pub frame_count: usize,
    pub result: Result<Alignment, JourneyError>,
}

/// Aligns every stored journey, storing each alignment; a journey that cannot be aligned is
/// reported in its item and the others still are. A journey whose stored files cannot be read
/// stops the run.
pub async fn align_all(
    store: &Store,
    settings: &AlignSettings,
) -> Result<Vec<AlignedJourney>, JourneyError> {
    let corridors = corridor_lengths(Some(store), settings).await?;
    let mut aligned = Vec::new();
    for summary in store.list_journeys().await? {
        let id = summary.journey_id;
        let journey = store.journey(id).await?.ok_or(JourneyError::Vanished(id))?;
        let prepared = Prepared::from_store(store, journey)?;
        let result = run_alignment(&prepared, &corridors, &settings.options);
        if let Ok(alignment) = &result {
            store.save_alignment(id, &to_stored(alignment)).await?;
        }
        aligned.push(AlignedJourney {
            journey_id: id,
            corridor: summary.corridor,
            pass: summary.pass,
            frame_count: summary.frame_count,
            result,
        });
    }
    Ok(aligned)
}

/// A journey folder that was refused.
#[derive(Debug, Serialize)]
pub struct JourneyRejection {
    pub path: String,
    pub reason: String,
}

/// What `ingest_folders` did, as `curator ingest journey --json` reports it.
#[derive(Debug, Default, Serialize)]
pub struct JourneyIngestSummary {
    pub added: usize,
    pub duplicates: usize,
    pub journeys: Vec<JourneyOutcome>,
    pub rejected: Vec<JourneyRejection>,
    /// Each folder in the order given: `Ok(index into journeys)` or `Err(index into rejected)`.
    #[serde(skip)]
    pub order: Vec<(PathBuf, Result<usize, usize>)>,
}

/// Ingests journey folders, each whole or not at all; a refused folder is reported and the
/// others still go in. Only a failure of the store itself stops the run.
pub async fn ingest_folders(
    store: &Store,
    dirs: &[PathBuf],
) -> Result<JourneyIngestSummary, StoreError> {
    let mut summary = JourneyIngestSummary::default();
    for dir in dirs {
        match journey::ingest_journey(store, dir).await {
            Ok(outcome) => {
                if outcome.added {
                    summary.added += 1;
                } else {
                    summary.duplicates += 1;
                }
                summary
                    .order
                    .push((dir.clone(), Ok(summary.journeys.len())));
                summary.journeys.push(outcome);
            }
            Err(journey::JourneyError::Store(error)) => return Err(error),
            // A full disk is the store's failure, not the folder's: the batch stops.
            Err(journey::JourneyError::Io(source)) if curator_ingest::out_of_space(&source) => {
                return Err(StoreError::Io {
                    action: "the disk is full (free some space and run the ingest again) writing into",
                    path: store.root().to_path_buf(),
                    source,
                });
            }
            Err(error) => {
                summary
                    .order
                    .push((dir.clone(), Err(summary.rejected.len())));
                summary.rejected.push(JourneyRejection {
                    path: dir.display().to_string(),
                    reason: error.to_string(),
                });
            }
        }
    }
    Ok(summary)
}

/// One stored journey as `curator journey show` reports it.
#[derive(Debug, Serialize)]
pub struct JourneyReport {
    pub journey_id: i64,
    pub corridor: String,
    pub pass: u32,
    pub device: String,
    pub volunteer: String,
    pub consent: Option<String>,
    pub frames: usize,
    pub duration_s: f64,
    pub wheel_samples: usize,
    /// The wheel log's last distance minus its first.
    pub measured_length_m: Option<f64>,
    pub start_rule: String,
    pub alignment: Option<StoredAlignment>,
    /// The alignment plot (SVG), when asked for and the journey is aligned.
    #[serde(skip)]
    pub plot_svg: Option<String>,
}

/// The stored journey `id`, its alignment, and when `with_plot` its alignment plot.
pub async fn show(store: &Store, id: i64, with_plot: bool) -> Result<JourneyReport, JourneyError> {
    let journey = store
        .journey(id)
        .await?
        .ok_or(JourneyError::NoJourney(id))?;
    let alignment = store.alignment(id).await?;
    let measured_length_m = journey.wheel.span().map(|(_, metres)| metres);
    let duration_s = match (journey.frames.first(), journey.frames.last()) {
        (Some(first), Some(last)) => last.pts_s - first.pts_s,
        _ => 0.0,
    };
    let plot_svg = match &alignment {
        Some(alignment) if with_plot => Some(curator_validate::journey_plot::render_svg(
            &format!(
                "{} pass {} (journey {id})",
                journey.fields.corridor, journey.fields.pass
            ),
            &plot_wheel(&wheel_from_store(store, &journey)?),
            alignment,
        )),
        _ => None,
    };
    Ok(JourneyReport {
        journey_id: id,
        corridor: journey.fields.corridor,
        pass: journey.fields.pass,
        device: journey.fields.device,
        volunteer: journey.fields.volunteer,
        consent: journey.fields.consent,
        frames: journey.frames.len(),
        duration_s,
        wheel_samples: journey.wheel.samples,
        measured_length_m,
        start_rule: journey.fields.start_rule,
        alignment,
        plot_svg,
    })
}

#[cfg(test)]
mod tests {
    use curator_ingest::align::FrameStatus;
    use curator_schema::Store;
    use curator_testdata::journey::{JourneySpec, write_journey_folder};

    use super::*;

    fn spec() -> JourneySpec {
        JourneySpec {
            seed: 7,
            corridor: "C2".into(),
            pass: 1,
            corridor_length_m: 14.0,
            ..JourneySpec::default()
        }
    }

    /// A fresh store holding one generated journey; gives the store and the journey's id.
    async fn store_with_journey(dir: &Path) -> (Store, i64) {
        let folder = dir.join("journey");
        write_journey_folder(&folder, &spec()).unwrap();
        let (store, _) = Store::init(&dir.join("store")).await.unwrap();
        let outcome = journey::ingest_journey(&store, &folder).await.unwrap();
        (store, outcome.journey_id)
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn align_stored_with_defaults_stores_what_it_gives() {
        let dir = tempfile::tempdir().unwrap();
        let (store, id) = store_with_journey(dir.path()).await;
        assert_eq!(store.alignment(id).await.unwrap(), None);

        let outcome = align_stored(&store, &AlignRequest::with_defaults(id))
            .await
            .unwrap();
        assert_eq!(outcome.prepared.journey_id, Some(id));
        let placed = outcome
            .alignment
            .frames
            .iter()
            .filter(|f| f.status == FrameStatus::Ok)
            .count();
        assert!(placed > outcome.alignment.frames.len() / 2, "{placed}");
        assert_eq!(store.alignment(id).await.unwrap(), Some(outcome.stored));
        store.close().await;
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn scaling_without_a_surveyed_length_changes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let (store, id) = store_with_journey(dir.path()).await;
        let mut request = AlignRequest::with_defaults(id);
        request.settings.options.scale_to_length = true;

        let error = align_stored(&store, &request).await.unwrap_err();
        assert!(
            matches!(&error, JourneyError::NoCorridorLength { corridor } if corridor == "C2"),
            "{error}"
        );
        assert!(error.is_alignment());
        assert_eq!(store.alignment(id).await.unwrap(), None);

        // With the length given by the caller, the same request aligns and rescales.
        request.settings.extra_corridors = vec![("C2".into(), 14.0)];
        let outcome = align_stored(&store, &request).await.unwrap();
        assert!(
            (outcome.alignment.scale - 1.0).abs() < 0.2,
            "{}",
            outcome.alignment.scale
        );
        store.close().await;
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn unknown_journeys_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(&dir.path().join("store")).await.unwrap();
        let error = align_stored(&store, &AlignRequest::with_defaults(42))
            .await
            .unwrap_err();
        assert!(matches!(error, JourneyError::NoJourney(42)), "{error}");
        assert!(!error.is_alignment());
        let error = show(&store, 42, false).await.unwrap_err();
        assert_eq!(error.to_string(), "no journey 42 in the store");
        store.close().await;
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn show_draws_the_plot_only_once_aligned() {
        let dir = tempfile::tempdir().unwrap();
        let (store, id) = store_with_journey(dir.path()).await;
        let before = show(&store, id, true).await.unwrap();
        assert_eq!(
            (before.alignment.is_some(), before.plot_svg.is_some()),
            (false, false)
        );
        assert_eq!(before.corridor, "C2");
        let length = before.measured_length_m.unwrap();
        assert!((length - 14.0).abs() < 1.0, "{length}");

        align_stored(&store, &AlignRequest::with_defaults(id))
            .await
            .unwrap();
        let after = show(&store, id, true).await.unwrap();
        assert!(after.alignment.is_some());
        assert!(after.plot_svg.unwrap().contains("<svg"));
        store.close().await;
    }
}
