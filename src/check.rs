//! `curator check`: runs the store's check (and repair) and prints what it found.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;
use curator_ops::check::{CheckReport, CheckRequest, check};

use crate::output::exit_for;
use crate::progress::Bar;

pub async fn run(
    store: &Path,
    blobs: bool,
    repair: bool,
    from: Option<&Path>,
    json: bool,
    jobs: usize,
) -> Result<ExitCode> {
    let request = CheckRequest {
        store,
        blobs,
        repair,
        from,
        jobs,
    };
    let report = check(&request, &Bar::new("hashing blobs")).await?;
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_report(&report, blobs);
    }
    Ok(exit_for(report.clean()))
}

fn print_report(report: &CheckReport, blobs: bool) {
    if report.database.is_empty() {
        println!("database: sound ({} blob rows)", report.blob_rows);
    } else {
        for problem in &report.database {
            println!("database: {problem}");
        }
    }
    for sha in &report.missing {
        println!("missing blob {sha}: a record names it, the blob folder does not hold it");
    }
    for sha in &report.damaged {
        println!("damaged blob {sha}: its bytes no longer hash to its name");
    }
    for path in &report.orphans {
        println!("orphan {path}: no record names it");
    }
    for path in &report.staging {
        println!("left in staging: {path}");
    }
    for problem in &report.renditions_damaged {
        println!("bad rendition {problem}");
    }
    for path in &report.renditions_partial {
        println!("half-built rendition {path}: its run is gone");
    }
    if report.repair {
        for sha in &report.repaired {
            println!("put back {sha}");
        }
        for sha in &report.unrepaired {
            println!("not repaired {sha}: no file of that content under --from");
        }
        println!("removed {} orphans and leftovers", report.removed);
    }
    let hashed = if blobs {
        format!("{} blobs hashed again", report.hashed)
    } else {
        "blobs not hashed (add --blobs)".to_owned()
    };
    println!(
        "check: {}; {} missing, {} damaged, {} orphans, {} left in staging; {} renditions, {} bad, {} half-built",
        hashed,
        report.missing.len(),
        report.damaged.len(),
        report.orphans.len(),
        report.staging.len(),
        report.renditions,
        report.renditions_damaged.len(),
        report.renditions_partial.len()
    );
}
