//! Contributions sent from the pages' forms: a volunteer picks a product, a condition and a
//! phone, or a journey's corridor, pass and device, and their files; this lays them out as the
//! SPEC §4 folder `curator submit` would send (the `volunteer.toml` and `journey.toml` the
//! volunteer never sees are written here, as uploads of the caller), and submits them through
//! [`crate::submission::submit`], the use case of the API and the command line.
//!
//! It also says which previews a caller may see: a studio picture (model view, mask) anyone
//! signed in, a query file or a query video's frame only its volunteer and the maintainers.

use std::collections::HashSet;
use std::path::Path;
use std::sync::Arc;

use curator_schema::{Condition, ProductId, Sha256, StoreError};
use serde::Serialize;

use crate::curation::{Caller, Curation};
use crate::submission::{self, SubmissionError, SubmissionOutcome, SubmissionRequest};
use crate::thumbnails::Preview;
use crate::uploads::{self, UploadError, Uploads};
use crate::wire;

/// One file the form names: its name on the volunteer's phone and its content, which is in
/// the store already or among the caller's complete uploads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormFile {
    pub filename: String,
    pub sha256: Sha256,
}

/// The phone a volunteer declares (used where a file's own metadata names none).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Phone {
    pub make: Option<String>,
    pub model: Option<String>,
}

/// What a contribution form sent.
#[derive(Debug, Clone, PartialEq)]
pub enum ContributionForm {
    /// Photos and videos of one product.
    Queries {
        product: ProductId,
        condition: Condition,
        phone: Phone,
        files: Vec<FormFile>,
    },
    /// One RSM journey: the video and the wheel log, with what `journey.toml` says.
    Journey {
        corridor: String,
        pass: u32,
        device: String,
        notes: Option<String>,
        clock_offset_s: Option<f64>,
        video: FormFile,
        wheel: FormFile,
    },
    /// A maintainer's model views (and masks) of one product.
    ModelViews {
        product: ProductId,
        files: Vec<FormFile>,
    },
}

