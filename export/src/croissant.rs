//! `metadata.json`: the export described in MLCommons Croissant 1.0, so that Croissant
//! loaders (`mlcroissant`, TFDS, Hugging Face) read the split tables without custom code.
//!
//! Shape:
//! - `distribution`: one `cr:FileObject` per split table (relative `contentUrl`, size,
//!   SHA-256); one `cr:FileSet` per role gathering `splits/*/<role>.csv`; one `cr:FileSet` per
//!   media type under `files/`, by glob rather than one object per file, since an export can
//!   hold a hundred thousand frames (their checksums are in `SHA256SUMS`).
//! - `recordSet`: `splits` (`dataType` `cr:Split`), listing the roles present with their
//!   Croissant split URL; then one record set per role, over that role's file set, with a
//!   field per column plus the fold (from the table's folder) and the split (from the table's
//!   file name, referencing `splits`).
//!
//! The split field reads the file name and the fold the full path on purpose: mlcroissant
//! rewrites the source column of a referencing field in place while joining, so a second
//! field reading the same file property would see the rewritten value.

use std::collections::{BTreeMap, BTreeSet};

use serde_json::{Map, Value, json};

use crate::description::{ColumnType, Dataset, ExportDescription, ExportFile, SplitTable};

const CONFORMS_TO: &str = "http://mlcommons.org/croissant/1.0";

/// The `@context` of Croissant 1.0 as its reference implementation writes it.
fn context() -> Value {
    json!({
        "@language": "en",
        "@vocab": "https://schema.org/",
        "citeAs": "cr:citeAs",
        "column": "cr:column",
        "conformsTo": "dct:conformsTo",
        "cr": "http://mlcommons.org/croissant/",
        "rai": "http://mlcommons.org/croissant/RAI/",
        "data": {"@id": "cr:data", "@type": "@json"},
        "dataType": {"@id": "cr:dataType", "@type": "@vocab"},
        "dct": "http://purl.org/dc/terms/",
        "equivalentProperty": "cr:equivalentProperty",
        "examples": {"@id": "cr:examples", "@type": "@json"},
        "extract": "cr:extract",
        "field": "cr:field",
        "fileProperty": "cr:fileProperty",
        "fileObject": "cr:fileObject",
        "fileSet": "cr:fileSet",
        "format": "cr:format",
        "includes": "cr:includes",
        "isLiveDataset": "cr:isLiveDataset",
        "jsonPath": "cr:jsonPath",
        "key": "cr:key",
        "md5": "cr:md5",
        "parentField": "cr:parentField",
        "path": "cr:path",
        "recordSet": "cr:recordSet",
        "references": "cr:references",
        "regex": "cr:regex",
        "repeated": "cr:repeated",
        "replace": "cr:replace",
        "samplingRate": "cr:samplingRate",
        "sc": "https://schema.org/",
        "separator": "cr:separator",
        "source": "cr:source",
        "subField": "cr:subField",
        "transform": "cr:transform"
    })
}

/// `metadata.json` for the export `d`: pretty JSON with a trailing newline, the same bytes
/// for the same description (keys sorted, tables and files in path order).
pub fn metadata_json(d: &ExportDescription) -> String {
    let mut tables: Vec<&SplitTable> = d.tables.iter().collect();
    tables.sort_by(|a, b| a.file.path.cmp(&b.file.path));
    let roles = roles_in_order(&tables);

    let mut distribution: Vec<Value> = tables.iter().map(|t| table_object(t)).collect();
    distribution.extend(roles.iter().map(|role| role_file_set(role)));
    distribution.extend(media_file_sets(&d.files, d));

    let mut record_sets = vec![splits_record_set(&roles)];
    record_sets.extend(roles.iter().map(|role| role_record_set(d, role)));

    let mut dataset = Map::new();
    dataset.insert("@context".into(), context());
    dataset.insert("@type".into(), "sc:Dataset".into());
    dataset.insert("conformsTo".into(), CONFORMS_TO.into());
    dataset.insert(
        "name".into(),
        format!(
            "{} release {}, benchmark {}",
            d.dataset.title(),
            d.release,
            d.benchmark
        )
        .into(),
    );
    dataset.insert("description".into(), description(d).into());
    dataset.insert("version".into(), d.version.clone().into());

    dataset.insert("datePublished".into(), d.release_date.clone().into());
    dataset.insert("license".into(), license(d.license.as_deref()));
    dataset.insert("citeAs".into(), cite_as(d).into());
    dataset.insert("keywords".into(), json!(keywords(d.dataset)));
    dataset.insert(
        "rai:dataCollection".into(),
        data_collection(d.dataset).into(),
    );
    dataset.insert(
        "rai:personalSensitiveInformation".into(),
        "Volunteers appear only under pseudonyms. GPS positions, device serial numbers and \
         owner names are removed from the metadata of every released file; privacy.json \
         records what was removed."
            .into(),
    );
    dataset.insert("distribution".into(), distribution.into());
    dataset.insert("recordSet".into(), record_sets.into());

    let mut text =
        serde_json::to_string_pretty(&Value::Object(dataset)).expect("JSON values serialise");
    text.push('\n');
    text
}

