//! The SPEC §4 on-disk layouts: which path means which record. Parsing is strict: a path that
//! does not follow the layout is rejected with the reason, never guessed at.

use std::collections::HashMap;
use std::fs;
use std::path::Path;

use curator_schema::{
    AssetRole, Condition, Elevation, FirstRelease, Product, ProductId, Rotation, Volunteer,
};
use serde::Deserialize;

use curator_schema::csv_lines::Lines;
use curator_schema::media::HEIF_STILL_TYPES;

/// The file a volunteer may put in their folder to declare consent and phone.
pub const VOLUNTEER_FILE: &str = "volunteer.toml";

const MODEL_EXPECTED: &str = "expected prdNNN/prdNNN_eE_rRR.jpg or prdNNN/prdNNN_eE_rRR_mask.png";
const QUERY_EXPECTED: &str = "expected <volunteer>/<sighted|blindfolded>/prdNNN/<photo or video>";

/// Why a path, a file's content or a layout file does not follow SPEC §4.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    #[error("wrong place in the model layout: {MODEL_EXPECTED}, found {found:?}")]
    ModelPlace { found: String },
    #[error("folder {folder:?} is not a product id: {MODEL_EXPECTED}")]
    ModelFolder { folder: String },
    #[error("file name {file:?} does not follow the layout: {MODEL_EXPECTED}")]
    ModelFileName { file: String },
    #[error("file name {file:?} does not start with a product id: {MODEL_EXPECTED}")]
    ModelFileProduct { file: String },
    #[error("file {file:?} names product {named} but lies in the folder of {folder}")]
    ProductOutsideItsFolder {
        file: String,
        named: ProductId,
        folder: ProductId,
    },
    #[error("elevation {found:?} in {file:?} is not one of e1, e2, e3 (17, 47, 68 cm)")]
    Elevation { found: String, file: String },
    #[error("rotation {found:?} in {file:?} is not one of r00..r11 (0°..330° by 30°)")]
    Rotation { found: String, file: String },
    #[error("wrong place in the query layout: {QUERY_EXPECTED}, found {found:?}")]
    QueryPlace { found: String },
    #[error(
        "volunteer folder {volunteer:?} is not a pseudonym (1 to 64 letters, digits, '-' or '_')"
    )]
    Pseudonym { volunteer: String },
    #[error(
        "session folder {found:?} is neither \"sighted\" nor \"blindfolded\": {QUERY_EXPECTED}"
    )]
    Condition { found: String },
    #[error("product folder {found:?} is not a product id like prd001: {QUERY_EXPECTED}")]
    QueryProduct { found: String },
    #[error(
        "file {file:?} is neither a still (.jpg, .jpeg, .png, .heic, .heif, .avif) nor a video \
         (.mp4, .mov, .3gp)"
    )]
    QueryFileKind { file: String },
    /// The bytes are not what the file's name and place promise.
    #[error("content is {found} but the name promises {expected}")]
    Content { found: String, expected: String },
    #[error("cannot read: {source}")]
    Read { source: std::io::Error },
    #[error("line 1: cannot read the header: {source}")]
    CatalogueUnreadableHeader { source: csv::Error },
    #[error("line 1: expected the header \"product_id,name,first_release\", found {found:?}")]
    CatalogueHeader { found: String },
    /// A TOML file that does not parse, or holds an unknown key; `message` names the line.
    #[error("{message}")]
    Toml { message: String },
}

/// Where a model-tree file belongs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelPlace {
    pub role: AssetRole,
    pub product_id: ProductId,
    pub elevation: Elevation,
    pub rotation: Rotation,
}

/// Where a query-tree file belongs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueryPlace {
    pub volunteer: String,
    pub condition: Condition,
    pub product_id: ProductId,
    /// The kind of file the name promises: still or video.
    pub role: AssetRole,
}

/// Files that operating systems and cameras drop into folders and that are not contributions.
pub fn is_clutter(file_name: &str) -> bool {
    file_name.starts_with('.')
        || file_name.eq_ignore_ascii_case("Thumbs.db")
        || file_name.eq_ignore_ascii_case("desktop.ini")
}

