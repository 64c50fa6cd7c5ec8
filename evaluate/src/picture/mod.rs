//! Pictures of the scores, as SVG: the RSM error CDF with its bootstrap band, and the SHORT
//! precision/recall curves of the best and the worst products. Plain SVG text built without a
//! drawing library, so that the command line writes it to a file and the service can inline it
//! in a page.
//!
//! Every picture announces itself to a screen reader (`role="img"`, labelled by its `<title>`
//! and a `<desc>` that states the key numbers in words), and the same input always gives the
//! same bytes: numbers are written with fixed decimals, and a number that is not finite is
//! written as words ("n/a") or left out of the drawing, never as `NaN`.

mod cdf;
mod pr;

use std::fmt::Write as _;

use curator_schema::svg::{escape, fixed};

pub use cdf::cdf_svg;
pub use pr::pr_svg;

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 480.0;
const LEFT: f64 = 72.0;
const TOP: f64 = 72.0;
/// Room between a plot's frame and its data, so that a curve along 0 or 1 stays clear of the
/// frame.
const PAD: f64 = 8.0;

const GRID: &str = "#e3e3e3";
const AXIS: &str = "#444444";
const MUTED: &str = "#444444";

/// Ids of a picture's title, description and clip path. They carry a hash of the title, so
/// that several pictures inlined in one page do not share ids.
struct Ids {
    title: String,
    desc: String,
    clip: String,
}

impl Ids {
    fn new(kind: &str, title: &str) -> Self {
        // FNV-1a: stable across runs and platforms, unlike the standard library's hasher.
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for byte in title.bytes() {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
        let stem = format!("{kind}-{:08x}", hash >> 32);
        Self {
            title: format!("{stem}-title"),
            desc: format!("{stem}-desc"),
            clip: format!("{stem}-plot"),
        }
    }
}

fn open_svg(svg: &mut String, height: f64, ids: &Ids, title: &str, desc: &str) {
    let _ = writeln!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img" aria-labelledby="{} {}" font-family="sans-serif" font-size="13" fill="#222222">"##,
        ids.title,
        ids.desc,
        w = coord0(WIDTH),
        h = coord0(height),
    );
    let _ = writeln!(
        svg,
        r##"<title id="{}">{}</title>"##,
        ids.title,
        escape(title)
    );
    let _ = writeln!(svg, r##"<desc id="{}">{}</desc>"##, ids.desc, escape(desc));
    let _ = writeln!(
        svg,
        r##"<rect width="100%" height="100%" fill="#ffffff"/>"##
    );
}

fn heading(svg: &mut String, title: &str, headline: &str) {
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="28" font-size="17" font-weight="bold">{}</text>"##,
        coord(LEFT),
        escape(title)
    );
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="50" fill="{MUTED}">{}</text>"##,
        coord(LEFT),
        escape(headline)
    );
}

fn clip_path(svg: &mut String, ids: &Ids, width: f64, height: f64) {
    // A little slack so that a line on the frame keeps its full stroke width.
    let _ = writeln!(
        svg,
        r##"<defs><clipPath id="{}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath></defs>"##,
        ids.clip,
        coord(LEFT - 2.0),
        coord(TOP - 2.0),
        coord(width + 4.0),
        coord(height + 4.0)
    );
}

fn frame(svg: &mut String, x: f64, y: f64, width: f64, height: f64) {
    let _ = writeln!(
        svg,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="{AXIS}"/>"##,
        coord(x),
        coord(y),
        coord(width),
        coord(height)
    );
}

/// The name under an x axis whose line is at `bottom`, centred on `middle`.
fn x_axis_name(svg: &mut String, name: &str, middle: f64, bottom: f64) {
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="{}" text-anchor="middle">{}</text>"##,
        coord(middle),
        coord(bottom + 42.0),
        escape(name),
    );
}

fn y_axis_name(svg: &mut String, name: &str, middle: f64) {
    let _ = writeln!(
        svg,
        r##"<text x="22" y="{m}" transform="rotate(-90 22 {m})" text-anchor="middle">{}</text>"##,
        escape(name),
        m = coord(middle),
    );
}

/// A round tick step for an axis from 0 to `max` (1, 2, 2.5 or 5 times a power of ten, at most
/// ten steps), and the decimals its labels need.
fn tick_step(max: f64) -> (f64, usize) {
    for exponent in -3..=9 {
        for mantissa in [1.0, 2.0, 2.5, 5.0] {
            let step = mantissa * 10_f64.powi(exponent);
            if max / step <= 10.0 + 1e-9 {
                let decimals = (0..4)
                    .find(|d| {
                        let scaled = step * 10_f64.powi(*d);
                        (scaled - scaled.round()).abs() < 1e-6
                    })
                    .unwrap_or(4) as usize;
                return (step, decimals);
            }
        }
    }
    (max / 10.0, 0)
}

fn plural<'a>(count: usize, one: &'a str, many: &'a str) -> &'a str {
    if count == 1 { one } else { many }
}

fn fixed_or(value: Option<f64>, decimals: usize) -> String {
    value.map_or_else(|| "n/a".to_owned(), |v| fixed(v, decimals))
}

fn metres(value: Option<f64>) -> String {
    match value.filter(|v| v.is_finite()) {
        Some(v) => format!("{} m", fixed(v, 2)),
        None => "n/a".to_owned(),
    }
}

/// A coordinate, to a tenth of a pixel.
fn coord(value: f64) -> String {
    curator_schema::svg::coord(value, 1)
}

fn coord0(value: f64) -> String {
    curator_schema::svg::coord(value, 0)
}

#[cfg(test)]
mod tests;
