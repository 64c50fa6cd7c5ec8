//! `curator validate`: the SHORT checks over the store, the coverage picture, and the
//! explanation of each finding code.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use curator_schema::Store;
use curator_validate::short::{self, Severity, ShortConfig, ShortReport};

use crate::flags::validate::CheckOptions;
use crate::output::{exit_for, write_atomically};

/// Options of `curator validate short`.
#[derive(Debug, Clone)]
pub struct ShortArgs {
    pub json: bool,
    pub picture: Option<PathBuf>,
    pub checks: CheckOptions,
    pub jobs: usize,
}

/// `curator validate --explain CODE` (or `all`).
pub fn explain(code: &str) -> Result<ExitCode> {
    if code == "all" {
        for (code, severity, text) in short::codes::FINDING_CODES {
            println!("{code} ({})\n  {text}", severity.as_str());
        }
        return Ok(ExitCode::SUCCESS);
    }
    match short::codes::explain(code) {
        Some((severity, text)) => {
            let severity = match severity {
                Severity::Error => "error (blocks a release)",
                Severity::Warning => "warning (listed for review)",
            };
            println!("{code}: {severity}\n  {text}");
            Ok(ExitCode::SUCCESS)
        }
        None => {
            let known: Vec<&str> = short::codes::FINDING_CODES
                .iter()
                .map(|(c, _, _)| *c)
                .collect();
            bail!(
                "unknown finding code {code:?}; the codes are: {}",
                known.join(", ")
            )
        }
    }
}

fn parse_size(text: &str) -> Result<(u32, u32)> {
    let (w, h) = text.split_once(['x', '×']).with_context(|| {
        format!("--view-size: expected WIDTHxHEIGHT like 986x653, found {text:?}")
    })?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|v| *v > 0)
            .with_context(|| {
                format!("--view-size: {v:?} in {text:?} is not a positive whole number")
            })
    };
    Ok((parse(w)?, parse(h)?))
}

/// `base` with the settings given in `args` in place of its own.
pub fn config(args: &CheckOptions, base: ShortConfig) -> Result<ShortConfig> {
    let mut config = base;
    if let Some(n) = args.min_stills {
        config.min_stills = n;
    }
    if let Some(bits) = args.dhash_threshold {
        config.dhash_threshold = bits;
    }
    if !args.view_sizes.is_empty() {
        config.view_sizes = args
            .view_sizes
            .iter()
            .map(|s| parse_size(s))
            .collect::<Result<_>>()?;
    }
    if let Some(levels) = &args.mask_levels {
        config.mask_levels = levels
            .split(',')
            .map(|l| {
                l.trim()
                    .parse::<u8>()
                    .with_context(|| format!("--mask-levels: {l:?} is not a grey level 0 to 255"))
            })
            .collect::<Result<_>>()?;
    }
    config
        .sound()
        .map_err(|problem| anyhow::anyhow!("the SHORT check settings: {problem}"))?;
    Ok(config)
}

/// The store's settings of the SHORT checks with those given in `args` in their place.
pub async fn store_config(store: &Store, args: &CheckOptions) -> Result<ShortConfig> {
    let base = ShortConfig::of_store(store)
        .await
        .context("reading the store's settings")?;
    config(args, base)
}

/// Analyses what is new, then checks everything. Returns the report.
pub async fn run_short(store: &Store, args: &ShortArgs) -> Result<ShortReport> {
    let config = store_config(store, &args.checks).await?;
    short::run(store, &config, args.jobs)
        .await
        .context("validating the SHORT records")
}

/// `curator validate short`.
pub async fn short(store: &Store, args: &ShortArgs) -> Result<ExitCode> {
    let report = run_short(store, args).await?;
    if let Some(path) = &args.picture {
        write_picture(path, &report)?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_report(&report, args.picture.as_deref());
    }
    let blocking = report
        .findings
        .iter()
        .any(|f| f.severity == Severity::Error);
    Ok(exit_for(!blocking))
}

/// Writes the coverage picture (SVG).
pub fn write_picture(path: &Path, report: &ShortReport) -> Result<()> {
    if path
        .extension()
        .is_some_and(|e| !e.eq_ignore_ascii_case("svg"))
    {
        bail!(
            "{}: the coverage picture is written as SVG; give a file name ending in .svg",
            path.display()
        );
    }
    write_atomically(path, short::picture::coverage_svg(report).as_bytes())
}

fn print_report(report: &ShortReport, picture: Option<&Path>) {
    println!(
        "SHORT: {} products, {} covered (all 36 views sound); perceptual duplicates within {} bits",
        report.products, report.covered, report.config.dhash_threshold
    );
    let mut by_code: BTreeMap<&str, (Severity, usize)> = BTreeMap::new();
    for finding in &report.findings {
        by_code
            .entry(finding.code)
            .or_insert((finding.severity, 0))
            .1 += 1;
    }
    for (code, (severity, count)) in &by_code {
        println!("  {count:>6}  {:<7}  {code}", severity.as_str());
    }
    for finding in &report.findings {
        let cell = match (finding.elevation_cm, finding.rotation_deg) {
            (Some(e), Some(r)) => format!(" {e} cm {r}°"),
            _ => String::new(),
        };
        let product = finding.product_id.as_deref().unwrap_or("-");
        println!("{} {product}{cell}: {}", finding.code, finding.message);
    }
    if let Some(path) = picture {
        println!("coverage picture written to {}", path.display());
    }
    if !report.findings.is_empty() {
        println!("explain a code with `curator validate --explain CODE`");
    }
}