/// Parses `prdNNN/prdNNN_eE_rRR.jpg` or `prdNNN/prdNNN_eE_rRR_mask.png` (relative path with `/`).
pub fn parse_model_path(relative: &str) -> Result<ModelPlace, LayoutError> {
    let parts: Vec<&str> = relative.split('/').collect();
    let [folder, file] = parts[..] else {
        return Err(LayoutError::ModelPlace {
            found: relative.to_owned(),
        });
    };
    let folder_product: ProductId = folder.parse().map_err(|_| LayoutError::ModelFolder {
        folder: folder.to_owned(),
    })?;
    let bad_name = || LayoutError::ModelFileName {
        file: file.to_owned(),
    };
    let (stem, role) = if let Some(stem) = file.strip_suffix("_mask.png") {
        (stem, AssetRole::ModelMask)
    } else if let Some(stem) = file.strip_suffix(".jpg") {
        (stem, AssetRole::ModelView)
    } else {
        return Err(bad_name());
    };
    let fields: Vec<&str> = stem.split('_').collect();
    let [product, elevation, rotation] = fields[..] else {
        return Err(bad_name());
    };
    let product_id: ProductId = product.parse().map_err(|_| LayoutError::ModelFileProduct {
        file: file.to_owned(),
    })?;
    if product_id != folder_product {
        return Err(LayoutError::ProductOutsideItsFolder {
            file: file.to_owned(),
            named: product_id,
            folder: folder_product,
        });
    }
    let elevation = elevation
        .strip_prefix('e')
        .filter(|d| d.len() == 1)
        .and_then(|d| d.parse().ok())
        .and_then(Elevation::from_index)
        .ok_or_else(|| LayoutError::Elevation {
            found: elevation.to_owned(),
            file: file.to_owned(),
        })?;
    let rotation = rotation
        .strip_prefix('r')
        .filter(|d| d.len() == 2 && d.bytes().all(|b| b.is_ascii_digit()))
        .and_then(|d| d.parse().ok())
        .and_then(Rotation::from_index)
        .ok_or_else(|| LayoutError::Rotation {
            found: rotation.to_owned(),
            file: file.to_owned(),
        })?;
    Ok(ModelPlace {
        role,
        product_id,
        elevation,
        rotation,
    })
}

/// Whether a volunteer pseudonym is acceptable: short, and only letters, digits, `-` and `_`, so
/// that it is safe in every export path and carries no real name by accident of formatting.
pub fn valid_pseudonym(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// Parses `<volunteer>/<sighted|blindfolded>/prdNNN/<file>` (relative path with `/`).
pub fn parse_query_path(relative: &str) -> Result<QueryPlace, LayoutError> {
    let parts: Vec<&str> = relative.split('/').collect();
    let [volunteer, condition, product, file] = parts[..] else {
        return Err(LayoutError::QueryPlace {
            found: relative.to_owned(),
        });
    };
    if !valid_pseudonym(volunteer) {
        return Err(LayoutError::Pseudonym {
            volunteer: volunteer.to_owned(),
        });
    }
    let condition = Condition::parse(condition).ok_or_else(|| LayoutError::Condition {
        found: condition.to_owned(),
    })?;
    let product_id: ProductId = product.parse().map_err(|_| LayoutError::QueryProduct {
        found: product.to_owned(),
    })?;
    let extension = file
        .rsplit_once('.')
        .map(|(_, e)| e.to_ascii_lowercase())
        .unwrap_or_default();
    let role = match extension.as_str() {
        "jpg" | "jpeg" | "png" | "heic" | "heif" | "avif" => AssetRole::QueryStill,
        "mp4" | "mov" | "3gp" => AssetRole::QueryVideo,
        _ => {
            return Err(LayoutError::QueryFileKind {
                file: file.to_owned(),
            });
        }
    };
    Ok(QueryPlace {
        volunteer: volunteer.to_string(),
        condition,
        product_id,
        role,
    })
}

/// Checks that the content agrees with what the name promises. `media_type` was sniffed from
/// the bytes.
pub fn check_content(
    relative: &str,
    role: AssetRole,
    media_type: Option<&str>,
) -> Result<(), LayoutError> {
    let extension = relative
        .rsplit_once('.')
        .map(|(_, e)| e.to_ascii_lowercase())
        .unwrap_or_default();
    let found = media_type.unwrap_or("unrecognised content");
    let expected: &[&str] = match (role, extension.as_str()) {
        (AssetRole::ModelView, _) => &["image/jpeg"],
        (AssetRole::ModelMask, _) => &["image/png"],
        (AssetRole::QueryStill, "png") => &["image/png"],
        // One container and one decoder (libheif) for the three: a phone's `.HEIC` may hold
        // a generic HEIF brand.
        (AssetRole::QueryStill, "heic" | "heif" | "avif") => &HEIF_STILL_TYPES,
        (AssetRole::QueryStill, _) => &["image/jpeg"],
        (AssetRole::QueryVideo, _) => &["video/mp4", "video/quicktime", "video/3gpp"],
    };
    if media_type.is_some_and(|t| expected.contains(&t)) {
        Ok(())
    } else {
        Err(LayoutError::Content {
            found: found.to_owned(),
            expected: expected.join(" or "),
        })
    }
}

/// A problem with one line of a catalogue.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LineError {
    pub line: u64,
    pub reason: String,
}

