//! The people of a store: the tokens that sign maintainers and volunteers in (created, listed,
//! revoked), and who has contributed what. The API, the people page and `curator token` go
//! through here.

use std::collections::BTreeMap;

use curator_schema::{ReviewState, Role, Store, StoreError, TokenError, TokenInfo};

/// Makes a token; the token itself is in this answer only (the store keeps its SHA-256).
pub async fn create_token(
    store: &Store,
    name: &str,
    role: Role,
) -> Result<(String, TokenInfo), TokenError> {
    store.create_token(name, role).await
}

/// Revokes a token and every session opened with it.
pub async fn revoke_token(store: &Store, name: &str) -> Result<TokenInfo, TokenError> {
    store.revoke_token(name).await
}

/// Someone contributions are recorded under, with how many of theirs are in each state.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Contributor {
    pub name: String,
    pub pending: usize,
    pub accepted: usize,
    pub rejected: usize,
    /// When their latest contribution arrived (0: none yet).
    pub latest_unix_ns: i64,
    /// The form version of their latest consent record, if any.
    pub consent: Option<String>,
    /// When they withdrew their consent, if they did.
    pub withdrawn_unix_ns: Option<i64>,
}

/// What the people page shows.
#[derive(Debug, Clone)]
pub struct People {
    /// Every token, live ones first, then by name.
    pub tokens: Vec<TokenInfo>,
    /// Everyone with a contribution or a consent record, by name.
    pub contributors: Vec<Contributor>,
}

/// The tokens, the contributors and their consent of `store`.
pub async fn people(store: &Store) -> Result<People, StoreError> {
    let mut tokens = store.tokens().await?;
    tokens.sort_by(|a, b| {
        (a.revoked_unix_ns.is_some(), &a.name).cmp(&(b.revoked_unix_ns.is_some(), &b.name))
    });
    let mut by_name: BTreeMap<String, Contributor> = BTreeMap::new();
    for c in store.contributions(None).await? {
        let Some(name) = c.volunteer.clone() else {
            continue;
        };
        let entry = by_name.entry(name.clone()).or_insert_with(|| Contributor {
            name,
            ..Contributor::default()
        });
        match c.state {
            ReviewState::Pending => entry.pending += 1,
            ReviewState::Accepted => entry.accepted += 1,
            ReviewState::Rejected => entry.rejected += 1,
        }
        entry.latest_unix_ns = entry.latest_unix_ns.max(c.created_unix_ns);
    }
    fn entry<'a>(
        by_name: &'a mut BTreeMap<String, Contributor>,
        name: &str,
    ) -> &'a mut Contributor {
        by_name
            .entry(name.to_owned())
            .or_insert_with(|| Contributor {
                name: name.to_owned(),
                ..Contributor::default()
            })
    }
    for record in store.consent_records(None).await? {
        entry(&mut by_name, &record.volunteer).consent = Some(record.form_version);
    }
    for withdrawal in store.withdrawals().await? {
        entry(&mut by_name, &withdrawal.volunteer).withdrawn_unix_ns =
            Some(withdrawal.withdrawn_unix_ns);
    }
    Ok(People {
        tokens,
        contributors: by_name.into_values().collect(),
    })
}