fn description(d: &ExportDescription) -> String {
    let what = match d.dataset {
        Dataset::Rsm => {
            "RSM: video of indoor journeys along the corridors of one building, each frame \
             labelled with how far along the corridor (in metres) the camera was, measured \
             with a surveyor's wheel."
        }
        Dataset::Short => {
            "SHORT (Small Hand-held Object Recognition Test): grocery products photographed \
             on a studio turntable (the model views) and photographed and filmed by volunteers \
             with their own phones, sighted and blindfolded (the queries)."
        }
    };
    let pictures = match d.dataset {
        Dataset::Rsm => "frames",
        Dataset::Short => "model views",
    };
    format!(
        "{what} This export holds the {} benchmark of release {}: {} Its {pictures} are at \
         the {} rendition.",
        d.benchmark, d.release, d.protocol, d.rendition
    )
}

/// A URL or a single identifier (`CC-BY-4.0`) is kept as given; longer text becomes a
/// `CreativeWork` holding it. With no licence, a `CreativeWork` says so rather than leaving
/// the property out, so readers are not left to guess.
fn license(license: Option<&str>) -> Value {
    let Some(text) = license.map(str::trim).filter(|text| !text.is_empty()) else {
        return json!({
            "@type": "sc:CreativeWork",
            "name": "not stated in this release; ask the maintainers"
        });
    };
    if text.split_whitespace().count() == 1 {
        return text.into();
    }
    json!({"@type": "sc:CreativeWork", "name": "licence given with the release", "text": text})
}

/// The citation given with the release, or else the release's identity, which is what a
/// reader needs to name exactly this data.
fn cite_as(d: &ExportDescription) -> String {
    match d.citation.as_deref().map(str::trim) {
        Some(citation) if !citation.is_empty() => citation.to_owned(),
        _ => format!(
            "{} release {} (version {}, {}; manifest SHA-256 {}), benchmark {}, created with \
             curator {}",
            d.dataset.title(),
            d.release,
            d.version,
            d.release_date,
            d.manifest_sha256,
            d.benchmark,
            d.tool_version
        ),
    }
}

fn keywords(dataset: Dataset) -> [&'static str; 4] {
    match dataset {
        Dataset::Rsm => [
            "computer vision",
            "visual localisation",
            "indoor navigation",
            "video",
        ],
        Dataset::Short => [
            "computer vision",
            "object recognition",
            "grocery products",
            "assistive technology",
        ],
    }
}

fn data_collection(dataset: Dataset) -> &'static str {
    match dataset {
        Dataset::Rsm => {
            "Volunteers walked corridors filming with a phone (LG Nexus 4) or Google Glass \
             while a surveyor's wheel was pushed alongside; the wheel's encoder is wired to a \
             Raspberry Pi kept on network time. Each frame's own timestamp is placed on the \
             wheel clock and its position interpolated from the wheel log, never extrapolated."
        }
        Dataset::Short => {
            "Model views: each product on a turntable in a studio, 3 camera elevations × 12 \
             rotations, Nikon D7000, chroma-key background, with a binary object mask. \
             Queries: volunteers' own phone photos and five-second videos of the products, in \
             a sighted and a blindfolded session, with no other instructions."
        }
    }
}

