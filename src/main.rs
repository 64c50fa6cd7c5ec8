//! The `curator` command line: parse arguments, resolve settings, call the libraries, print.
//! The commands and their flags are defined in `flags/`; this file only dispatches.

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use curator_schema::{Access, Store};

use crate::flags::store::{ListCommand, StatsCommand};
use crate::flags::validate::ValidateCommand;
use crate::flags::{Cli, Command};
use crate::output::open;

mod check;
mod demo;
mod evaluate;
mod flags;
mod ingest;
mod inspect;
mod journeys;
mod output;
mod progress;
mod records;
mod release;
mod serve;
mod settings;
mod submit;
mod token;
mod validate;
mod volunteers;

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Command::Serve(args) = &cli.command {
        let served = serve::prepare(args).and_then(|config| {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .build()
                .context("starting the async runtime")?;
            runtime.block_on(serve::run(&cli.global.store, config))
        });
        return served.unwrap_or_else(|error| {
            eprintln!("error: {}", output::error_line(&error));
            ExitCode::FAILURE
        });
    }
    progress::init_logging();
    match run(cli) {
        Ok(code) => code,
        Err(error) => {
            eprintln!("error: {}", output::error_line(&error));
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    let jobs = cli
        .global
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()))
        .max(1);
    if let Command::Inspect {
        json,
        recursive,
        frames,
        files,
    } = &cli.command
    {
        let files = if *recursive {
            inspect::expand_folders(files)
        } else {
            files.clone()
        };
        let options = curator_ingest::InspectOptions { frames: *frames };
        return inspect::inspect(&files, *json, options, jobs);
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(run_async(cli, jobs))
}

async fn run_async(cli: Cli, jobs: usize) -> Result<ExitCode> {
    let store_path = &cli.global.store;
    match cli.command {
        Command::Inspect { .. } => unreachable!("handled without a runtime"),
        Command::Serve(_) => unreachable!("handled with its own runtime"),
        Command::Review(command) => release::review(store_path, command).await,
        Command::Release(command) => release::release(store_path, command, jobs).await,
        Command::Export(args) => release::export(store_path, args, jobs).await,
        Command::Benchmarks => Ok(release::list_benchmarks()),
        Command::Evaluate(args) => tokio::task::block_in_place(|| evaluate::run_evaluate(&args)),
        Command::Baseline(args) => evaluate::run_baseline_command(store_path, &args, jobs).await,
        Command::Verify { dir, json } => release::verify(&dir, json),
        Command::Check {
            blobs,
            repair,
            from,
            json,
        } => check::run(store_path, blobs, repair, from.as_deref(), json, jobs).await,
        Command::Token(command) => token::token(store_path, command).await,
        Command::Settings(command) => settings::run(store_path, command).await,
        Command::Invite(command) => volunteers::invite(store_path, command).await,
        Command::Consent(command) => volunteers::consent(store_path, command).await,
        Command::Volunteer(command) => volunteers::volunteer(store_path, command).await,
        Command::Submit(command) => submit::run(command, jobs).await,
        Command::Demo { sample } => demo::run(store_path, sample.as_deref(), jobs).await,
        Command::Align(args) => journeys::align(store_path, &args).await,
        Command::Init => {
            let (store, created) = Store::init(store_path)
                .await
                .with_context(|| format!("creating the store at {}", store_path.display()))?;
            let version = store.schema_version().await?;
            println!(
                "{} store at {} (schema version {version})",
                if created { "created" } else { "opened" },
                store_path.display()
            );
            store.close().await;
            Ok(ExitCode::SUCCESS)
        }
        Command::Ingest(command) => {
            let store = open(store_path, Access::Write).await?;
            let code = ingest::ingest(&store, command, jobs).await;
            store.close().await;
            code
        }
        Command::List(ListCommand::Assets { json }) => {
            let store = open(store_path, Access::Read).await?;
            records::list_assets(&store, json).await?;
            store.close().await;
            Ok(ExitCode::SUCCESS)
        }
        Command::Validate { explain, what } => match (explain, what) {
            (Some(code), _) => validate::explain(&code),
            (
                None,
                Some(ValidateCommand::Short {
                    json,
                    picture,
                    checks,
                }),
            ) => {
                let store = open(store_path, Access::Write).await?;
                let args = validate::ShortArgs {
                    json,
                    picture,
                    checks,
                    jobs,
                };
                let code = validate::short(&store, &args).await;
                store.close().await;
                code
            }
            (None, None) => {
                anyhow::bail!(
                    "say what to validate (`curator validate short`) or give --explain CODE"
                )
            }
        },
        Command::Stats(StatsCommand::Short { json }) => {
            let store = open(store_path, Access::Read).await?;
            let code = records::stats_short(&store, json).await;
            store.close().await;
            code
        }
        Command::Stats(StatsCommand::Rsm {
            json,
            compare_published,
        }) => {
            let store = open(store_path, Access::Read).await?;
            let code = records::stats_rsm(&store, json, compare_published).await;
            store.close().await;
            code
        }
        Command::Journey(command) => journeys::journey(store_path, command).await,
    }
}
