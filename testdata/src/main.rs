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
    /// Write RSM journey folders (frames/, frames.csv, wheel.csv, journey.toml) with known truth
    Journeys {
        /// How many journeys (passes over the corridors C1..C6, ten each)
        #[arg(long, default_value_t = 1)]
        count: usize,
        /// First seed; journey k uses seed + k
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Corridor length in metres (default: each corridor's published average length)
        #[arg(long)]
        length: Option<f64>,
        /// Name every journey's corridor so (default: C1..C6, ten passes each)
        #[arg(long)]
        corridor: Option<String>,
        /// Folder to write the journeys into, one sub-folder each (created if missing)
        #[arg(long)]
        out: PathBuf,
        /// Encode each journey's frames into video.mp4 (H.264 with B-frames, timescale 90000)
        /// with the ffmpeg command, instead of leaving frames/ and frames.csv
        #[arg(long)]
        video: bool,
        /// Store the frames as JPEG (quality 85) instead of PNG, to keep a sample small
        #[arg(long, conflicts_with = "video")]
        jpeg: bool,
        /// Every pass of a corridor walks past the same wall (for appearance-based
        /// localisation); without it each journey has a wall of its own
        #[arg(long)]
        shared_wall: bool,
    },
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

/// Re-encodes every PNG frame of `frames` as a JPEG of the same index.
fn frames_to_jpeg(frames: &std::path::Path) -> Result<()> {
    for entry in std::fs::read_dir(frames)? {
        let path = entry?.path();
        if path.extension().is_none_or(|e| e != "png") {
            continue;
        }
        let image = image::open(&path)
            .with_context(|| format!("reading {}", path.display()))?
            .to_rgb8();
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85)
            .encode_image(&image)
            .with_context(|| format!("encoding {}", path.display()))?;
        std::fs::write(path.with_extension("jpg"), jpeg)?;
        std::fs::remove_file(&path)?;
    }
    Ok(())
}

/// Average surveyed lengths of RSM's corridors C1..C6 (SPEC §3), metres.
const CORRIDOR_LENGTHS_M: [f64; 6] = [57.9, 31.0, 52.7, 49.3, 54.3, 55.9];

fn main() -> Result<()> {
    let cli = Cli::parse();
    let started = Instant::now();
    match cli.command {
        Command::Journeys {
            count,
            seed,
            length,
            corridor: corridor_name,
            out,
            video,
            jpeg,
            shared_wall,
        } => {
            let mut truths = String::from("journey,truth_offset_s,frames\n");
            for k in 0..count {
                let corridor = k / 10 % 6;
                let pass = k % 10 + 1;
                let spec = curator_testdata::journey::JourneySpec {
                    seed: seed + k as u64,
                    corridor: corridor_name
                        .clone()
                        .unwrap_or_else(|| format!("C{}", corridor + 1)),
                    pass: pass as u32,
                    device: if k % 2 == 0 { "nexus4" } else { "glass" }.into(),
                    corridor_length_m: length.unwrap_or(CORRIDOR_LENGTHS_M[corridor]),
                    // H.264 needs even sizes: a video is rendered at twice the published
                    // 208×117, as a phone records more than the published size.
                    width: if video { 416 } else { 208 },
                    height: if video { 234 } else { 117 },
                    ..Default::default()
                };
                let spec = curator_testdata::journey::JourneySpec {
                    wall_seed: shared_wall
                        .then(|| curator_testdata::journey::corridor_wall_seed(&spec.corridor)),
                    ..spec
                };
                let name = format!("{}-P{pass:02}", spec.corridor);
                let dir = out.join(&name);
                let journey = curator_testdata::journey::write_journey_folder(&dir, &spec)
                    .with_context(|| format!("writing the journey {}", dir.display()))?;
                if jpeg {
                    frames_to_jpeg(&dir.join("frames"))?;
                }
                if video {
                    curator_testdata::video::frames_folder_to_video(&dir, 90_000)
                        .with_context(|| format!("encoding the video of {}", dir.display()))?;
                }
                truths.push_str(&format!(
                    "{name},{:.6},{}\n",
                    journey.truth_offset_s,
                    journey.frames_pts_s.len()
                ));
            }
            std::fs::write(out.join("truth.csv"), truths)?;
            println!(
                "wrote {count} journeys to {} in {:.2} s (true offsets in truth.csv)",
                out.display(),
                started.elapsed().as_secs_f64()
            );
        }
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
