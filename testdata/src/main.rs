//! `curator-testdata`: writes the built-in sample, benchmark inputs and model-view trees.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "curator-testdata",
    version,
    about = "Generate deterministic SHORT test data"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Write the small built-in sample (products.csv and models/) used by `curator demo`
    Sample {
        /// Folder to write into (created if missing)
        #[arg(long)]
        out: PathBuf,
    },
    /// Write phone-like JPEGs in the query layout, for ingest benchmarks
    PhoneJpegs {
        /// How many JPEGs to write
        #[arg(long, default_value_t = 10_000)]
        count: usize,
        /// Root of the query tree (created if missing)
        #[arg(long)]
        out: PathBuf,
        /// Also write a products.csv of the 30 SHORT-30 products here
        #[arg(long)]
        products: Option<PathBuf>,
    },
    /// Write all 36 model views and masks of some products
    Models {
        /// Product numbers, as ranges and lists: 1-100, 1,2,31
        #[arg(long, default_value = "1-100")]
        products: String,
        #[arg(long, default_value_t = 986)]
        width: u32,
        #[arg(long, default_value_t = 653)]
        height: u32,
        /// Root of the model tree (created if missing)
        #[arg(long)]
        out: PathBuf,
    },
}

/// Parses `1-100`, `1,2,31` or a mix such as `1-3,31`.
fn parse_products(text: &str) -> Result<Vec<u32>> {
    let mut products = Vec::new();
    for part in text
        .split(',')
        .map(str::trim)
        .filter(|part| !part.is_empty())
    {
        let number = |text: &str| -> Result<u32> {
            text.trim()
                .parse()
                .with_context(|| format!("product list {text:?}: expected a number such as 31"))
        };
        match part.split_once('-') {
            Some((first, last)) => {
                let (first, last) = (number(first)?, number(last)?);
                if first > last {
                    bail!("product range {part:?} runs backwards");
                }
                products.extend(first..=last);
            }
            None => products.push(number(part)?),
        }
    }
    if products.is_empty() {
        bail!("product list {text:?} is empty");
    }
    Ok(products)
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let started = Instant::now();
    match cli.command {
        Command::Sample { out } => {
            let files = curator_testdata::write_sample(&out)
                .with_context(|| format!("writing the sample to {}", out.display()))?;
            println!("wrote {files} files to {}", out.display());
        }
        Command::PhoneJpegs {
            count,
            out,
            products,
        } => {
            if let Some(products) = products {
                curator_testdata::write_products_csv(&products, 30)?;
                println!("wrote {}", products.display());
            }
            curator_testdata::write_phone_jpegs(&out, count)
                .with_context(|| format!("writing phone jpegs to {}", out.display()))?;
            println!(
                "wrote {count} jpegs to {} in {:.2} s",
                out.display(),
                started.elapsed().as_secs_f64()
            );
        }
        Command::Models {
            products,
            width,
            height,
            out,
        } => {
            let products = parse_products(&products)?;
            let files = curator_testdata::write_model_tree(&out, &products, width, height)
                .with_context(|| format!("writing model views to {}", out.display()))?;
            println!(
                "wrote {files} files to {} in {:.2} s",
                out.display(),
                started.elapsed().as_secs_f64()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_lists_parse() {
        assert_eq!(parse_products("1-3,31").unwrap(), [1, 2, 3, 31]);
        assert_eq!(parse_products("7").unwrap(), [7]);
        assert!(parse_products("3-1").is_err());
        assert!(parse_products("x").is_err());
        assert!(parse_products("").is_err());
    }
}
