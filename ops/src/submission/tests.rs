use super::*;

#[test]
fn paths_stay_inside_the_folder_submitted() {
    assert_eq!(check_path("v01/queries/a.jpg"), Ok(()));
    assert_eq!(check_path(""), Err(PathError::Empty));
    assert_eq!(check_path("/etc/passwd"), Err(PathError::Absolute));
    assert_eq!(check_path("a\\b"), Err(PathError::Backslash));
    assert_eq!(check_path("a//b"), Err(PathError::EmptyComponent));
    assert_eq!(check_path("a/../b"), Err(PathError::Dots("..".into())));
    assert_eq!(
        check_path("a/.DS_Store"),
        Err(PathError::Hidden(".DS_Store".into()))
    );
    assert_eq!(check_path("a\nb"), Err(PathError::Control));
    assert_eq!(check_path(&"a".repeat(256)), Err(PathError::LongComponent));
    assert_eq!(check_path(&"a/".repeat(600)), Err(PathError::TooLong));
}

#[test]
fn kinds_and_their_older_spellings() {
    assert_eq!(kind_of("journey").unwrap(), ContributionKind::Journey);
    assert_eq!(
        kind_of("model-views").unwrap(),
        ContributionKind::ModelViews
    );
    assert_eq!(kind_of("models").unwrap(), ContributionKind::ModelViews);
    assert_eq!(
        kind_of("photos").unwrap_err().to_string(),
        "kind \"photos\": expected journey, queries or model_views"
    );
}

#[test]
fn long_lists_are_cut_and_server_folders_scrubbed() {
    let paths: Vec<String> = (0..12).map(|i| format!("{i}.jpg")).collect();
    let paths: Vec<&str> = paths.iter().map(String::as_str).collect();
    assert!(list(&paths).ends_with("\"9.jpg\" and 2 more"));
    let root = Path::new("/srv/store/tmp/submission-x");
    assert_eq!(
        scrub(
            "/srv/store/tmp/submission-x/v01/a.jpg is broken in /srv/store/tmp/submission-x",
            root
        ),
        "v01/a.jpg is broken in ."
    );
}

#[test]
fn the_volunteer_of_a_journey_manifest() {
    assert_eq!(journey_volunteer(b"volunteer = \"v07\"\n").unwrap(), "v07");
    assert!(matches!(
        journey_volunteer(&[0xff, 0xfe]),
        Err(SubmissionError::ManifestNotText)
    ));
    assert!(matches!(
        journey_volunteer(b"corridor = \"A\"\n"),
        Err(SubmissionError::InvalidManifest(_))
    ));
}

fn request(
    name: &str,
    maintainer: bool,
    kind: &str,
    files: &[(&str, Sha256)],
) -> SubmissionRequest {
    SubmissionRequest {
        submitter: Caller {
            name: name.into(),
            maintainer,
        },
        body: wire::SubmissionBody {
            kind: kind.into(),
            files: files
                .iter()
                .map(|(path, sha)| wire::SubmittedFile {
                    path: (*path).into(),
                    sha256: sha.to_hex(),
                })
                .collect(),
        },
    }
}

async fn curation(root: &Path) -> Curation {
    curator_schema::Store::init(root).await.unwrap();
    let limits = crate::uploads::UploadLimits {
        max_upload_bytes: 1 << 30,
        max_concurrent: 4,
        expiry: std::time::Duration::ZERO,
        max_pending_uploads: 10_000,
        max_pending_bytes: 1 << 40,
    };
    Curation::open(root, limits, |kept| kept).await.unwrap()
}

/// Uploads `bytes` as `owner` the way the tus handlers do: create, then one append.
async fn upload(curation: &Curation, owner: &str, bytes: Vec<u8>) -> Sha256 {
    let uploads = curation.uploads();
    let sha = Sha256::of_bytes(&bytes);
    let new = crate::uploads::NewUpload {
        owner: owner.into(),
        length: bytes.len() as u64,
        filename: None,
        declared: Some(sha),
    };
    let id = crate::uploads::create(uploads, new).await.unwrap();
    let entry = uploads.entry(owner, &id).unwrap();
    let body = futures_util::stream::iter([Ok::<_, String>(bytes)]);
    crate::uploads::append(uploads, &entry, 0, Ok(None), body)
        .await
        .unwrap();
    sha
}