/// Reads `products.csv` (`product_id,name,first_release`). A header that is not exactly that is
/// an error for the whole file; a bad row is an error for that row only, and the good rows are
/// returned beside the bad ones.
pub fn read_products_csv(path: &Path) -> Result<(Vec<Product>, Vec<LineError>), LayoutError> {
    let bytes = fs::read(path).map_err(|source| LayoutError::Read { source })?;
    parse_products_csv(&bytes)
}

/// Parses the bytes of `products.csv`, as [`read_products_csv`] does.
pub fn parse_products_csv(bytes: &[u8]) -> Result<(Vec<Product>, Vec<LineError>), LayoutError> {
    // Spreadsheets often save CSV with a byte-order mark; it is not part of the header.
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(bytes);
    let header = reader
        .headers()
        .map_err(|source| LayoutError::CatalogueUnreadableHeader { source })?
        .clone();
    let expected = ["product_id", "name", "first_release"];
    if header.iter().collect::<Vec<_>>() != expected {
        return Err(LayoutError::CatalogueHeader {
            found: header.iter().collect::<Vec<_>>().join(","),
        });
    }
    let mut products = Vec::new();
    let mut errors = Vec::new();
    let mut seen: HashMap<ProductId, u64> = HashMap::new();
    let mut lines = Lines::new(bytes);
    for record in reader.records() {
        let record = match record {
            Ok(record) => record,
            Err(error) => {
                let line = lines.of(error.position());
                errors.push(LineError {
                    line,
                    reason: format!("not valid CSV: {error}"),
                });
                continue;
            }
        };
        let line = lines.of(record.position());
        if record.len() == 1 && record[0].trim().is_empty() {
            continue;
        }
        if record.len() != 3 {
            errors.push(LineError {
                line,
                reason: format!(
                    "expected 3 fields (product_id,name,first_release), found {}",
                    record.len()
                ),
            });
            continue;
        }
        let Ok(product_id) = record[0].parse::<ProductId>() else {
            errors.push(LineError {
                line,
                reason: format!("product_id: expected prdNNN, found {:?}", &record[0]),
            });
            continue;
        };
        let name = record[1].trim();
        if name.is_empty() {
            errors.push(LineError {
                line,
                reason: format!("name of {product_id} is empty"),
            });
            continue;
        }
        let Some(first_release) = FirstRelease::parse(&record[2]) else {
            errors.push(LineError {
                line,
                reason: format!(
                    "first_release of {product_id}: expected SHORT-30 or SHORT-100, found {:?}",
                    &record[2]
                ),
            });
            continue;
        };
        if let Some(first) = seen.insert(product_id, line) {
            errors.push(LineError {
                line,
                reason: format!("{product_id} is listed twice (first on line {first})"),
            });
            continue;
        }
        products.push(Product {
            product_id,
            name: name.to_string(),
            first_release,
        });
    }
    Ok((products, errors))
}

/// A TOML error on one line: `line N: what is wrong` (toml's own message spans several lines
/// with a drawing of the source).
pub(crate) fn toml_error(text: &str, error: &toml::de::Error) -> String {
    let message = error.message().trim();
    match error.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("line {line}: {message}")
        }
        None => message.to_string(),
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VolunteerFile {
    consent: Option<String>,
    phone_make: Option<String>,
    phone_model: Option<String>,
}

/// Reads `<volunteer>/volunteer.toml`: optional `consent`, `phone_make`, `phone_model`.
pub fn read_volunteer_file(volunteer: &str, path: &Path) -> Result<Volunteer, LayoutError> {
    let text = fs::read_to_string(path).map_err(|source| LayoutError::Read { source })?;
    parse_volunteer_file(volunteer, &text)
}

