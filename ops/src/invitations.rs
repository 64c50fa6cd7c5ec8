//! Invitations and enrolment: a maintainer makes an invitation to a dataset (`curator invite
//! create`, `POST /api/v1/invitations`), its link `/join/<code>` shows the dataset's current
//! consent form and asks for a pseudonym, the phone and (for SHORT) the condition; accepting
//! creates the volunteer, records their consent, uses the invitation once and signs them in.
//! The HTTP and the page are the service's; what is checked and stored is here.

use std::time::Duration;

use curator_schema::{
    Condition, ConsentForm, Dataset, Enrolled, Enrolment, Invitation, InvitationError,
    InvitationState, SessionLifetime, Sha256, Store, StoreError,
};

mod attempts;

pub use attempts::{JoinAttempts, TooManyAttempts};

/// The most uses one invitation may have.
pub const MAX_USES: u32 = 1000;

/// The longest an invitation may stay open.
pub const MAX_EXPIRY: Duration = Duration::from_secs(365 * 24 * 3600);

/// The path of an invitation's link on the service.
pub fn join_path(code: &str) -> String {
    format!("/join/{code}")
}

/// Why an invitation was not made.
#[derive(Debug, thiserror::Error)]
pub enum InviteError {
    #[error(
        "--expires {0:?}: expected a whole number and a unit, m (minutes), h (hours) or d \
         (days), like 7d, at most 365d"
    )]
    BadExpiry(String),
    #[error("--uses {0}: expected 1 to {MAX_USES}")]
    BadUses(u64),
    #[error(transparent)]
    Invitation(#[from] InvitationError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// `7d`, `12h`, `30m` as a duration: at least a minute, at most [`MAX_EXPIRY`].
pub fn parse_expiry(text: &str) -> Result<Duration, InviteError> {
    let bad = || InviteError::BadExpiry(text.chars().take(40).collect());
    let text = text.trim();
    let split = text.find(|c: char| !c.is_ascii_digit()).ok_or_else(bad)?;
    let (number, unit) = text.split_at(split);
    let number: u64 = number.parse().map_err(|_| bad())?;
    let seconds = match unit {
        "m" => 60,
        "h" => 3600,
        "d" => 24 * 3600,
        _ => return Err(bad()),
    };
    let duration = Duration::from_secs(number.checked_mul(seconds).ok_or_else(bad)?);
    if duration.is_zero() || duration > MAX_EXPIRY {
        return Err(bad());
    }
    Ok(duration)
}

/// An invitation to make.
#[derive(Debug, Clone)]
pub struct NewInvitation<'a> {
    pub dataset: Dataset,
    pub uses: u64,
    pub expires_in: Duration,
    pub created_by: &'a str,
    pub now_unix_ns: i64,
}

/// An invitation made, with its code: the only time the code can be read.
#[derive(Debug, Clone)]
pub struct CreatedInvitation {
    pub code: String,
    /// `/join/<code>`.
    pub path: String,
    pub invitation: Invitation,
}

/// Makes an invitation.
pub async fn create(
    store: &Store,
    request: &NewInvitation<'_>,
) -> Result<CreatedInvitation, InviteError> {
    let uses = u32::try_from(request.uses)
        .ok()
        .filter(|u| (1..=MAX_USES).contains(u))
        .ok_or(InviteError::BadUses(request.uses))?;
    if request.expires_in.is_zero() || request.expires_in > MAX_EXPIRY {
        return Err(InviteError::BadExpiry(format!(
            "{} s",
            request.expires_in.as_secs()
        )));
    }
    let expires_ns = i64::try_from(request.expires_in.as_nanos()).unwrap_or(i64::MAX);
    let (code, invitation) = store
        .create_invitation(
            request.dataset,
            uses,
            request.now_unix_ns.saturating_add(expires_ns),
            request.created_by,
            request.now_unix_ns,
        )
        .await?;
    Ok(CreatedInvitation {
        path: join_path(&code),
        code,
        invitation,
    })
}

/// Every invitation, oldest first.
pub async fn list(store: &Store) -> Result<Vec<Invitation>, StoreError> {
    store.invitations().await
}

/// Revokes an invitation by id.
pub async fn revoke(store: &Store, id: i64, now_unix_ns: i64) -> Result<Invitation, InviteError> {
    Ok(store.revoke_invitation(id, now_unix_ns).await?)
}

/// What the join page shows for an open invitation.
#[derive(Debug, Clone)]
pub struct JoinView {
    pub invitation: Invitation,
    /// The dataset's current consent form.
    pub form: ConsentForm,
    /// A pseudonym nobody has, proposed to the volunteer.
    pub proposed_pseudonym: String,
}