#[tokio::test]
async fn who_may_submit_what_and_what_must_be_uploaded_first() {
    let dir = tempfile::tempdir().unwrap();
    let curation = curation(dir.path()).await;
    let photo = curator_testdata::phone_jpeg(3);
    let sha = Sha256::of_bytes(&photo);

    let asked = missing(&curation, "v01", &[sha.to_hex(), sha.to_hex()]).unwrap();
    assert_eq!(
        asked,
        vec![MissingContent {
            sha256: sha,
            resumable: None
        }]
    );
    assert!(matches!(
        missing(&curation, "v01", &["beef".into()]),
        Err(SubmissionError::InvalidSha256(_))
    ));

    let refused = submit(
        &curation,
        request("v01", false, "model_views", &[("H1/a.jpg", sha)]),
    )
    .await;
    assert!(matches!(refused, Err(SubmissionError::StudioWork)));
    let refused = submit(
        &curation,
        request("v01", false, "queries", &[("v02/a.jpg", sha)]),
    )
    .await;
    assert!(matches!(
        refused,
        Err(SubmissionError::OthersQueries { .. })
    ));
    let twice = [("v01/a.jpg", sha), ("v01/a.jpg", sha)];
    let refused = submit(&curation, request("v01", false, "queries", &twice)).await;
    assert!(matches!(refused, Err(SubmissionError::NamedTwice(_))));
    let refused = submit(
        &curation,
        request("v01", false, "queries", &[("v01/a.jpg", sha)]),
    )
    .await;
    assert_eq!(
        refused.unwrap_err().to_string(),
        "the server has no content with the SHA-256 given for \"v01/a.jpg\": upload it first"
    );

    // Uploaded by v01, the content is no longer missing for v01, but still for v02.
    upload(&curation, "v01", photo).await;
    assert!(
        missing(&curation, "v01", &[sha.to_hex()])
            .unwrap()
            .is_empty()
    );
    assert_eq!(missing(&curation, "v02", &[sha.to_hex()]).unwrap().len(), 1);

    // Model views need the product catalogue, which this store does not have yet.
    let views = submit(
        &curation,
        request("m", true, "model_views", &[("H0001/a.jpg", sha)]),
    )
    .await;
    assert!(
        matches!(views, Err(SubmissionError::BlobMissing(_))),
        "{views:?}"
    );
}

#[tokio::test]
async fn a_journey_is_stored_and_aligned_on_arrival() {
    let dir = tempfile::tempdir().unwrap();
    let curation = curation(&dir.path().join("store")).await;
    let folder = dir.path().join("journey");
    let spec = curator_testdata::journey::JourneySpec::default();
    curator_testdata::journey::write_journey_folder(&folder, &spec).unwrap();
    let volunteer =
        journey_volunteer(&std::fs::read(folder.join("journey.toml")).unwrap()).unwrap();
    let mut files = Vec::new();
    for entry in walk(&folder) {
        let relative = entry
            .strip_prefix(&folder)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let sha = upload(&curation, &volunteer, std::fs::read(&entry).unwrap()).await;
        files.push((relative, sha));
    }
    let named: Vec<(&str, Sha256)> = files.iter().map(|(p, s)| (p.as_str(), *s)).collect();

    // Uploads are their owner's: another volunteer cannot submit them, nor another's journey.
    let other = submit(&curation, request("v99", false, "journey", &named)).await;
    assert!(
        matches!(other, Err(SubmissionError::BlobMissing(_))),
        "{other:?}"
    );
    let manifest = std::fs::read(folder.join("journey.toml")).unwrap();
    let sha = upload(&curation, "v99", manifest).await;
    let other = submit(
        &curation,
        request("v99", false, "journey", &[("journey.toml", sha)]),
    )
    .await;
    assert!(
        matches!(other, Err(SubmissionError::OthersJourney { .. })),
        "{other:?}"
    );

    let outcome = submit(&curation, request(&volunteer, false, "journey", &named))
        .await
        .unwrap();
    assert_eq!(outcome.count(Verdict::Accepted), files.len());
    assert_eq!(outcome.contributions.len(), 1);
    let journey_id: i64 = outcome.contributions[0].subject.parse().unwrap();
    assert!(
        curation
            .store()
            .alignment(journey_id)
            .await
            .unwrap()
            .is_some()
    );
    assert!(
        outcome
            .findings
            .iter()
            .all(|f| matches!(f, wire::Finding::Alignment(_)))
    );
    // The answer reads back on the client's side as it was sent.
    let sent = serde_json::to_value(outcome.answer()).unwrap();
    let read: wire::SubmissionAnswer = serde_json::from_value(sent).unwrap();
    assert_eq!(read, outcome.answer());
    assert_eq!(read.contribution.unwrap().state, "pending");
    // The uploads are used up.
    assert!(
        curation
            .uploads()
            .complete_file(&volunteer, &files[0].1)
            .is_none()
    );
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(walk(&path));
        } else {
            out.push(path);
        }
    }
    out.sort();
    out
}
