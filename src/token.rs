//! `curator token`: access tokens for the curation service (create, list, revoke).

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_schema::Access;

use crate::flags::store::TokenCommand;
use crate::output::open;

pub async fn token(store_path: &Path, command: TokenCommand) -> Result<ExitCode> {
    match command {
        TokenCommand::Create { role, name } => {
            let role = curator_schema::Role::parse(&role)
                .with_context(|| format!("--role {role:?}: expected volunteer or maintainer"))?;
            // Beside a running service too: it reads tokens from the database on every request.
            let store = open(store_path, Access::Accounts).await?;
            let created = curator_ops::people::create_token(&store, &name, role).await;
            store.close().await;
            let (token, info) = created?;
            println!(
                "created the {} token {:?} (id {}); it is shown once, below, and only its hash is kept:",
                info.role.as_str(),
                info.name,
                info.token_id
            );
            println!("{token}");
        }
        TokenCommand::List { json } => {
            let store = open(store_path, Access::Read).await?;
            let tokens = store.tokens().await;
            store.close().await;
            for t in tokens? {
                if json {
                    println!("{}", serde_json::to_string(&t)?);
                } else {
                    println!(
                        "{:>4}  {:<11} {:<24} {}",
                        t.token_id,
                        t.role.as_str(),
                        t.name,
                        if t.revoked_unix_ns.is_some() {
                            "revoked"
                        } else {
                            "live"
                        }
                    );
                }
            }
        }
        TokenCommand::Revoke { name } => {
            let store = open(store_path, Access::Accounts).await?;
            let revoked = curator_ops::people::revoke_token(&store, &name).await;
            store.close().await;
            let info = revoked?;
            println!("revoked the {} token {:?}", info.role.as_str(), info.name);
        }
    }
    Ok(ExitCode::SUCCESS)
}