impl JoinView {
    /// Whether the volunteer is asked whether they take part sighted or blindfolded.
    pub fn asks_condition(&self) -> bool {
        self.invitation.dataset == Dataset::Short
    }
}

/// The join page for `code` at `now_unix_ns`, or why there is none: an unknown code, an
/// invitation no longer open, or a dataset without a consent form.
pub async fn view(
    store: &Store,
    code: &str,
    now_unix_ns: i64,
) -> Result<JoinView, InvitationError> {
    let invitation = store
        .invitation_by_code(code)
        .await?
        .ok_or(InvitationError::Unknown)?;
    let state = invitation.state(now_unix_ns);
    if state != InvitationState::Open {
        return Err(InvitationError::NotOpen(state));
    }
    let form = store
        .current_consent_form(invitation.dataset)
        .await?
        .ok_or(InvitationError::NoConsentForm(invitation.dataset))?;
    Ok(JoinView {
        invitation,
        form,
        proposed_pseudonym: propose_pseudonym(store).await?,
    })
}

const ADJECTIVES: [&str; 16] = [
    "amber", "brisk", "calm", "deft", "eager", "fair", "gentle", "hardy", "keen", "lively",
    "mellow", "nimble", "quiet", "rapid", "steady", "vivid",
];
const ANIMALS: [&str; 16] = [
    "otter", "heron", "wren", "badger", "finch", "hare", "lynx", "marten", "newt", "owl", "plover",
    "robin", "stoat", "swift", "vole", "weasel",
];

/// A pseudonym nobody goes by: an adjective, an animal and two digits (`amber-otter-42`),
/// never anything of the person.
pub async fn propose_pseudonym(store: &Store) -> Result<String, StoreError> {
    let mut bytes = [0u8; 24];
    // Without the system's randomness, fall back to a clock-seeded sequence: a proposal
    // needs to be unlikely to be taken, not secret.
    if getrandom::fill(&mut bytes).is_err() {
        let mut rng = curator_schema::random::SplitMix64::new(crate::consent::now_unix_ns() as u64);
        for b in &mut bytes {
            *b = rng.next_u64() as u8;
        }
    }
    for chunk in bytes.chunks(3) {
        let name = format!(
            "{}-{}-{:02}",
            ADJECTIVES[usize::from(chunk[0]) % ADJECTIVES.len()],
            ANIMALS[usize::from(chunk[1]) % ANIMALS.len()],
            chunk[2] % 100
        );
        if !store.pseudonym_taken(&name).await? {
            return Ok(name);
        }
    }
    Ok(format!(
        "volunteer-{:02x}{:02x}{:02x}",
        bytes[0], bytes[1], bytes[2]
    ))
}

/// The join form as the page posts it.
#[derive(Debug, Clone, Default)]
pub struct JoinForm {
    pub pseudonym: String,
    pub email: String,
    pub phone_make: String,
    pub phone_model: String,
    /// `sighted` or `blindfolded` (SHORT only).
    pub condition: String,
    /// The SHA-256 of the consent form the page showed.
    pub form_sha256: String,
    /// The consent box was ticked.
    pub consent: bool,
}

/// A field of the join form that is not right, and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    /// The form field's name.
    pub field: &'static str,
    pub message: String,
}

/// Why a volunteer was not enrolled.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// Fields to correct; nothing was stored.
    #[error("the join form has {} field(s) to correct", .0.len())]
    Fields(Vec<FieldError>),
    #[error(transparent)]
    Invitation(#[from] InvitationError),
}

/// The longest text field of the join form.
const MAX_FIELD: usize = 64;

fn optional(text: &str) -> Option<&str> {
    Some(text.trim()).filter(|t| !t.is_empty())
}

/// Whether `text` looks like an e-mail address: one `@`, something before it, a dot in the
/// domain, no spaces.
fn plausible_email(text: &str) -> bool {
    let Some((local, domain)) = text.split_once('@') else {
        return false;
    };
    text.len() <= 254
        && !local.is_empty()
        && !domain.contains('@')
        && domain.contains('.')
        && !domain.starts_with('.')
        && !domain.ends_with('.')
        && !text.chars().any(|c| c.is_whitespace() || c.is_control())
}