/// Parses the text of `volunteer.toml`, as [`read_volunteer_file`] does.
pub fn parse_volunteer_file(volunteer: &str, text: &str) -> Result<Volunteer, LayoutError> {
    let parsed: VolunteerFile = toml::from_str(text).map_err(|e| LayoutError::Toml {
        message: toml_error(text, &e),
    })?;
    let clean = |value: Option<String>| {
        value
            .map(|v| v.trim().to_string())
            .filter(|v| !v.is_empty())
    };
    Ok(Volunteer {
        volunteer: volunteer.to_string(),
        consent: clean(parsed.consent),
        phone_make: clean(parsed.phone_make),
        phone_model: clean(parsed.phone_model),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_csv_errors_name_their_line_in_a_crlf_file_with_blank_lines() {
        let text =
            b"product_id,name,first_release\r\nprd001,Tea,SHORT-30\r\n\r\nprd002,,SHORT-30\r\n";
        let (products, errors) = parse_products_csv(text).unwrap();
        assert_eq!(products.len(), 1);
        assert_eq!(errors.len(), 1);
        assert_eq!(
            (errors[0].line, errors[0].reason.as_str()),
            (4, "name of prd002 is empty")
        );
    }

    #[test]
    fn model_paths() {
        let view = parse_model_path("prd007/prd007_e2_r11.jpg").unwrap();
        assert_eq!(view.role, AssetRole::ModelView);
        assert_eq!(view.product_id.to_string(), "prd007");
        assert_eq!(view.elevation.height_cm(), 47);
        assert_eq!(view.rotation.degrees(), 330);
        let mask = parse_model_path("prd007/prd007_e3_r00_mask.png").unwrap();
        assert_eq!(mask.role, AssetRole::ModelMask);
        for (bad, needle) in [
            ("prd007/prd007_e4_r00.jpg", "elevation"),
            ("prd007/prd007_e1_r12.jpg", "rotation"),
            ("prd007/prd007_e1_r1.jpg", "rotation"),
            ("prd007/prd008_e1_r01.jpg", "folder of prd007"),
            ("prd007/prd007_e1_r01.JPG", "layout"),
            ("prd007/sub/prd007_e1_r01.jpg", "wrong place"),
            ("stuff/prd007_e1_r01.jpg", "not a product id"),
        ] {
            let error = parse_model_path(bad).unwrap_err().to_string();
            assert!(error.contains(needle), "{bad}: {error}");
        }
    }

    #[test]
    fn query_paths() {
        let still = parse_query_path("v01/blindfolded/prd003/IMG_0001.JPG").unwrap();
        assert_eq!(still.role, AssetRole::QueryStill);
        assert_eq!(still.condition, Condition::Blindfolded);
        let heic = parse_query_path("v01/sighted/prd003/IMG_0002.HEIC").unwrap();
        assert_eq!(heic.role, AssetRole::QueryStill);
        let video = parse_query_path("v01/sighted/prd003/clip.mov").unwrap();
        assert_eq!(video.role, AssetRole::QueryVideo);
        for (bad, needle) in [
            ("v01/asleep/prd003/a.jpg", "neither \"sighted\""),
            ("v01/sighted/prd3/a.jpg", "product folder"),
            ("v01/sighted/prd003/a.gif", "neither a still"),
            ("v 01/sighted/prd003/a.jpg", "pseudonym"),
            ("v01/sighted/a.jpg", "wrong place"),
        ] {
            let error = parse_query_path(bad).unwrap_err().to_string();
            assert!(error.contains(needle), "{bad}: {error}");
        }
    }

    #[test]
    fn content_must_match_the_name() {
        assert!(check_content("a/b.jpg", AssetRole::ModelView, Some("image/jpeg")).is_ok());
        let error =
            check_content("a/b.jpg", AssetRole::QueryStill, Some("image/heic")).unwrap_err();
        assert_eq!(
            error.to_string(),
            "content is image/heic but the name promises image/jpeg"
        );
        assert!(check_content("a/b.png", AssetRole::QueryStill, Some("image/png")).is_ok());
        assert!(
            check_content("a/IMG_0001.HEIC", AssetRole::QueryStill, Some("image/heic")).is_ok()
        );
        assert!(check_content("a/b.avif", AssetRole::QueryStill, Some("image/avif")).is_ok());
        assert!(check_content("a/b.heic", AssetRole::QueryStill, Some("image/jpeg")).is_err());
        assert!(check_content("a/b.mov", AssetRole::QueryVideo, Some("video/quicktime")).is_ok());
    }

    #[test]
    fn catalogue_rows_are_checked_one_by_one() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("products.csv");
        fs::write(
            &path,
            "\u{feff}product_id,name,first_release\nprd001,\"Beans, baked\",SHORT-30\nprd002,Rice,SHORT-31\nprd001,Again,SHORT-30\nprd3,Bad,SHORT-30\nprd004,Tea,SHORT-100\n",
        )
        .unwrap();
        let (products, errors) = read_products_csv(&path).unwrap();
        assert_eq!(products.len(), 2);
        assert_eq!(products[0].name, "Beans, baked");
        let lines: Vec<u64> = errors.iter().map(|e| e.line).collect();
        assert_eq!(lines, [3, 4, 5]);
        assert!(errors[0].reason.contains("SHORT-31"));
        assert!(errors[1].reason.contains("listed twice (first on line 2)"));

        fs::write(&path, "id,name\nprd001,x\n").unwrap();
        assert!(
            read_products_csv(&path)
                .unwrap_err()
                .to_string()
                .starts_with("line 1: expected the header")
        );
    }
}