/// Why a form's contribution was not submitted.
#[derive(Debug, thiserror::Error)]
pub enum ContributeError {
    /// The form itself is incomplete or wrong; nothing was submitted.
    #[error("{0}")]
    Form(String),
    /// The wheel log does not parse: its line and problem, as `curator ingest journey` says
    /// it. Nothing was submitted; the uploads (the video) stay for the next try.
    #[error("{0}")]
    WheelLog(String),
    #[error(transparent)]
    Upload(#[from] UploadError),
    #[error(transparent)]
    Submission(#[from] SubmissionError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The longest free text (notes, phone, device) a form may give, in bytes.
const MAX_TEXT: usize = 2000;

/// A file name as it goes into the submitted folder: letters, digits, `.`, `-` and `_` kept,
/// anything else an `_`; never hidden, never empty.
pub fn safe_filename(name: &str) -> String {
    let base = name.rsplit(['/', '\\']).next().unwrap_or(name);
    let mut out: String = base
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    while out.starts_with('.') {
        out.replace_range(0..1, "_");
    }
    if out.is_empty() {
        out.push_str("file");
    }
    if out.len() > 200 {
        let cut = out.len() - 200;
        out.replace_range(..cut, "");
    }
    out
}

/// `files` with names unique inside one folder: a name seen before gets the start of its
/// content's hash in front.
fn unique_names(files: &[FormFile]) -> Vec<(String, Sha256)> {
    let mut seen = HashSet::new();
    let mut contents = HashSet::new();
    let mut out = Vec::new();
    for file in files {
        if !contents.insert(file.sha256) {
            continue;
        }
        let mut name = safe_filename(&file.filename);
        if !seen.insert(name.to_ascii_lowercase()) {
            name = format!("{}-{name}", &file.sha256.to_hex()[..12]);
            seen.insert(name.to_ascii_lowercase());
        }
        out.push((name, file.sha256));
    }
    out
}

fn text_field(what: &str, value: Option<&str>) -> Result<Option<String>, ContributeError> {
    let value = value.map(str::trim).filter(|v| !v.is_empty());
    if let Some(v) = value {
        if v.len() > MAX_TEXT {
            return Err(ContributeError::Form(format!(
                "{what} is longer than {MAX_TEXT} characters"
            )));
        }
        if v.chars()
            .any(|c| c.is_control() && c != '\n' && c != '\r' && c != '\t')
        {
            return Err(ContributeError::Form(format!(
                "{what} contains a control character"
            )));
        }
    }
    Ok(value.map(str::to_owned))
}

/// A small file the server writes for its caller (`volunteer.toml`, `journey.toml`), kept as
/// one of their complete uploads until the submission uses it.
async fn write_upload(
    uploads: &Arc<Uploads>,
    owner: &str,
    filename: &str,
    text: String,
) -> Result<Sha256, UploadError> {
    let body = futures_util::stream::iter([Ok::<_, std::io::Error>(text.into_bytes())]);
    let (_, sha256) =
        uploads::receive_whole(uploads, owner, Some(filename.to_owned()), body).await?;
    Ok(sha256)
}

/// The bytes of a named content: in the store, or among `owner`'s complete uploads.
fn content_path(curation: &Curation, owner: &str, sha256: &Sha256) -> Option<std::path::PathBuf> {
    let blobs = curation.store().blobs();
    if blobs.contains(sha256) {
        Some(blobs.path_for(sha256))
    } else {
        curation.uploads().complete_file(owner, sha256)
    }
}

/// Checks a wheel log before its journey is submitted, with the message of the command line
/// (`wheel.csv:LINE: problem`).
async fn check_wheel_log(
    curation: &Curation,
    owner: &str,
    wheel: &FormFile,
) -> Result<(), ContributeError> {
    let Some(path) = content_path(curation, owner, &wheel.sha256) else {
        return Err(SubmissionError::BlobMissing("wheel.csv".into()).into());
    };
    let bytes = tokio::fs::read(&path)
        .await
        .map_err(|source| SubmissionError::Io {
            action: "reading a submitted wheel.csv",
            source,
        })?;
    curator_ingest::wheel::parse_wheel_log(Path::new("wheel.csv"), &bytes)
        .map(|_| ())
        .map_err(|e| ContributeError::WheelLog(e.to_string()))
}

/// The RSM consent form version the caller's latest consent record names, for `journey.toml`:
/// a consent to SHORT is no consent to RSM, so a volunteer who consented only to SHORT gets
/// none (the journey is stored and reviewed, and no release holds it until their consent to
/// RSM is recorded).
async fn consent_version(
    curation: &Curation,
    volunteer: &str,
) -> Result<Option<String>, StoreError> {
    let reader = curation.reader();
    let forms: std::collections::HashMap<String, curator_schema::Dataset> = reader
        .consent_forms(None)
        .await?
        .into_iter()
        .map(|f| (f.version, f.dataset))
        .collect();
    let records = reader.consent_records(Some(volunteer)).await?;
    Ok(rsm_consent(&records, &forms))
}

/// The newest of `records` that is a consent to RSM: a form the store holds (`forms`, by
/// version) says its dataset; a declared version the store has no form of is RSM's when a
/// journey's manifest declared it.
fn rsm_consent(
    records: &[curator_schema::ConsentRecord],
    forms: &std::collections::HashMap<String, curator_schema::Dataset>,
) -> Option<String> {
    records
        .iter()
        .filter(|r| match forms.get(&r.form_version) {
            Some(dataset) => *dataset == curator_schema::Dataset::Rsm,
            None => r.declared_in.as_deref() == Some("journey.toml"),
        })
        .max_by_key(|r| r.consent_id)
        .map(|r| r.form_version.clone())
}

/// `journey.toml` as SPEC §4 has it.
#[derive(Debug, Serialize)]
struct JourneyManifest<'a> {
    corridor: &'a str,
    pass: u32,
    device: &'a str,
    volunteer: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    consent: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    notes: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    clock_offset_s: Option<f64>,
}

/// `volunteer.toml` with the declared phone.
#[derive(Debug, Serialize)]
struct VolunteerManifest<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    phone_make: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    phone_model: Option<&'a str>,
}

/// The journey's video file name inside its folder, by the name it was sent with.
fn video_name(filename: &str) -> Result<&'static str, ContributeError> {
    let lower = filename.to_ascii_lowercase();
    if lower.ends_with(".mp4") || lower.ends_with(".m4v") {
        Ok("video.mp4")
    } else if lower.ends_with(".mov") {
        Ok("video.mov")
    } else {
        Err(ContributeError::Form(format!(
            "{filename:?}: a journey's video is an MP4 or MOV file"
        )))
    }
}

