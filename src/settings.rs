//! `curator settings`: the settings a store keeps for every command and the service that open
//! it, so that `validate short`, `release create` and `serve` agree without repeating flags.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use curator_ops::settings::{self, InForce};
use curator_schema::Access;
use curator_validate::short::ShortConfig;
use serde::Serialize;

use crate::flags::validate::SettingsCommand;
use crate::output::open;

/// `curator settings show|set|reset`.
pub async fn run(store_path: &Path, command: SettingsCommand) -> Result<ExitCode> {
    match command {
        SettingsCommand::Show { json } => {
            let store = open(store_path, Access::Read).await?;
            let shown = settings::in_force(&store).await;
            store.close().await;
            let shown = Shown::from(shown?);
            if json {
                println!("{}", serde_json::to_string(&shown)?);
            } else {
                print(&shown);
            }
        }
        SettingsCommand::Set { checks } => {
            if !checks.any() {
                bail!(
                    "say what to keep: --view-size, --mask-levels, --min-stills or \
                     --dhash-threshold (`curator settings show` prints what is in force)"
                );
            }
            let store = open(store_path, Access::Write).await?;
            let result = async {
                let config = crate::validate::store_config(&store, &checks).await?;
                settings::keep(&store, &config)
                    .await
                    .context("keeping the settings in the store")
            }
            .await;
            store.close().await;
            let shown = Shown::from(result?);
            println!("kept in the store at {}:", store_path.display());
            print(&shown);
        }
        SettingsCommand::Reset => {
            let store = open(store_path, Access::Write).await?;
            let cleared = settings::reset(&store).await;
            store.close().await;
            if cleared? {
                println!(
                    "the store at {} keeps no settings now: the defaults apply",
                    store_path.display()
                );
            } else {
                println!(
                    "the store at {} kept no settings: the defaults applied already",
                    store_path.display()
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The settings in force and where they come from, as `show --json` prints them.
#[derive(Debug, Serialize)]
struct Shown {
    /// True when the store keeps its own, false when these are the defaults.
    kept: bool,
    /// When the store's own were last changed (RFC 3339), if it keeps any.
    changed: Option<String>,
    short_checks: ShortConfig,
}

impl From<InForce> for Shown {
    fn from(in_force: InForce) -> Self {
        let changed = in_force.changed_unix_ns.map(|ns| {
            jiff::Timestamp::from_second(ns.div_euclid(1_000_000_000))
                .map_or_else(|_| ns.to_string(), |t| t.to_string())
        });
        Self {
            kept: changed.is_some(),
            changed,
            short_checks: in_force.short_checks,
        }
    }
}

fn print(shown: &Shown) {
    let c = &shown.short_checks;
    match &shown.changed {
        Some(changed) => println!("SHORT checks (the store's own, changed {changed}):"),
        None => println!("SHORT checks (the defaults: the store keeps none):"),
    }
    let sizes = |sizes: &[(u32, u32)]| {
        sizes
            .iter()
            .map(|(w, h)| format!("{w}x{h}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let levels: Vec<String> = c.mask_levels.iter().map(u8::to_string).collect();
    println!("  view sizes        {}", sizes(&c.view_sizes));
    println!("  mask levels       {}", levels.join(", "));
    println!("  min stills        {}", c.min_stills);
    println!("  dhash threshold   {}", c.dhash_threshold);
    println!(
        "  query sizes       {} to {}",
        sizes(&[c.query_min]),
        sizes(&[c.query_max])
    );
}
