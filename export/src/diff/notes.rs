//! Notes about the releases themselves: their lineage and their validation settings.

use super::*;
pub(super) fn lineage_notes(a: &Manifest, b: &Manifest) -> Vec<String> {
    let mut notes = Vec::new();
    if a.name == b.name {
        if a == b {
            notes.push(format!("both sides are the same release, {}", a.name));
        } else {
            notes.push(format!(
                "both sides are named {} but their manifests differ",
                a.name
            ));
        }
        return notes;
    }
    match &b.parent {
        Some(parent) if parent.name == a.name => {
            notes.push(format!("{} names {} as its parent", b.name, a.name));
        }
        Some(parent) => notes.push(format!(
            "{} names {} as its parent, not {}: whether it descends from {} cannot be told from \
             the manifests alone",
            b.name, parent.name, a.name, a.name
        )),
        None => notes.push(format!(
            "{} has no parent release: whether it descends from {} cannot be told from the \
             manifests alone",
            b.name, a.name
        )),
    }
    if a.parent
        .as_ref()
        .is_some_and(|parent| parent.name == b.name)
    {
        notes.push(format!(
            "{} names {} as its parent: the newer release is on the left",
            a.name, b.name
        ));
    } else if let (Some(va), Some(vb)) = (parse_version(&a.version), parse_version(&b.version))
        && vb < va
    {
        notes.push(format!(
            "{} ({}) has a lower version than {} ({}): the newer release is on the left",
            b.name, b.version, a.name, a.version
        ));
    }
    notes
}

/// Differences of the validation settings, the dhash threshold named on its own since it
/// decides which pictures count as duplicates.
pub(super) fn settings_notes(a: &Manifest, b: &Manifest) -> Vec<String> {
    let mut notes = Vec::new();
    let mut flat_a = BTreeMap::new();
    let mut flat_b = BTreeMap::new();
    flatten("", &a.validation.settings, &mut flat_a);
    flatten("", &b.validation.settings, &mut flat_b);
    let is_dhash = |key: &str| key == "dhash_threshold" || key.ends_with(".dhash_threshold");

    let dhash_of = |manifest: &Manifest, flat: &BTreeMap<String, String>| {
        manifest
            .short
            .as_ref()
            .map(|short| short.dhash_threshold.to_string())
            .or_else(|| {
                flat.iter()
                    .find(|(key, _)| is_dhash(key))
                    .map(|(_, value)| value.clone())
            })
    };
    let (dhash_a, dhash_b) = (dhash_of(a, &flat_a), dhash_of(b, &flat_b));
    if dhash_a != dhash_b {
        let show = |value: &Option<String>| value.clone().unwrap_or_else(|| "none".to_owned());
        notes.push(format!(
            "the dhash threshold differs: {} in {}, {} in {}; duplicate findings were made with \
             different settings",
            show(&dhash_a),
            a.name,
            show(&dhash_b),
            b.name
        ));
    }

    let keys: BTreeSet<&String> = flat_a.keys().chain(flat_b.keys()).collect();
    let changed: Vec<String> = keys
        .into_iter()
        .filter(|key| !is_dhash(key) && flat_a.get(*key) != flat_b.get(*key))
        .map(|key| {
            let show = |flat: &BTreeMap<String, String>| {
                flat.get(key).cloned().unwrap_or_else(|| "unset".to_owned())
            };
            format!("{key} {} → {}", show(&flat_a), show(&flat_b))
        })
        .collect();
    if !changed.is_empty() {
        notes.push(format!(
            "validation settings differ: {}",
            changed.join(", ")
        ));
    }
    notes
}

pub(super) fn flatten(prefix: &str, value: &serde_json::Value, out: &mut BTreeMap<String, String>) {
    match value {
        serde_json::Value::Object(map) if !map.is_empty() => {
            for (key, value) in map {
                let path = if prefix.is_empty() {
                    key.clone()
                } else {
                    format!("{prefix}.{key}")
                };
                flatten(&path, value, out);
            }
        }
        serde_json::Value::Null if prefix.is_empty() => {}
        other => {
            let key = if prefix.is_empty() {
                "settings"
            } else {
                prefix
            };
            out.insert(key.to_owned(), other.to_string());
        }
    }
}