/// Roles in a fixed order (the usual split order, then any other role by name).
fn roles_in_order(tables: &[&SplitTable]) -> Vec<String> {
    const ORDER: [&str; 5] = ["database", "query", "train", "validation", "test"];
    let present: BTreeSet<&str> = tables.iter().map(|t| t.role.as_str()).collect();
    let mut roles: Vec<String> = ORDER
        .iter()
        .filter(|role| present.contains(*role))
        .map(|role| (*role).to_owned())
        .collect();
    roles.extend(
        present
            .iter()
            .filter(|role| !ORDER.contains(*role))
            .map(|role| (*role).to_owned()),
    );
    roles
}

/// The Croissant split a role plays: the database is what queries are matched against and
/// what anything learnt may see, so it is the training split; queries are the test split.
fn split_url(role: &str) -> Option<&'static str> {
    match role {
        "train" | "database" => Some("cr:TrainingSplit"),
        "validation" => Some("cr:ValidationSplit"),
        "test" | "query" => Some("cr:TestSplit"),
        _ => None,
    }
}

fn split_description(role: &str) -> String {
    match role {
        "query" => "queries: the frames or pictures to localise or recognise".to_owned(),
        "database" => "database: the frames queries are matched against".to_owned(),
        "train" => "train: what a method may learn from or match against".to_owned(),
        "validation" => "validation: held out from training, for choosing settings".to_owned(),
        "test" => "test: what a method is scored on".to_owned(),
        other => format!("{other}: tables splits/<fold>/{other}.csv"),
    }
}

fn table_object(table: &SplitTable) -> Value {
    json!({
        "@type": "cr:FileObject",
        "@id": table.file.path,
        "name": table.file.path,
        "description": format!(
            "The {} table of fold {}: {} rows.",
            table.role, table.fold, table.rows
        ),
        "contentUrl": table.file.path,
        "contentSize": format!("{} B", table.file.bytes),
        "encodingFormat": "text/csv",
        "sha256": table.file.sha256.to_hex(),
    })
}

fn role_file_set_id(role: &str) -> String {
    format!("{role}-tables")
}

fn role_file_set(role: &str) -> Value {
    let id = role_file_set_id(role);
    json!({
        "@type": "cr:FileSet",
        "@id": id,
        "name": id,
        "description": format!(
            "Every {role} table, one per fold: the same files as the splits/*/{role}.csv \
             file objects, gathered for the {role} record set."
        ),
        "encodingFormat": "text/csv",
        "includes": format!("splits/*/{role}.csv"),
    })
}

/// One file set per media type. Globs name the extensions present, with `files/*.ext` for
/// files directly under `files/` and `files/**/*.ext` for deeper ones, so that both
/// fnmatch-style matchers (mlcroissant, where `*` crosses `/`) and path globs find them.
fn media_file_sets(files: &[ExportFile], d: &ExportDescription) -> Vec<Value> {
    struct Group {
        includes: BTreeSet<String>,
        count: u64,
        bytes: u64,
    }
    let mut groups: BTreeMap<&str, Group> = BTreeMap::new();
    for file in files {
        let group = groups.entry(file.media_type.as_str()).or_insert(Group {
            includes: BTreeSet::new(),
            count: 0,
            bytes: 0,
        });
        group.count += 1;
        group.bytes += file.bytes;
        let (folder, name) = file.path.rsplit_once('/').unwrap_or(("", &file.path));
        let pattern = match name.rsplit_once('.') {
            Some((stem, extension)) if !stem.is_empty() => {
                if folder == "files" {
                    format!("files/*.{extension}")
                } else {
                    format!("files/**/*.{extension}")
                }
            }
            // A name without an extension cannot be matched by type: name the file itself.
            _ => file.path.clone(),
        };
        group.includes.insert(pattern);
    }
    groups
        .into_iter()
        .map(|(media_type, group)| {
            let id = format!("files-{}", media_type.replace('/', "-"));
            let includes: Vec<String> = group.includes.into_iter().collect();
            // The pictures whose size the export's rendition fixes: RSM frames, SHORT views.
            let sized = match d.dataset {
                Dataset::Rsm => media_type == "image/jpeg",
                Dataset::Short => media_type.starts_with("image/"),
            };
            let rendition = if sized {
                let what = match d.dataset {
                    Dataset::Rsm => "frames",
                    Dataset::Short => "model views",
                };
                format!(
                    " The {what} among them are at the {} rendition.",
                    d.rendition
                )
            } else {
                String::new()
            };
            json!({
                "@type": "cr:FileSet",
                "@id": id,
                "name": id,
                "description": format!(
                    "{} files of type {media_type} under files/ ({} bytes in all); their \
                     SHA-256 checksums are in SHA256SUMS.{rendition}",
                    group.count, group.bytes
                ),
                "encodingFormat": media_type,
                "includes": includes,
            })
        })
        .collect()
}