/// Lays out the form's files as a SPEC §4 folder and submits it as `caller`.
pub async fn contribute(
    curation: &Curation,
    caller: &Caller,
    form: ContributionForm,
) -> Result<SubmissionOutcome, ContributeError> {
    let uploads = curation.uploads();
    let who = caller.name.as_str();
    let (kind, files) = match form {
        ContributionForm::Queries {
            product,
            condition,
            phone,
            files,
        } => {
            if files.is_empty() {
                return Err(ContributeError::Form(
                    "choose at least one photo or video".into(),
                ));
            }
            let folder = format!("{who}/{}/{product}", condition.as_str());
            let mut named: Vec<wire::SubmittedFile> = unique_names(&files)
                .into_iter()
                .map(|(name, sha)| wire::SubmittedFile {
                    path: format!("{folder}/{name}"),
                    sha256: sha.to_hex(),
                })
                .collect();
            let make = text_field("the phone's make", phone.make.as_deref())?;
            let model = text_field("the phone's model", phone.model.as_deref())?;
            let known = curation.reader().volunteer(who).await?;
            let same = known.as_ref().is_some_and(|v| {
                v.phone_make.as_deref() == make.as_deref()
                    && v.phone_model.as_deref() == model.as_deref()
            });
            if (make.is_some() || model.is_some()) && !same {
                let text = toml::to_string(&VolunteerManifest {
                    phone_make: make.as_deref(),
                    phone_model: model.as_deref(),
                })
                .map_err(|e| ContributeError::Form(e.to_string()))?;
                let sha = write_upload(uploads, who, "volunteer.toml", text).await?;
                named.push(wire::SubmittedFile {
                    path: format!("{who}/volunteer.toml"),
                    sha256: sha.to_hex(),
                });
            }
            ("queries", named)
        }
        ContributionForm::ModelViews { product, files } => {
            if files.is_empty() {
                return Err(ContributeError::Form(
                    "choose at least one model view".into(),
                ));
            }
            let named = unique_names(&files)
                .into_iter()
                .map(|(name, sha)| wire::SubmittedFile {
                    path: format!("{product}/{name}"),
                    sha256: sha.to_hex(),
                })
                .collect();
            ("model_views", named)
        }
        ContributionForm::Journey {
            corridor,
            pass,
            device,
            notes,
            clock_offset_s,
            video,
            wheel,
        } => {
            let corridor = text_field("the corridor", Some(&corridor))?
                .ok_or_else(|| ContributeError::Form("name the corridor".into()))?;
            let device = text_field("the device", Some(&device))?
                .ok_or_else(|| ContributeError::Form("name the device".into()))?;
            if pass == 0 {
                return Err(ContributeError::Form("the pass is a number from 1".into()));
            }
            let notes = text_field("the notes", notes.as_deref())?;
            if clock_offset_s.is_some_and(|s| !s.is_finite()) {
                return Err(ContributeError::Form(
                    "the clock offset is a number of seconds".into(),
                ));
            }
            let video_path = video_name(&video.filename)?;
            check_wheel_log(curation, who, &wheel).await?;
            let manifest = JourneyManifest {
                corridor: &corridor,
                pass,
                device: &device,
                volunteer: who,
                consent: consent_version(curation, who).await?,
                notes,
                clock_offset_s,
            };
            let text =
                toml::to_string(&manifest).map_err(|e| ContributeError::Form(e.to_string()))?;
            let manifest_sha = write_upload(uploads, who, "journey.toml", text).await?;
            let named = vec![
                wire::SubmittedFile {
                    path: "journey.toml".into(),
                    sha256: manifest_sha.to_hex(),
                },
                wire::SubmittedFile {
                    path: video_path.into(),
                    sha256: video.sha256.to_hex(),
                },
                wire::SubmittedFile {
                    path: "wheel.csv".into(),
                    sha256: wheel.sha256.to_hex(),
                },
            ];
            ("journey", named)
        }
    };
    let request = SubmissionRequest {
        submitter: caller.clone(),
        body: wire::SubmissionBody {
            kind: kind.into(),
            files,
        },
    };
    Ok(submission::submit(curation, request).await?)
}

/// Whether a submitted path is one of the files the server writes for a form (the
/// `volunteer.toml` with the declared phone, a journey's `journey.toml`), which the
/// volunteer never chose and the pages do not list as theirs.
pub fn is_written_for_the_form(path: &str) -> bool {
    path == "journey.toml" || path.ends_with("/volunteer.toml") || path == "volunteer.toml"
}

/// One product to choose from, with its front view.
#[derive(Debug, Clone)]
pub struct ProductChoice {
    pub product: curator_schema::Product,
    pub front: Option<Sha256>,
}

