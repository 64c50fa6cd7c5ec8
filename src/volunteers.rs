//! `curator invite`, `curator consent` and `curator volunteer`: each parses, calls its use
//! case in `curator_ops::invitations` or `curator_ops::consent`, and prints.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_ops::consent::{self, AddForm, now_unix_ns};
use curator_ops::invitations::{self, NewInvitation};
use curator_schema::Access;

use crate::flags::volunteers::{ConsentCommand, InviteCommand, VolunteerCommand};
use crate::output::open;

/// Who acts: `--by`, else `$USER`, else `maintainer`.
fn acting(by: Option<String>) -> String {
    by.or_else(|| std::env::var("USER").ok().filter(|u| !u.is_empty()))
        .unwrap_or_else(|| "maintainer".into())
}

/// `2026-03-10 14:05 UTC`.
fn time(unix_ns: i64) -> String {
    jiff::Timestamp::from_nanosecond(i128::from(unix_ns))
        .map(|t| t.strftime("%Y-%m-%d %H:%M UTC").to_string())
        .unwrap_or_else(|_| format!("{unix_ns} ns after 1970"))
}

pub async fn invite(store_path: &Path, command: InviteCommand) -> Result<ExitCode> {
    match command {
        InviteCommand::Create {
            dataset,
            uses,
            expires,
            base_url,
            by,
            json,
        } => {
            let expires_in = invitations::parse_expiry(&expires)?;
            let by = acting(by);
            // Beside a running service too: it reads invitations afresh on every join.
            let store = open(store_path, Access::Accounts).await?;
            let created = invitations::create(
                &store,
                &NewInvitation {
                    dataset,
                    uses,
                    expires_in,
                    created_by: &by,
                    now_unix_ns: now_unix_ns(),
                },
            )
            .await;
            store.close().await;
            let created = created?;
            let link = match base_url {
                Some(base) => format!("{}{}", base.trim_end_matches('/'), created.path),
                None => created.path.clone(),
            };
            let i = &created.invitation;
            if json {
                let mut value = serde_json::to_value(i)?;
                value["link"] = serde_json::json!(link);
                println!("{}", serde_json::to_string(&value)?);
            } else {
                println!(
                    "created invitation {} to {} for {} volunteer(s), open until {}; its link \
                     is shown once, below, and only its code's hash is kept:",
                    i.invitation_id,
                    i.dataset.as_str(),
                    i.max_uses,
                    time(i.expires_unix_ns)
                );
                println!("{link}");
            }
        }
        InviteCommand::List { json } => {
            let store = open(store_path, Access::Read).await?;
            let listed = invitations::list(&store).await;
            store.close().await;
            let now = now_unix_ns();
            for i in listed? {
                if json {
                    let mut value = serde_json::to_value(&i)?;
                    value["state"] = serde_json::json!(i.state(now).as_str());
                    println!("{}", serde_json::to_string(&value)?);
                } else {
                    println!(
                        "{:>4}  {:<5}  {}/{} used  {:<8}  until {}  by {}",
                        i.invitation_id,
                        i.dataset.as_str(),
                        i.uses,
                        i.max_uses,
                        i.state(now).as_str(),
                        time(i.expires_unix_ns),
                        i.created_by
                    );
                }
            }
        }
        InviteCommand::Revoke { id } => {
            let store = open(store_path, Access::Accounts).await?;
            let revoked = invitations::revoke(&store, id, now_unix_ns()).await;
            store.close().await;
            let i = revoked?;
            println!(
                "revoked invitation {} to {} ({} of {} uses taken)",
                i.invitation_id,
                i.dataset.as_str(),
                i.uses,
                i.max_uses
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub async fn consent(store_path: &Path, command: ConsentCommand) -> Result<ExitCode> {
    match command {
        ConsentCommand::Add {
            dataset,
            version,
            by,
            form,
        } => {
            let body = std::fs::read_to_string(&form)
                .with_context(|| format!("reading the consent form {}", form.display()))?;
            let by = acting(by);
            // The join page reads the current form afresh on every visit.
            let store = open(store_path, Access::Accounts).await?;
            let added = consent::add_form(
                &store,
                &AddForm {
                    dataset,
                    version: &version,
                    body: &body,
                    added_by: &by,
                },
            )
            .await;
            store.close().await;
            let added =
                added.with_context(|| format!("adding the consent form {}", form.display()))?;
            println!(
                "added consent form {} for {} (SHA-256 {}); the join page shows it from now on",
                added.version,
                added.dataset.as_str(),
                added.sha256
            );
        }
        ConsentCommand::List { dataset, json } => {
            let store = open(store_path, Access::Read).await?;
            let forms = consent::forms(&store, dataset).await;
            store.close().await;
            for f in forms? {
                if json {
                    println!("{}", serde_json::to_string(&f)?);
                } else {
                    println!(
                        "{:<5}  {:<24}  {}  added {} by {}",
                        f.dataset.as_str(),
                        f.version,
                        f.sha256,
                        time(f.added_unix_ns),
                        f.added_by
                    );
                }
            }
        }
        ConsentCommand::Show { volunteer, json } => {
            let store = open(store_path, Access::Read).await?;
            let shown = consent::of_volunteer(&store, &volunteer).await;
            store.close().await;
            let shown = shown?;
            if json {
                println!("{}", serde_json::to_string(&shown)?);
            } else {
                if shown.records.is_empty() {
                    println!("{volunteer}: no consent recorded");
                }
                for r in &shown.records {
                    let channel = match (r.invitation_id, &r.declared_in) {
                        (Some(id), _) => format!("invitation {id}"),
                        (None, Some(file)) => format!("declared in {file}"),
                        (None, None) => r.channel.as_str().to_owned(),
                    };
                    println!(
                        "{volunteer}: consent {} ({}) on {}, {channel}",
                        r.form_version,
                        r.form_sha256
                            .map_or("form not in the store".to_owned(), |s| s.to_hex()),
                        time(r.recorded_unix_ns)
                    );
                }
                if let Some(w) = &shown.withdrawal {
                    println!(
                        "{volunteer}: consent withdrawn on {}, recorded by {}{}",
                        time(w.withdrawn_unix_ns),
                        w.recorded_by,
                        w.reason
                            .as_deref()
                            .map(|r| format!(": {r}"))
                            .unwrap_or_default()
                    );
                }
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub async fn volunteer(store_path: &Path, command: VolunteerCommand) -> Result<ExitCode> {
    match command {
        VolunteerCommand::Withdraw {
            volunteer,
            reason,
            by,
        } => {
            let by = acting(by);
            let store = open(store_path, Access::Write).await?;
            let withdrawn = consent::withdraw(&store, &volunteer, &by, reason.as_deref()).await;
            store.close().await;
            let outcome = withdrawn?;
            println!(
                "recorded that {volunteer} withdrew their consent: no new release holds their \
                 records, and exports of earlier releases leave them out"
            );
            if !outcome.rejected.is_empty() {
                println!(
                    "rejected their pending contribution(s) {}",
                    outcome
                        .rejected
                        .iter()
                        .map(i64::to_string)
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