fn splits_record_set(roles: &[String]) -> Value {
    let data: Vec<Value> = roles
        .iter()
        .map(|role| {
            let mut row = Map::new();
            row.insert("splits/name".into(), role.as_str().into());
            if let Some(url) = split_url(role) {
                row.insert("splits/url".into(), url.into());
            }
            row.insert("splits/description".into(), split_description(role).into());
            Value::Object(row)
        })
        .collect();
    json!({
        "@type": "cr:RecordSet",
        "@id": "splits",
        "name": "splits",
        "description": "The roles of this export's tables, with the Croissant split each plays.",
        "dataType": "cr:Split",
        "key": {"@id": "splits/name"},
        "field": [
            {
                "@type": "cr:Field",
                "@id": "splits/name",
                "name": "name",
                "description": "The role, as in splits/<fold>/<role>.csv.",
                "dataType": "sc:Text",
            },
            {
                "@type": "cr:Field",
                "@id": "splits/url",
                "name": "url",
                "description": "The Croissant split: cr:TrainingSplit, cr:ValidationSplit or \
                    cr:TestSplit.",
                "dataType": "sc:URL",
            },
            {
                "@type": "cr:Field",
                "@id": "splits/description",
                "name": "description",
                "description": "What the role holds.",
                "dataType": "sc:Text",
            },
        ],
        "data": data,
    })
}

fn data_type(column: ColumnType) -> &'static str {
    match column {
        ColumnType::Text => "sc:Text",
        ColumnType::Integer => "sc:Integer",
        ColumnType::Float => "sc:Float",
        ColumnType::Boolean => "sc:Boolean",
    }
}

/// `wanted`, or `table_<wanted>` (then with a number) if a column already has that name.
fn free_name(d: &ExportDescription, wanted: &str) -> String {
    let taken = |name: &str| d.columns.iter().any(|c| c.name == name);
    if !taken(wanted) {
        return wanted.to_owned();
    }
    let mut name = format!("table_{wanted}");
    let mut n = 2;
    while taken(&name) {
        name = format!("table_{wanted}_{n}");
        n += 1;
    }
    name
}

fn role_record_set(d: &ExportDescription, role: &str) -> Value {
    let file_set = json!({"@id": role_file_set_id(role)});
    let escaped = regex_escape(role);
    let fold = free_name(d, "fold");
    let split = free_name(d, "split");
    let mut fields = vec![
        json!({
            "@type": "cr:Field",
            "@id": format!("{role}/{fold}"),
            "name": fold,
            "description": "The fold of the row's table: the folder under splits/.",
            "dataType": "sc:Text",
            "source": {
                "fileSet": file_set,
                "extract": {"fileProperty": "fullpath"},
                "transform": {"regex": format!("^splits/([^/]+)/{escaped}\\.csv$")},
            },
        }),
        json!({
            "@type": "cr:Field",
            "@id": format!("{role}/{split}"),
            "name": split,
            "description": "The role of the row's table, one of the splits record set.",
            "dataType": "sc:Text",
            "references": {"field": {"@id": "splits/name"}},
            "source": {
                "fileSet": file_set,
                "extract": {"fileProperty": "filename"},
                // The suffix is optional because the join hands the already extracted role to
                // the same transform a second time.
                "transform": {"regex": format!("^({escaped})(?:\\.csv)?$")},
            },
        }),
    ];
    fields.extend(d.columns.iter().map(|column| {
        json!({
            "@type": "cr:Field",
            "@id": format!("{role}/{}", column.name),
            "name": column.name,
            "description": column.description,
            "dataType": data_type(column.data_type),
            "source": {"fileSet": file_set, "extract": {"column": column.name}},
        })
    }));
    let table_count = d.tables.iter().filter(|t| t.role == role).count();
    let rows: usize = d
        .tables
        .iter()
        .filter(|t| t.role == role)
        .map(|t| t.rows)
        .sum();
    json!({
        "@type": "cr:RecordSet",
        "@id": role,
        "name": role,
        "description": format!(
            "The rows of every {role} table ({table_count} tables, {rows} rows), each with \
             its fold."
        ),
        "field": fields,
    })
}

