use super::*;

fn entry(id: &str, owner: &str, declared: Option<Sha256>) -> Entry {
    Entry {
        info: Info {
            id: id.into(),
            owner: owner.into(),
            length: 1,
            filename: None,
            declared,
            created_unix_s: 0,
        },
        complete: None,
        busy: Arc::default(),
        synced: Arc::default(),
    }
}

#[test]
fn the_table_finds_uploads_by_owner_and_content() {
    let a = Sha256::of_bytes(b"a");
    let b = Sha256::of_bytes(b"b");
    let mut table = Table::default();
    table.insert(entry("1", "v01", Some(a)));
    table.insert(entry("2", "v01", None));
    table.insert(entry("3", "v02", Some(a)));
    assert_eq!(table.with_content("v01", &a).len(), 1);
    assert!(table.with_content("v01", &b).is_empty());
    // An upload without a declared hash is found by its content once complete.
    table.set_complete("2", b);
    assert_eq!(table.with_content("v01", &b)[0].info.id, "2");
    assert_eq!(table.with_content("v01", &b)[0].complete, Some(b));
    table.set_complete("1", a);
    assert_eq!(table.with_content("v01", &a).len(), 1, "indexed once");
    table.remove("1");
    table.remove("2");
    assert!(table.with_content("v01", &a).is_empty());
    assert!(table.with_content("v01", &b).is_empty());
    assert_eq!(table.with_content("v02", &a).len(), 1);
    assert_eq!(table.by_content.len(), 1);
}

const LIMITS: UploadLimits = UploadLimits {
    max_upload_bytes: 1 << 20,
    max_concurrent: 1,
    expiry: Duration::from_secs(3600),
    max_pending_uploads: 100,
    max_pending_bytes: 1 << 24,
};

fn chunks(parts: &[&[u8]]) -> impl Stream<Item = Result<Vec<u8>, String>> + use<> {
    let parts: Vec<Result<Vec<u8>, String>> = parts.iter().map(|p| Ok(p.to_vec())).collect();
    futures_util::stream::iter(parts)
}

fn new_upload(bytes: &[u8], declared: bool) -> NewUpload {
    NewUpload {
        owner: "v01".into(),
        length: bytes.len() as u64,
        filename: Some("IMG_0001.jpg".into()),
        declared: declared.then(|| Sha256::of_bytes(bytes)),
    }
}

#[tokio::test]
async fn an_upload_in_two_appends_is_complete_and_found_by_content() {
    let root = tempfile::tempdir().unwrap();
    let uploads = Arc::new(Uploads::open(root.path(), LIMITS).unwrap());
    let photo = curator_testdata::phone_jpeg(1);
    let (head, tail) = photo.split_at(photo.len() / 2);
    let sha = Sha256::of_bytes(&photo);
    let id = create(&uploads, new_upload(&photo, true)).await.unwrap();
    assert_eq!(uploads.resumable("v01", &sha).unwrap().offset, 0);
    let entry = uploads.entry("v01", &id).unwrap();
    assert!(matches!(
        uploads.entry("v02", &id),
        Err(UploadError::NotFound { .. })
    ));

    let _held = entry.hold().await;
    assert!(matches!(entry.try_hold(), Err(UploadError::Busy { .. })));
    let checksum = Ok(Some(*Sha256::of_bytes(head).as_bytes()));
    let offset = append(&uploads, &entry, 0, checksum, chunks(&[head]))
        .await
        .unwrap();
    assert_eq!(offset, head.len() as u64);
    assert!(uploads.incomplete_named("v01", &sha));
    // A wrong offset and a wrong checksum leave the bytes as they were.
    let wrong = append(&uploads, &entry, 0, Ok(None), chunks(&[tail])).await;
    assert!(
        matches!(wrong, Err(UploadError::OffsetMismatch { claimed: 0, start }) if start == offset)
    );
    let bad = Ok(Some([0u8; 32]));
    let wrong = append(&uploads, &entry, offset, bad, chunks(&[tail])).await;
    assert!(matches!(wrong, Err(UploadError::ChunkMismatch { .. })));
    assert_eq!(uploads.offset(&id).unwrap(), offset);

    let done = append(&uploads, &entry, offset, Ok(None), chunks(&[tail]))
        .await
        .unwrap();
    assert_eq!(done, photo.len() as u64);
    let file = uploads.complete_file("v01", &sha).expect("complete");
    assert_eq!(std::fs::read(file).unwrap(), photo);
    assert!(!uploads.incomplete_named("v01", &sha));
    assert!(uploads.complete_file("v02", &sha).is_none());

    // A reopened store finds it complete; a submission consumes it.
    drop(uploads);
    let uploads = Uploads::open(root.path(), LIMITS).unwrap();
    assert!(uploads.complete_file("v01", &sha).is_some());
    uploads.consume("v01", &[sha]);
    assert!(uploads.complete_file("v01", &sha).is_none());
    assert!(!layout::upload_dir(&layout::uploads_dir(root.path()), &id).exists());
}

