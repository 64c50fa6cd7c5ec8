//! Consent as data: adding and listing the versioned consent forms, recording a volunteer's
//! withdrawal (from `/me`, or by a maintainer acting on their request), and naming the records
//! of an earlier release whose volunteers withdrew. Shared by `curator consent`, `curator
//! volunteer withdraw`, `curator release show` and the service.

use std::collections::BTreeSet;

use curator_export::manifest::Manifest;
use curator_schema::{
    ConsentError, ConsentForm, ConsentRecord, Dataset, Store, StoreError, WithdrawOutcome,
    Withdrawal,
};

/// The time now, in nanoseconds since 1970.
pub fn now_unix_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// A consent form to add.
#[derive(Debug, Clone)]
pub struct AddForm<'a> {
    pub dataset: Dataset,
    /// `short-consent-v3`.
    pub version: &'a str,
    /// The form's Markdown.
    pub body: &'a str,
    pub added_by: &'a str,
}

/// Adds a consent form: from then on it is the one the dataset's join page shows.
pub async fn add_form(store: &Store, form: &AddForm<'_>) -> Result<ConsentForm, ConsentError> {
    store
        .add_consent_form(
            form.dataset,
            form.version,
            form.body,
            form.added_by,
            now_unix_ns(),
        )
        .await
}

/// The consent forms, all or one dataset's, oldest first.
pub async fn forms(
    store: &Store,
    dataset: Option<Dataset>,
) -> Result<Vec<ConsentForm>, StoreError> {
    store.consent_forms(dataset).await
}

/// Everything recorded about one volunteer's consent: the consents given and the withdrawal.
#[derive(Debug, Clone, serde::Serialize)]
pub struct VolunteerConsent {
    pub volunteer: String,
    pub records: Vec<ConsentRecord>,
    pub withdrawal: Option<Withdrawal>,
}

/// A volunteer's consent records and withdrawal.
pub async fn of_volunteer(store: &Store, volunteer: &str) -> Result<VolunteerConsent, StoreError> {
    Ok(VolunteerConsent {
        volunteer: volunteer.to_owned(),
        records: store.consent_records(Some(volunteer)).await?,
        withdrawal: store.withdrawal(volunteer).await?,
    })
}

/// Records a withdrawal of consent: no new release holds the volunteer's records, exports of
/// earlier releases leave them out, and their pending contributions are rejected with that
/// reason. Nothing is deleted.
pub async fn withdraw(
    store: &Store,
    volunteer: &str,
    recorded_by: &str,
    reason: Option<&str>,
) -> Result<WithdrawOutcome, ConsentError> {
    let reason = reason.map(str::trim).filter(|r| !r.is_empty());
    store
        .withdraw_consent(volunteer, recorded_by, reason, now_unix_ns())
        .await
}

/// The records of `manifest` whose volunteers have withdrawn their consent since: what
/// `release show` names and exports leave out.
pub async fn withdrawn_records(
    store: &Store,
    manifest: &Manifest,
) -> Result<Vec<String>, StoreError> {
    let volunteers: BTreeSet<String> = store
        .withdrawals()
        .await?
        .into_iter()
        .map(|w| w.volunteer)
        .collect();
    Ok(manifest.records_of(&volunteers))
}