/// The catalogue's products, SHORT-30 first (the queries are of those), each with its front
/// view when the store has one.
pub async fn product_choices(curation: &Curation) -> Result<Vec<ProductChoice>, StoreError> {
    let reader = curation.reader();
    let fronts: std::collections::HashMap<String, Sha256> =
        reader.front_views().await?.into_iter().collect();
    let mut products: Vec<_> = reader.products().await?.into_values().collect();
    products.sort_by_key(|p| {
        (
            p.first_release != curator_schema::FirstRelease::Short30,
            p.product_id.to_string(),
        )
    });
    Ok(products
        .into_iter()
        .map(|product| ProductChoice {
            front: fronts.get(&product.product_id.to_string()).copied(),
            product,
        })
        .collect())
}

/// The phone a volunteer declared last, to prefill the form.
pub async fn last_phone(curation: &Curation, volunteer: &str) -> Result<Phone, StoreError> {
    Ok(curation
        .reader()
        .volunteer(volunteer)
        .await?
        .map(|v| Phone {
            make: v.phone_make,
            model: v.phone_model,
        })
        .unwrap_or_default())
}

/// Whether `caller` may see the preview of `preview`: a maintainer any; a volunteer studio
/// pictures and their own files (and their own videos' frames), never another volunteer's.
pub async fn may_preview(
    curation: &Curation,
    caller: &Caller,
    preview: Preview,
) -> Result<bool, StoreError> {
    if caller.maintainer {
        return Ok(true);
    }
    let pictures = match preview {
        Preview::Picture(sha) => vec![sha],
        Preview::Masked { view, mask } => vec![view, mask],
    };
    for sha in pictures {
        let owners = curation.reader().blob_owners(&sha).await?;
        if !(owners.studio || owners.volunteers.contains(&caller.name)) {
            return Ok(false);
        }
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_journey_names_only_a_consent_to_rsm() {
        use curator_schema::{ConsentChannel, ConsentRecord, Dataset};
        let record = |id: i64, version: &str, declared_in: Option<&str>| ConsentRecord {
            consent_id: id,
            volunteer: "v07".into(),
            form_version: version.into(),
            form_sha256: None,
            channel: if declared_in.is_some() {
                ConsentChannel::Declared
            } else {
                ConsentChannel::Invitation
            },
            invitation_id: None,
            declared_in: declared_in.map(str::to_owned),
            journey_id: None,
            recorded_unix_ns: id,
        };
        let forms = std::collections::HashMap::from([
            ("short-consent-v3".to_owned(), Dataset::Short),
            ("rsm-consent-v4".to_owned(), Dataset::Rsm),
        ]);
        let declared = record(1, "rsm-consent-v2", Some("journey.toml"));
        let joined_short = record(2, "short-consent-v3", None);
        let declared_short = record(3, "short-consent-2014-v1", Some("volunteer.toml"));
        assert_eq!(
            rsm_consent(
                &[declared.clone(), joined_short.clone(), declared_short],
                &forms
            ),
            Some("rsm-consent-v2".to_owned()),
            "a newer consent to SHORT is no consent to RSM"
        );
        assert_eq!(
            rsm_consent(std::slice::from_ref(&joined_short), &forms),
            None
        );
        let joined_rsm = record(4, "rsm-consent-v4", None);
        assert_eq!(
            rsm_consent(&[declared, joined_short, joined_rsm], &forms),
            Some("rsm-consent-v4".to_owned())
        );
    }

    #[test]
    fn file_names_are_made_safe_and_unique() {
        assert_eq!(safe_filename("IMG_0001.JPG"), "IMG_0001.JPG");
        assert_eq!(safe_filename("../.hidden photo.jpg"), "_hidden_photo.jpg");
        assert_eq!(safe_filename("C:\\x\\été.jpg"), "_t_.jpg");
        assert_eq!(safe_filename(""), "file");
        let a = Sha256::of_bytes(b"a");
        let b = Sha256::of_bytes(b"b");
        let files = [
            FormFile {
                filename: "x.jpg".into(),
                sha256: a,
            },
            FormFile {
                filename: "x.jpg".into(),
                sha256: b,
            },
            FormFile {
                filename: "y.jpg".into(),
                sha256: a,
            },
        ];
        let named = unique_names(&files);
        assert_eq!(named.len(), 2, "the same content once");
        assert_eq!(named[0].0, "x.jpg");
        assert_eq!(named[1].0, format!("{}-x.jpg", &b.to_hex()[..12]));
    }

    #[test]
    fn a_journey_video_is_mp4_or_mov() {
        assert_eq!(video_name("PXL_1.mp4").unwrap(), "video.mp4");
        assert_eq!(video_name("IMG.MOV").unwrap(), "video.mov");
        assert!(video_name("clip.avi").is_err());
    }
}