/// Escapes everything but ASCII letters, digits, `-` and `_` for a regular expression.
fn regex_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if !(c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use std::path::Path;
    use std::process::Command;

    use curator_schema::Sha256;

    use super::*;
    use crate::description::Column;

    /// A description of a small export, with the tables' and files' bytes, so that tests can
    /// both describe it and write it to disk.
    pub(crate) struct Sample {
        pub description: ExportDescription,
        pub contents: Vec<(String, Vec<u8>)>,
    }

    fn export_file(path: &str, bytes: &[u8], media_type: &str) -> ExportFile {
        ExportFile {
            path: path.to_owned(),
            sha256: Sha256::of_bytes(bytes),
            bytes: bytes.len() as u64,
            media_type: media_type.to_owned(),
        }
    }

    fn sample(
        dataset: Dataset,
        benchmark: &str,
        columns: Vec<Column>,
        tables: &[(&str, &str, &[&str])],
        files: &[(&str, &str)],
    ) -> Sample {
        let header: Vec<&str> = columns.iter().map(|c| c.name).collect();
        let mut contents = Vec::new();
        let mut split_tables = Vec::new();
        for (fold, role, rows) in tables {
            let mut text = header.join(",");
            text.push('\n');
            for row in *rows {
                text.push_str(row);
                text.push('\n');
            }
            let path = format!("splits/{fold}/{role}.csv");
            split_tables.push(SplitTable {
                fold: (*fold).to_owned(),
                role: (*role).to_owned(),
                file: export_file(&path, text.as_bytes(), "text/csv"),
                rows: rows.len(),
            });
            contents.push((path, text.into_bytes()));
        }
        let mut export_files = Vec::new();
        for (path, media_type) in files {
            // Tiny stand-ins: the loaders read the tables, not the pictures.
            let bytes = format!("{path} bytes").into_bytes();
            export_files.push(export_file(path, &bytes, media_type));
            contents.push(((*path).to_owned(), bytes));
        }
        let release = format!("{}-1.0.0", dataset.as_str());
        Sample {
            description: ExportDescription {
                dataset,
                release,
                version: "1.0.0".to_owned(),
                parent: None,
                release_date: "2026-12-12T08:00:00Z".to_owned(),
                manifest_sha256: Sha256::of_bytes(b"manifest"),
                tool_version: "0.1.0".to_owned(),
                notes: "First release.".to_owned(),
                license: Some("CC-BY-4.0".to_owned()),
                citation: Some("@misc{rsm, title={RSM}}".to_owned()),
                benchmark: benchmark.parse().expect("a known benchmark"),
                protocol: "Leave one journey out.".to_owned(),
                columns,
                tables: split_tables,
                files: export_files,
                counts: BTreeMap::from([("journeys".to_owned(), 2), ("corridor C3".to_owned(), 3)]),
                consent_forms: vec!["consent-v1".to_owned()],
                rendition: crate::description::ExportRendition::default_for(dataset),
            },
            contents,
        }
    }

    pub(crate) fn rsm_sample() -> Sample {
        let columns = vec![
            Column {
                name: "path",
                data_type: ColumnType::Text,
                description: "The frame, relative to the export folder.",
            },
            Column {
                name: "journey",
                data_type: ColumnType::Text,
                description: "Corridor and pass of the frame's journey.",
            },
            Column {
                name: "frame_index",
                data_type: ColumnType::Integer,
                description: "Index of the frame in its journey.",
            },
            Column {
                name: "position_m",
                data_type: ColumnType::Float,
                description: "Metres from the corridor's start; empty when not aligned.",
            },
            Column {
                name: "aligned",
                data_type: ColumnType::Boolean,
                description: "Whether the frame has a position.",
            },
        ];
        let p04: &[&str] = &[
            "files/rsm/C3/P04/000000.jpg,C3-P04,0,0.0,true",
            "files/rsm/C3/P04/000001.jpg,C3-P04,1,,false",
        ];
        let p05: &[&str] = &["files/rsm/C3/P05/000000.jpg,C3-P05,0,0.5,true"];
        sample(
            Dataset::Rsm,
            "rsm-loo",
            columns,
            &[
                ("C3-P04", "query", p04),
                ("C3-P04", "database", p05),
                ("C3-P05", "query", p05),
                ("C3-P05", "database", p04),
            ],
            &[
                ("files/rsm/C3/P04/000000.jpg", "image/jpeg"),
                ("files/rsm/C3/P04/000001.jpg", "image/jpeg"),
                ("files/rsm/C3/P05/000000.jpg", "image/jpeg"),
            ],
        )
    }

    fn short_sample() -> Sample {
        let columns = vec![
            Column {
                name: "path",
                data_type: ColumnType::Text,
                description: "The picture, relative to the export folder.",
            },
            Column {
                name: "product_id",
                data_type: ColumnType::Text,
                description: "The product shown.",
            },
            Column {
                name: "ts2",
                data_type: ColumnType::Boolean,
                description: "Whether the view is in training subset TS2.",
            },
        ];
        sample(
            Dataset::Short,
            "short-by-volunteer",
            columns,
            &[
                (
                    "seed-1",
                    "train",
                    &[
                        "files/short/prd001/a.jpg,prd001,true",
                        "files/short/prd002/b.png,prd002,false",
                    ],
                ),
                (
                    "seed-1",
                    "validation",
                    &["files/short/v/c.mp4,prd001,false"],
                ),
                ("seed-1", "test", &[]),
            ],
            &[
                ("files/short/prd001/a.jpg", "image/jpeg"),
                ("files/short/prd002/b.png", "image/png"),
                ("files/short/v/c.mp4", "video/mp4"),
                ("files/top.jpg", "image/jpeg"),
            ],
        )
    }

    fn parse(d: &ExportDescription) -> Value {
        serde_json::from_str(&metadata_json(d)).expect("metadata.json is JSON")
    }

    fn record_set<'a>(metadata: &'a Value, id: &str) -> &'a Value {
        metadata["recordSet"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["@id"] == id)
            .unwrap_or_else(|| panic!("no record set {id}"))
    }

    #[test]
    fn dataset_level_properties() {
        let sample = rsm_sample();
        let text = metadata_json(&sample.description);
        assert!(text.ends_with("}\n"));
        let metadata: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(metadata["@type"], "sc:Dataset");
        assert_eq!(metadata["conformsTo"], CONFORMS_TO);
        assert_eq!(
            metadata["@context"]["cr"],
            "http://mlcommons.org/croissant/"
        );
        assert_eq!(metadata["version"], "1.0.0");
        assert_eq!(metadata["datePublished"], "2026-12-12T08:00:00Z");
        assert_eq!(metadata["license"], "CC-BY-4.0");
        assert_eq!(metadata["citeAs"], "@misc{rsm, title={RSM}}");
        assert!(
            metadata["description"]
                .as_str()
                .unwrap()
                .contains("Leave one journey out.")
        );
        assert!(metadata["name"].as_str().unwrap().contains("rsm-loo"));
    }

    #[test]
    fn missing_licence_and_citation_are_said_so() {
        let mut d = rsm_sample().description;
        d.license = None;
        d.citation = None;
        let metadata = parse(&d);
        assert_eq!(
            metadata["license"]["name"],
            "not stated in this release; ask the maintainers"
        );
        let cite = metadata["citeAs"].as_str().unwrap();
        assert!(cite.contains("rsm-1.0.0") && cite.contains(&d.manifest_sha256.to_hex()));

        d.license = Some("Free for research; no redistribution.".to_owned());
        assert_eq!(
            parse(&d)["license"]["text"],
            "Free for research; no redistribution."
        );
        d.license = Some("https://example.org/licence".to_owned());
        assert_eq!(parse(&d)["license"], "https://example.org/licence");
    }

    #[test]
    fn distribution_has_a_file_object_per_table_and_file_sets() {
        let sample = rsm_sample();
        let metadata = parse(&sample.description);
        let distribution = metadata["distribution"].as_array().unwrap();
        let objects: Vec<&Value> = distribution
            .iter()
            .filter(|f| f["@type"] == "cr:FileObject")
            .collect();
        assert_eq!(objects.len(), 4);
        let table = &sample.description.tables[0];
        let object = objects
            .iter()
            .find(|o| o["contentUrl"] == table.file.path)
            .unwrap();
        assert_eq!(object["sha256"], table.file.sha256.to_hex());
        assert_eq!(object["encodingFormat"], "text/csv");
        assert_eq!(object["contentSize"], format!("{} B", table.file.bytes));

        let sets: BTreeMap<&str, &Value> = distribution
            .iter()
            .filter(|f| f["@type"] == "cr:FileSet")
            .map(|f| (f["@id"].as_str().unwrap(), f))
            .collect();
        assert_eq!(
            sets.keys().copied().collect::<Vec<_>>(),
            ["database-tables", "files-image-jpeg", "query-tables"]
        );
        assert_eq!(sets["query-tables"]["includes"], "splits/*/query.csv");
        assert_eq!(
            sets["files-image-jpeg"]["includes"],
            json!(["files/**/*.jpg"])
        );

        let short = parse(&short_sample().description);
        let includes: Vec<&Value> = short["distribution"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["@id"] == "files-image-jpeg")
            .map(|f| &f["includes"])
            .collect();
        assert_eq!(includes, [&json!(["files/**/*.jpg", "files/*.jpg"])]);
    }

    #[test]
    fn record_sets_carry_columns_fold_and_split() {
        let metadata = parse(&rsm_sample().description);
        let ids: Vec<&str> = metadata["recordSet"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["@id"].as_str().unwrap())
            .collect();
        assert_eq!(ids, ["splits", "database", "query"]);

        let splits = record_set(&metadata, "splits");
        assert_eq!(splits["dataType"], "cr:Split");
        assert_eq!(splits["data"][0]["splits/name"], "database");
        assert_eq!(splits["data"][0]["splits/url"], "cr:TrainingSplit");
        assert_eq!(splits["data"][1]["splits/url"], "cr:TestSplit");

        let query = record_set(&metadata, "query");
        let fields = query["field"].as_array().unwrap();
        let names: Vec<&str> = fields.iter().map(|f| f["name"].as_str().unwrap()).collect();
        assert_eq!(
            names,
            [
                "fold",
                "split",
                "path",
                "journey",
                "frame_index",
                "position_m",
                "aligned"
            ]
        );
        assert_eq!(fields[1]["references"]["field"]["@id"], "splits/name");
        assert_eq!(fields[4]["dataType"], "sc:Integer");
        assert_eq!(fields[5]["dataType"], "sc:Float");
        assert_eq!(fields[6]["dataType"], "sc:Boolean");
        assert_eq!(fields[2]["source"]["extract"]["column"], "path");
        assert_eq!(fields[2]["source"]["fileSet"]["@id"], "query-tables");

        let short = parse(&short_sample().description);
        let urls: Vec<&Value> = record_set(&short, "splits")["data"]
            .as_array()
            .unwrap()
            .iter()
            .map(|row| &row["splits/url"])
            .collect();
        assert_eq!(
            urls,
            [
                &json!("cr:TrainingSplit"),
                &json!("cr:ValidationSplit"),
                &json!("cr:TestSplit")
            ]
        );
    }

    #[test]
    fn a_column_named_fold_keeps_its_name() {
        let mut d = rsm_sample().description;
        d.columns[1].name = "fold";
        let metadata = parse(&d);
        let names: Vec<&str> = record_set(&metadata, "query")["field"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["name"].as_str().unwrap())
            .collect();
        assert_eq!(&names[..3], ["table_fold", "split", "path"]);
        assert!(names.contains(&"fold"));
    }

    #[test]
    fn output_is_deterministic() {
        let mut d = rsm_sample().description;
        let first = metadata_json(&d);
        assert_eq!(first, metadata_json(&d.clone()));
        // The order tables were gathered in does not change the bytes.
        d.tables.reverse();
        assert_eq!(first, metadata_json(&d));
    }

    fn write_export(dir: &Path, sample: &Sample) {
        for (path, bytes) in &sample.contents {
            let path = dir.join(path);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, bytes).unwrap();
        }
        std::fs::write(
            dir.join("metadata.json"),
            metadata_json(&sample.description),
        )
        .unwrap();
    }

    /// Loads every record set with mlcroissant and prints, as JSON, the number of records
    /// per record set, the number per role and fold, and the validation issues.
    const LOAD: &str = r#"