#[tokio::test]
async fn content_other_than_declared_removes_the_upload() {
    let root = tempfile::tempdir().unwrap();
    let uploads = Arc::new(Uploads::open(root.path(), LIMITS).unwrap());
    let mut new = new_upload(b"abc", true);
    new.declared = Some(Sha256::of_bytes(b"xyz"));
    let id = create(&uploads, new).await.unwrap();
    let entry = uploads.entry("v01", &id).unwrap();
    let result = append(&uploads, &entry, 0, Ok(None), chunks(&[b"abc"])).await;
    assert!(matches!(result, Err(UploadError::ContentMismatch { .. })));
    assert!(matches!(
        uploads.entry("v01", &id),
        Err(UploadError::NotFound { .. })
    ));
    assert!(matches!(
        uploads.check_length(2 << 20),
        Err(UploadError::TooLarge { .. })
    ));
    let slot = uploads.take_slot("v01").unwrap();
    assert!(matches!(
        uploads.take_slot("v01"),
        Err(UploadError::TooMany { limit: 1 })
    ));
    drop(slot);
    assert!(uploads.take_slot("v01").is_ok());
}

#[tokio::test]
async fn appends_past_the_length_or_cut_short_keep_what_can_be_vouched_for() {
    let root = tempfile::tempdir().unwrap();
    let uploads = Arc::new(Uploads::open(root.path(), LIMITS).unwrap());
    let id = create(&uploads, new_upload(b"abcdef", false))
        .await
        .unwrap();
    let entry = uploads.entry("v01", &id).unwrap();
    let past = append(&uploads, &entry, 0, Ok(None), chunks(&[b"abcdefgh"])).await;
    assert!(matches!(past, Err(UploadError::BeyondLength { length: 6 })));
    assert_eq!(uploads.offset(&id).unwrap(), 0);
    let cut = futures_util::stream::iter(vec![Ok(b"abc".to_vec()), Err("reset".to_string())]);
    let result = append(&uploads, &entry, 0, Ok(None), cut).await;
    assert!(matches!(result, Err(UploadError::BodyIncomplete)));
    assert_eq!(uploads.offset(&id).unwrap(), 3, "kept without a checksum");
    let refused = append(
        &uploads,
        &entry,
        3,
        Err(ChecksumError::Format),
        chunks(&[b"def"]),
    )
    .await;
    assert!(matches!(
        refused,
        Err(UploadError::Checksum(ChecksumError::Format))
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_offset_a_client_is_told_counts_only_synced_bytes() {
    let root = tempfile::tempdir().unwrap();
    let uploads = Arc::new(Uploads::open(root.path(), LIMITS).unwrap());
    let bytes = b"0123456789".to_vec();
    let id = create(&uploads, new_upload(&bytes, false)).await.unwrap();
    let entry = uploads.entry("v01", &id).unwrap();
    // A body whose second half waits: the first half is written but not yet synced.
    let (release, released) = tokio::sync::oneshot::channel::<()>();
    let first = bytes[..5].to_vec();
    let second = bytes[5..].to_vec();
    let body = futures_util::stream::once(async move { Ok::<_, String>(first) }).chain(
        futures_util::stream::once(async move {
            let _ = released.await;
            Ok::<_, String>(second)
        }),
    );
    let appending = {
        let uploads = Arc::clone(&uploads);
        let entry = entry.clone();
        tokio::spawn(async move { append(&uploads, &entry, 0, Ok(None), body).await })
    };
    // The bound only keeps a broken append from hanging the test.
    for _ in 0..600 {
        if uploads.offset(&id).unwrap() == 5 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(uploads.offset(&id).unwrap(), 5, "the first half is on disk");
    assert_eq!(entry.synced_offset(), 0, "but not yet vouched for");
    release.send(()).unwrap();
    assert_eq!(appending.await.unwrap().unwrap(), 10);
    assert_eq!(entry.synced_offset(), 10);
    // After a restart the bytes on disk are the offset.
    let reopened = Uploads::open(root.path(), LIMITS).unwrap();
    assert_eq!(reopened.entry("v01", &id).unwrap().synced_offset(), 10);
}