/// The form's fields checked against what the dataset asks: each field that is not right
/// is named, with what was expected.
fn check_form(
    form: &JoinForm,
    dataset: Dataset,
) -> Result<(Option<Condition>, Sha256), Vec<FieldError>> {
    let mut errors = Vec::new();
    let mut error = |field, message: &str| {
        errors.push(FieldError {
            field,
            message: message.to_owned(),
        })
    };
    let pseudonym = form.pseudonym.trim();
    if !(3..=32).contains(&pseudonym.len())
        || !pseudonym
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'))
    {
        error(
            "pseudonym",
            "Choose a pseudonym of 3 to 32 letters, digits, '-', '_' or '.', with no spaces. \
             It is shown with your contributions, so do not use your real name.",
        );
    }
    if let Some(email) = optional(&form.email)
        && !plausible_email(email)
    {
        error(
            "email",
            "This does not look like an e-mail address (name@example.org). Leave it empty if \
             you prefer not to give one.",
        );
    }
    for (field, value) in [
        ("phone_make", &form.phone_make),
        ("phone_model", &form.phone_model),
    ] {
        if value.trim().chars().count() > MAX_FIELD || value.chars().any(char::is_control) {
            error(field, "Use at most 64 characters, on one line.");
        }
    }
    let condition = if dataset == Dataset::Short {
        let condition = Condition::parse(form.condition.trim());
        if condition.is_none() {
            error(
                "condition",
                "Choose whether you take the photos sighted or blindfolded.",
            );
        }
        condition
    } else {
        None
    };
    if !form.consent {
        error(
            "consent",
            "Tick the box to give your consent; without it nothing is recorded.",
        );
    }
    let shown = form.form_sha256.trim().parse::<Sha256>();
    if shown.is_err() {
        error(
            "form_sha256",
            "The page did not say which consent form it showed: reload it and try again.",
        );
    }
    match shown {
        Ok(sha) if errors.is_empty() => Ok((condition, sha)),
        _ => Err(errors),
    }
}

/// Enrols the volunteer through the invitation `code`: checks the form, then stores the
/// volunteer, their consent, the invitation's use, a token and a session in one transaction.
/// Nothing is stored when anything is refused.
pub async fn accept(
    store: &Store,
    code: &str,
    form: &JoinForm,
    now_unix_ns: i64,
    lifetime: SessionLifetime,
) -> Result<Enrolled, JoinError> {
    let invitation = store
        .invitation_by_code(code)
        .await
        .map_err(InvitationError::from)?
        .ok_or(InvitationError::Unknown)?;
    let state = invitation.state(now_unix_ns);
    if state != InvitationState::Open {
        return Err(InvitationError::NotOpen(state).into());
    }
    let (condition, form_sha256) =
        check_form(form, invitation.dataset).map_err(JoinError::Fields)?;
    let enrolment = Enrolment {
        code,
        now_unix_ns,
        pseudonym: form.pseudonym.trim(),
        email: optional(&form.email),
        phone_make: optional(&form.phone_make),
        phone_model: optional(&form.phone_model),
        condition,
        form_sha256,
        lifetime,
    };
    match store.enrol(&enrolment).await {
        Ok(enrolled) => Ok(enrolled),
        Err(InvitationError::PseudonymTaken(name)) => Err(JoinError::Fields(vec![FieldError {
            field: "pseudonym",
            message: format!("Someone already goes by {name:?}: choose another pseudonym."),
        }])),
        Err(error) => Err(error.into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expiries() {
        assert_eq!(parse_expiry("7d").unwrap(), Duration::from_secs(7 * 86400));
        assert_eq!(parse_expiry("12h").unwrap(), Duration::from_secs(12 * 3600));
        assert_eq!(parse_expiry("30m").unwrap(), Duration::from_secs(1800));
        for bad in [
            "",
            "7",
            "d",
            "0d",
            "7w",
            "366d",
            "-1d",
            "1.5d",
            "99999999999999999999d",
        ] {
            let error = parse_expiry(bad).unwrap_err();
            assert!(error.to_string().contains("--expires"), "{bad}: {error}");
        }
    }

    #[test]
    fn the_form_names_each_field_to_correct() {
        let sha = Sha256::of_bytes(b"form").to_hex();
        let good = JoinForm {
            pseudonym: "amber-otter-42".into(),
            email: String::new(),
            phone_make: "Apple".into(),
            phone_model: "iPhone 12".into(),
            condition: "blindfolded".into(),
            form_sha256: sha.clone(),
            consent: true,
        };
        let (condition, _) = check_form(&good, Dataset::Short).unwrap();
        assert_eq!(condition, Some(Condition::Blindfolded));
        // RSM asks no condition.
        let rsm = JoinForm {
            condition: String::new(),
            ..good.clone()
        };
        assert_eq!(check_form(&rsm, Dataset::Rsm).unwrap().0, None);
        let bad = JoinForm {
            pseudonym: "Jane Doe".into(),
            email: "jane at example".into(),
            condition: "asleep".into(),
            consent: false,
            ..good
        };
        let errors = check_form(&bad, Dataset::Short).unwrap_err();
        let fields: Vec<&str> = errors.iter().map(|e| e.field).collect();
        assert_eq!(fields, ["pseudonym", "email", "condition", "consent"]);
        assert!(plausible_email("v@example.org") && !plausible_email("v@example"));
    }
}