import collections, json, sys
import mlcroissant as mlc
ds = mlc.Dataset(sys.argv[1])
counts, folds = {}, {}
for rs in ds.metadata.record_sets:
    records = list(ds.records(rs.uuid))
    counts[rs.uuid] = len(records)
    if rs.uuid != "splits":
        per_fold = collections.Counter()
        for r in records:
            fold = r[rs.uuid + "/fold"]
            per_fold[fold.decode() if isinstance(fold, bytes) else fold] += 1
            split = r[rs.uuid + "/split"]
            assert (split.decode() if isinstance(split, bytes) else split) == rs.uuid
        folds[rs.uuid] = dict(per_fold)
issues = ds.metadata.ctx.issues
print(json.dumps({"counts": counts, "folds": folds,
                  "errors": sorted(issues.errors), "warnings": sorted(issues.warnings)}))
"#;

    fn mlcroissant_available() -> bool {
        Command::new("python3")
            .args(["-c", "import mlcroissant"])
            .output()
            .is_ok_and(|output| output.status.success())
    }

    #[test]
    fn mlcroissant_loads_every_record_set() {
        if !mlcroissant_available() {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI is set but python3 cannot import mlcroissant (.ci/run installs it)"
            );
            eprintln!(
                "skipping mlcroissant_loads_every_record_set: python3 cannot import mlcroissant \
                 (pip install mlcroissant)"
            );
            return;
        }
        for sample in [rsm_sample(), short_sample()] {
            let dir = tempfile::tempdir().unwrap();
            write_export(dir.path(), &sample);
            let metadata = dir.path().join("metadata.json");

            let output = Command::new("python3")
                .args(["-c", LOAD])
                .arg(&metadata)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert!(output.status.success(), "mlcroissant failed: {stderr}");
            let report: Value = serde_json::from_slice(&output.stdout).unwrap();
            assert_eq!(report["errors"], json!([]), "{report}");
            assert_eq!(report["warnings"], json!([]), "{report}");
            assert!(
                !stderr.contains("Could not match"),
                "a transform failed: {stderr}"
            );

            let d = &sample.description;
            let roles = roles_in_order(&d.tables.iter().collect::<Vec<_>>());
            assert_eq!(report["counts"]["splits"], roles.len());
            for role in &roles {
                let tables: Vec<&SplitTable> =
                    d.tables.iter().filter(|t| &t.role == role).collect();
                let rows: usize = tables.iter().map(|t| t.rows).sum();
                assert_eq!(report["counts"][role], rows, "{role}: {report}");
                for table in tables.iter().filter(|t| t.rows > 0) {
                    assert_eq!(report["folds"][role][&table.fold], table.rows, "{report}");
                }
            }

            let validate = Command::new("mlcroissant")
                .args(["validate", "--jsonld"])
                .arg(&metadata)
                .output();
            // The command-line entry point may be off PATH where the module is installed.
            if let Ok(validate) = validate {
                let stderr = String::from_utf8_lossy(&validate.stderr);
                assert!(validate.status.success(), "mlcroissant validate: {stderr}");
                assert!(
                    !stderr.contains("warning"),
                    "mlcroissant validate: {stderr}"
                );
            }
        }
    }
}
