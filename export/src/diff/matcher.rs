//! Matching records by id across two manifests, tallying what was added, removed and changed,
//! and the count tables of both releases.

use super::*;

/// Builds a [`RecordChanges`] while records are compared in id order.
pub(super) struct Tally {
    changes: RecordChanges,
    cap: usize,
}

impl Tally {
    pub(super) fn new(cap: usize) -> Self {
        Self {
            changes: RecordChanges::default(),
            cap,
        }
    }

    pub(super) fn added(&mut self, id: impl FnOnce() -> String) {
        self.changes.added += 1;
        push_capped(
            &mut self.changes.added_ids,
            id,
            self.cap,
            &mut self.changes.truncated,
        );
    }

    pub(super) fn removed(&mut self, id: impl FnOnce() -> String) {
        self.changes.removed += 1;
        push_capped(
            &mut self.changes.removed_ids,
            id,
            self.cap,
            &mut self.changes.truncated,
        );
    }

    /// Records a record present in both releases; `fields` are those that differ.
    pub(super) fn compared(&mut self, fields: &[&str], id: impl FnOnce() -> String) {
        if fields.is_empty() {
            self.changes.unchanged += 1;
            return;
        }
        self.changes.changed += 1;
        for field in fields {
            *self
                .changes
                .changed_fields
                .entry((*field).to_owned())
                .or_default() += 1;
        }
        push_capped(
            &mut self.changes.changed_ids,
            id,
            self.cap,
            &mut self.changes.truncated,
        );
    }

    pub(super) fn finish(self) -> RecordChanges {
        self.changes
    }
}

/// Ids are built only when kept, so 90,000 unchanged frames cost no strings.
pub(super) fn push_capped(
    list: &mut Vec<String>,
    id: impl FnOnce() -> String,
    cap: usize,
    truncated: &mut bool,
) {
    if list.len() < cap {
        list.push(id());
    } else {
        *truncated = true;
    }
}

/// The names of the listed fields that differ between records `a` and `b`, in the order
/// listed. `field` compares with `!=`; `field ~ tolerance` compares a number, or an optional
/// number, within the tolerance.
macro_rules! differing {
    ($a:ident, $b:ident; $($field:ident $(~ $tolerance:expr)?),+ $(,)?) => {{
        let mut fields: Vec<&'static str> = Vec::new();
        $(
            if differing!(@differs $a.$field, $b.$field $(, $tolerance)?) {
                fields.push(stringify!($field));
            }
        )+
        fields
    }};
    (@differs $x:expr, $y:expr) => {
        $x != $y
    };
    (@differs $x:expr, $y:expr, $tolerance:expr) => {
        $crate::diff::matcher::Near::differs_from(&$x, &$y, $tolerance)
    };
}
pub(super) use differing;

/// Numbers compared within a tolerance by [`differing!`].
pub(super) trait Near {
    fn differs_from(&self, other: &Self, tolerance: f64) -> bool;
}

impl Near for f64 {
    fn differs_from(&self, other: &Self, tolerance: f64) -> bool {
        differs(*self, *other, tolerance)
    }
}

impl Near for Option<f64> {
    fn differs_from(&self, other: &Self, tolerance: f64) -> bool {
        option_differs(*self, *other, tolerance)
    }
}

pub(super) fn differs(a: f64, b: f64, tolerance: f64) -> bool {
    (a - b).abs() > tolerance
}

pub(super) fn option_differs(a: Option<f64>, b: Option<f64>, tolerance: f64) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => differs(a, b, tolerance),
        (None, None) => false,
        _ => true,
    }
}

pub(super) fn micrometres(metres: f64) -> f64 {
    (metres * 1e6).round() / 1e6
}

/// Records by id, the first of each id kept; a repeated id is noted, since a manifest should
/// never hold one.
/// [`by_id`] of the records `of` picks from each of the two releases.
pub(super) fn by_id_in_both<'m, T>(
    (a, b): (&'m Manifest, &'m Manifest),
    of: fn(&'m Manifest) -> &'m [T],
    id: fn(&T) -> &str,
    kind: &str,
    notes: &mut Vec<String>,
) -> (BTreeMap<&'m str, &'m T>, BTreeMap<&'m str, &'m T>) {
    let in_a = by_id(of(a), id, &a.name, kind, notes);
    let in_b = by_id(of(b), id, &b.name, kind, notes);
    (in_a, in_b)
}

pub(super) fn by_id<'m, T>(
    items: &'m [T],
    id: fn(&T) -> &str,
    release: &str,
    kind: &str,
    notes: &mut Vec<String>,
) -> BTreeMap<&'m str, &'m T> {
    let mut map = BTreeMap::new();
    let mut repeated = BTreeSet::new();
    for item in items {
        match map.entry(id(item)) {
            Entry::Vacant(entry) => {
                entry.insert(item);
            }
            Entry::Occupied(_) => {
                repeated.insert(id(item));
            }
        }
    }
    if let Some(first) = repeated.first() {
        notes.push(format!(
            "{release} holds {} {kind} ids more than once (first: {first}); the first record of \
             each is compared",
            repeated.len()
        ));
    }
    map
}

/// Every key of either map with the record on each side, in key order.
pub(super) fn pair_up<'m, K: Ord + Copy, T>(
    a: &BTreeMap<K, &'m T>,
    b: &BTreeMap<K, &'m T>,
) -> Vec<(K, Option<&'m T>, Option<&'m T>)> {
    let keys: BTreeSet<K> = a.keys().chain(b.keys()).copied().collect();
    keys.into_iter()
        .map(|key| (key, a.get(&key).copied(), b.get(&key).copied()))
        .collect()
}

/// Sorts count rows by their hidden order key and turns them into rows of both releases.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub(super) struct CountKey {
    section: u8,
    rank: u8,
    subject: String,
    measure: u8,
    label: String,
}

impl CountKey {
    pub(super) fn new(section: u8, rank: u8, subject: &str, measure: u8, label: String) -> Self {
        Self {
            section,
            rank,
            subject: subject.to_owned(),
            measure,
            label,
        }
    }
}

pub(super) type Counts = BTreeMap<CountKey, u64>;

pub(super) fn count_rows(a: &Counts, b: &Counts) -> Vec<CountRow> {
    let keys: BTreeSet<&CountKey> = a.keys().chain(b.keys()).collect();
    keys.into_iter()
        .map(|key| {
            let a = a.get(key).copied().unwrap_or(0);
            let b = b.get(key).copied().unwrap_or(0);
            CountRow {
                key: key.label.clone(),
                a,
                b,
                delta: i64::try_from(b).unwrap_or(i64::MAX) - i64::try_from(a).unwrap_or(i64::MAX),
            }
        })
        .collect()
}

pub(super) fn plural(n: u64, singular: &str, plural: &str) -> String {
    if n == 1 {
        format!("{n} {singular}")
    } else {
        format!("{n} {plural}")
    }
}
