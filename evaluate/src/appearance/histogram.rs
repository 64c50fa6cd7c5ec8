//! The histograms the appearance descriptors are made of: gradient orientations over a grid of
//! cells, and hue × saturation colour with grey bins.
//!
//! Everything here uses only addition, subtraction, multiplication, division and square roots
//! of `f32` (the arc tangent is a polynomial of our own, not the platform's), and Rust never fuses
//! or reorders floating-point operations, so a picture gives the same bits on every machine.

use std::f32::consts::PI;

/// A picture shrunk, if need be, to a size the descriptors are computed at: 8-bit RGB, row-major.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Rgb {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
}

impl Rgb {
    /// Shrinks by the whole factor k = ⌈long side / `max_side`⌉ (1 when the picture already
    /// fits), each pixel the rounded mean of a k × k block; the last `width mod k` columns and
    /// `height mod k` rows are dropped. Integer arithmetic, so exact everywhere, and one pass
    /// over the pixels, which matters for 8-megapixel phone photos.
    pub fn shrunk(width: usize, height: usize, pixels: &[u8], max_side: usize) -> Rgb {
        let factor = factor(width, height, max_side);
        if factor == 1 {
            return Rgb {
                width,
                height,
                pixels: pixels.to_vec(),
            };
        }
        let (out_width, out_height) = (width / factor, height / factor);
        // Sums down each column of a band of `factor` rows first (a loop the compiler
        // vectorises), then across each block of `factor` columns.
        let used = out_width * factor * 3;
        let mut columns = vec![0u32; used];
        let mut out = Vec::with_capacity(out_width * out_height * 3);
        let area = (factor * factor) as u32;
        for out_y in 0..out_height {
            columns.fill(0);
            for y in out_y * factor..(out_y + 1) * factor {
                let row = &pixels[y * width * 3..][..used];
                for (sum, value) in columns.iter_mut().zip(row) {
                    *sum += u32::from(*value);
                }
            }
            for block in columns.chunks_exact(factor * 3) {
                let mut sum = [0u32; 3];
                for pixel in block.chunks_exact(3) {
                    sum[0] += pixel[0];
                    sum[1] += pixel[1];
                    sum[2] += pixel[2];
                }
                out.extend(sum.map(|sum| ((sum + area / 2) / area) as u8));
            }
        }
        Rgb {
            width: out_width,
            height: out_height,
            pixels: out,
        }
    }

    /// BT.601 luma, (299 R + 587 G + 114 B) / 1000 rounded to the nearest level: integer
    /// arithmetic, so a grey pixel keeps its level exactly.
    pub fn luma(&self) -> Plane {
        let values = self
            .pixels
            .chunks_exact(3)
            .map(|pixel| {
                let weighted = 299 * u32::from(pixel[0])
                    + 587 * u32::from(pixel[1])
                    + 114 * u32::from(pixel[2]);
                ((weighted + 500) / 1000) as f32
            })
            .collect();
        Plane {
            width: self.width,
            height: self.height,
            values,
        }
    }
}

/// The shrink factor of [`Rgb::shrunk`] for a picture of this size.
pub(super) fn factor(width: usize, height: usize, max_side: usize) -> usize {
    width.max(height).div_ceil(max_side.max(1)).max(1)
}

/// A grey picture as `f32`, row-major.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Plane {
    pub width: usize,
    pub height: usize,
    pub values: Vec<f32>,
}

impl Plane {
    /// Blurred with the binomial kernel [1, 2, 1] / 4 along rows, then along columns, edges
    /// replicated: it takes the edge off JPEG block boundaries and sensor noise before
    /// differentiating, at the cost of very little detail.
    pub fn blurred(&self) -> Plane {
        let (width, height) = (self.width, self.height);
        if width == 0 || height == 0 {
            return self.clone();
        }
        let mut across = vec![0f32; width * height];
        for y in 0..height {
            let row = &self.values[y * width..(y + 1) * width];
            for x in 0..width {
                let left = row[x.saturating_sub(1)];
                let right = row[(x + 1).min(width - 1)];
                across[y * width + x] = 0.25 * left + 0.5 * row[x] + 0.25 * right;
            }
        }
        let mut values = vec![0f32; width * height];
        for y in 0..height {
            let up = &across[y.saturating_sub(1) * width..][..width];
            let here = &across[y * width..][..width];
            let down = &across[(y + 1).min(height - 1) * width..][..width];
            for x in 0..width {
                values[y * width + x] = 0.25 * up[x] + 0.5 * here[x] + 0.25 * down[x];
            }
        }
        Plane {
            width,
            height,
            values,
        }
    }
}

/// A rectangle of pixels, `left..right` × `top..bottom`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Region {
    pub left: usize,
    pub top: usize,
    pub right: usize,
    pub bottom: usize,
}

impl Region {
    pub fn whole(width: usize, height: usize) -> Region {
        Region {
            left: 0,
            top: 0,
            right: width,
            bottom: height,
        }
    }

    /// The centred rectangle of `fraction` of the width and of the height.
    pub fn centred(width: usize, height: usize, fraction: f64) -> Region {
        let keep = |side: usize| ((side as f64 * fraction).round() as usize).clamp(1, side.max(1));
        let (kept_width, kept_height) = (keep(width), keep(height));
        let left = (width - kept_width.min(width)) / 2;
        let top = (height - kept_height.min(height)) / 2;
        Region {
            left,
            top,
            right: left + kept_width.min(width),
            bottom: top + kept_height.min(height),
        }
    }

    /// The bounding box of the `true` pixels of a `width`-wide mask, or `None` when there is none.
    pub fn bounding(mask: &[bool], width: usize) -> Option<Region> {
        let mut region: Option<Region> = None;
        for (index, _) in mask.iter().enumerate().filter(|(_, inside)| **inside) {
            let (x, y) = (index % width, index / width);
            let r = region.get_or_insert(Region {
                left: x,
                top: y,
                right: x + 1,
                bottom: y + 1,
            });
            r.left = r.left.min(x);
            r.right = r.right.max(x + 1);
            r.bottom = r.bottom.max(y + 1);
        }
        region
    }
}

/// The shape of a gradient-orientation histogram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Grid {
    pub columns: usize,
    pub rows: usize,
    pub bins: usize,
}

impl Grid {
    pub fn len(&self) -> usize {
        self.columns * self.rows * self.bins
    }
}

/// Gradient-orientation histograms of `plane` (already blurred) over a `grid` of equal cells
/// covering `region`, laid out cell by cell (row-major), `bins` orientations per cell.
///
/// Gradients are central differences, at pixels with four neighbours only. Each pixel votes
/// its gradient magnitude, shared out linearly between the two nearest orientation bins
/// (unsigned orientation: 0°–180°, bin `k` centred at (k + ½)·180°/bins) and bilinearly between
/// the four nearest cell centres (clamped to the outer cells at the borders, so every pixel
/// votes in full). With a `mask`, only the pixels it marks vote. The histogram is not
/// normalised.
pub(super) fn orientation_histogram(
    plane: &Plane,
    region: Region,
    mask: Option<&[bool]>,
    grid: Grid,
) -> Vec<f32> {
    let mut histogram = vec![0f32; grid.len()];
    let (width, height) = (plane.width, plane.height);
    if width < 3 || height < 3 || region.right <= region.left || region.bottom <= region.top {
        return histogram;
    }
    let cell_width = (region.right - region.left) as f32 / grid.columns as f32;
    let cell_height = (region.bottom - region.top) as f32 / grid.rows as f32;
    let bins_per_radian = grid.bins as f32 / PI;
    let (x_from, x_to) = (region.left.max(1), region.right.min(width - 1));
    let columns: Vec<(usize, usize, f32)> = (x_from..x_to)
        .map(|x| {
            share(
                ((x - region.left) as f32 + 0.5) / cell_width - 0.5,
                grid.columns,
            )
        })
        .collect();
    let values = &plane.values;
    // Per row of pixels, first every gradient's magnitude and orientation (a loop without
    // branches, which the compiler vectorises), then the votes. The votes of a row go by column
    // of cells and orientation, and only then to the two nearest rows of cells: half the
    // scattered additions per pixel.
    let count = x_to.saturating_sub(x_from);
    let mut magnitudes = vec![0f32; count];
    let mut positions = vec![0f32; count];
    let row_cells = grid.columns * grid.bins;
    let mut row_votes = vec![0f32; row_cells];
    for y in region.top.max(1)..region.bottom.min(height - 1) {
        let above = &values[(y - 1) * width + x_from..][..count];
        let below = &values[(y + 1) * width + x_from..][..count];
        let left = &values[y * width + x_from - 1..][..count];
        let right = &values[y * width + x_from + 1..][..count];
        for i in 0..count {
            let (gx, gy) = (right[i] - left[i], below[i] - above[i]);
            magnitudes[i] = (gx * gx + gy * gy).sqrt();
            // In bin units from the first bin's centre, shifted by one so that it is positive
            // and truncation is the floor: [0.5, bins + 0.5).
            positions[i] = unsigned_orientation(gx, gy) * bins_per_radian + 0.5;
        }
        row_votes.fill(0.0);
        for (i, &(column_low, column_high, column_weight)) in columns.iter().enumerate() {
            if mask.is_some_and(|mask| !mask[y * width + x_from + i]) {
                continue;
            }
            let (magnitude, position) = (magnitudes[i], positions[i]);
            let whole = position as usize;
            let bin_fraction = position - whole as f32;
            let bin_low = if whole == 0 { grid.bins - 1 } else { whole - 1 };
            let bin_high = if whole == grid.bins { 0 } else { whole };
            let (to_low, to_high) = (magnitude * (1.0 - bin_fraction), magnitude * bin_fraction);
            let (left, right) = (column_low * grid.bins, column_high * grid.bins);
            row_votes[left + bin_low] += to_low * (1.0 - column_weight);
            row_votes[left + bin_high] += to_high * (1.0 - column_weight);
            row_votes[right + bin_low] += to_low * column_weight;
            row_votes[right + bin_high] += to_high * column_weight;
        }
        let (row_low, row_high, row_weight) = share(
            ((y - region.top) as f32 + 0.5) / cell_height - 0.5,
            grid.rows,
        );
        let (low, high) = (row_low * row_cells, row_high * row_cells);
        for (cell, vote) in row_votes.iter().enumerate() {
            histogram[low + cell] += vote * (1.0 - row_weight);
            histogram[high + cell] += vote * row_weight;
        }
    }
    histogram
}

/// Linear sharing of a position, in cell units from the first cell's centre, between the two
/// nearest of `count` cells: `(lower, upper, weight of upper)`, clamped at both ends.
fn share(position: f32, count: usize) -> (usize, usize, f32) {
    if count <= 1 || position <= 0.0 {
        return (0, 0, 0.0);
    }
    let last = (count - 1) as f32;
    if position >= last {
        return (count - 1, count - 1, 0.0);
    }
    // Positive here, so truncation is the floor.
    let low = position as usize;
    (low, low + 1, position - low as f32)
}

/// The orientation of the gradient `(gx, gy)` modulo 180°, in radians, `[0, π)`.
#[inline(always)]
pub(super) fn unsigned_orientation(gx: f32, gy: f32) -> f32 {
    // Fold into the upper half-plane: a gradient and its opposite are the same edge. Each
    // choice below is a select rather than a jump, as textures make them unpredictable.
    let flip = gy < 0.0 || (gy == 0.0 && gx < 0.0);
    let (gx, gy) = if flip { (-gx, -gy) } else { (gx, gy) };
    let ax = gx.abs();
    let steep = gy > ax;
    let (near, far) = if steep { (ax, gy) } else { (gy, ax) };
    let ratio = if far > 0.0 { near / far } else { 0.0 };
    let base = arctan_unit(ratio);
    let from_x_axis = if steep { 0.5 * PI - base } else { base };
    let angle = if gx < 0.0 {
        PI - from_x_axis
    } else {
        from_x_axis
    };
    if angle >= PI { 0.0 } else { angle }
}

/// arctan t for t in [0, 1], within 10⁻⁵ rad (a 40,000th of an orientation bin): the odd
/// polynomial of degree 9 of Abramowitz and Stegun 4.4.49 (after Hastings), by Horner's rule.
#[inline(always)]
fn arctan_unit(t: f32) -> f32 {
    let t2 = t * t;
    t * (0.999_866 + t2 * (-0.330_299_5 + t2 * (0.180_141 + t2 * (-0.085_133 + t2 * 0.020_835_1))))
}

/// Colour histogram bins: `HUES` hues × `SATURATIONS` saturation bands, then `GREYS` grey
/// levels for pixels too dark or too unsaturated to have a reliable hue.
pub(super) const HUES: usize = 12;
pub(super) const SATURATIONS: usize = 3;
pub(super) const GREYS: usize = 4;
pub(super) const COLOUR_BINS: usize = HUES * SATURATIONS + GREYS;
/// Below this value (max of R, G, B over 255) a pixel is black, whatever its hue.
pub(super) const DARK_VALUE: f32 = 0.15;
/// Below this saturation ((max − min) / max) a pixel is grey.
pub(super) const GREY_SATURATION: f32 = 0.12;
/// Upper edges of the first saturation bands; the last band goes to 1.
pub(super) const SATURATION_EDGES: [f32; SATURATIONS - 1] = [0.35, 0.6];
/// Upper edges of the grey levels after black (value); the last level goes to 1.
pub(super) const GREY_EDGES: [f32; GREYS - 2] = [0.45, 0.75];

/// The colour histogram of the pixels of `region` (those `mask` marks, if given).
///
/// HSV from 8-bit RGB: value V = max / 255, saturation S = (max − min) / max, hue from the
/// usual hexagon. A pixel with V < [`DARK_VALUE`] counts in grey bin 0 (black); else with
/// S < [`GREY_SATURATION`] in grey bins 1–3 by V. Any other pixel counts in its saturation band,
/// shared linearly between the two nearest of the band's 12 hue bins (30° wide, bin `k`
/// centred at 15° + k·30°), so that a small shift of white balance moves a vote gradually. The
/// layout is hue-major within a band: `band × HUES + hue`, then the grey bins. Not normalised.
pub(super) fn colour_histogram(picture: &Rgb, region: Region, mask: Option<&[bool]>) -> Vec<f32> {
    let mut histogram = vec![0f32; COLOUR_BINS];
    let grey = HUES * SATURATIONS;
    for y in region.top..region.bottom.min(picture.height) {
        for x in region.left..region.right.min(picture.width) {
            let index = y * picture.width + x;
            if mask.is_some_and(|mask| !mask[index]) {
                continue;
            }
            let [r, g, b] = [0, 1, 2].map(|c| f32::from(picture.pixels[index * 3 + c]));
            let max = r.max(g).max(b);
            let min = r.min(g).min(b);
            let value = max / 255.0;
            if value < DARK_VALUE {
                histogram[grey] += 1.0;
                continue;
            }
            let chroma = max - min;
            let saturation = chroma / max;
            if saturation < GREY_SATURATION {
                let level = 1 + GREY_EDGES.iter().filter(|edge| value >= **edge).count();
                histogram[grey + level] += 1.0;
                continue;
            }
            // Hue in sixths of a turn, [0, 6).
            let sixths = if max == r {
                let h = (g - b) / chroma;
                if h < 0.0 { h + 6.0 } else { h }
            } else if max == g {
                (b - r) / chroma + 2.0
            } else {
                (r - g) / chroma + 4.0
            };
            let band = SATURATION_EDGES
                .iter()
                .filter(|edge| saturation >= **edge)
                .count();
            // In bins from the first bin's centre, shifted by one so that truncation is the
            // floor: [0.5, HUES + 0.5).
            let position = sixths * (HUES as f32 / 6.0) + 0.5;
            let whole = position as usize;
            let fraction = position - whole as f32;
            let low = if whole == 0 { HUES - 1 } else { whole - 1 };
            let high = if whole >= HUES { 0 } else { whole };
            histogram[band * HUES + low] += 1.0 - fraction;
            histogram[band * HUES + high] += fraction;
        }
    }
    histogram
}

/// Divides by the sum, so the entries add up to 1; an all-zero histogram stays all zero.
pub(super) fn l1_normalise(histogram: &mut [f32]) {
    let sum: f32 = histogram.iter().sum();
    if sum > 0.0 {
        for value in histogram {
            *value /= sum;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orientation_matches_the_arc_tangent() {
        let mut worst = 0f32;
        for step in 0..3600 {
            let angle = step as f32 * 0.1f32.to_radians();
            for radius in [0.5f32, 3.0, 200.0] {
                let (gx, gy) = (radius * angle.cos(), radius * angle.sin());
                let expected = gy.atan2(gx).rem_euclid(PI);
                let found = unsigned_orientation(gx, gy);
                assert!((0.0..PI).contains(&found), "{found} for {gx}, {gy}");
                // Near 0 and π the two readings of one edge meet.
                let error = (found - expected).abs().min(PI - (found - expected).abs());
                worst = worst.max(error);
            }
        }
        assert!(worst < 1.2e-5, "worst error {worst} rad");
        assert_eq!(unsigned_orientation(0.0, 0.0), 0.0);
        assert_eq!(unsigned_orientation(-1.0, 0.0), 0.0);
        assert!((unsigned_orientation(0.0, -2.0) - 0.5 * PI).abs() < 1e-6);
    }

    fn plane(width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> Plane {
        Plane {
            width,
            height,
            values: (0..width * height)
                .map(|i| f(i % width, i / width))
                .collect(),
        }
    }

    #[test]
    fn a_vertical_edge_votes_horizontal_gradients_in_its_cells() {
        // A step from dark to light at x = 30 of 40: gradients point along x (orientation 0°),
        // which sits between the first and the last bin, half each.
        let picture = plane(40, 20, |x, _| if x < 30 { 10.0 } else { 200.0 }).blurred();
        let grid = Grid {
            columns: 4,
            rows: 2,
            bins: 8,
        };
        let histogram = orientation_histogram(&picture, Region::whole(40, 20), None, grid);
        let total: f32 = histogram.iter().sum();
        assert!(total > 0.0);
        for (cell, votes) in histogram.chunks(8).enumerate() {
            let column = cell % 4;
            let cell_total: f32 = votes.iter().sum();
            if column < 2 {
                assert_eq!(cell_total, 0.0, "cell {cell}: {votes:?}");
            } else {
                assert!(cell_total > 0.0, "cell {cell}");
                assert!((votes[0] - votes[7]).abs() < 1e-3 * cell_total, "{votes:?}");
                assert!(
                    votes[1..7].iter().all(|v| *v < 1e-3 * cell_total),
                    "{votes:?}"
                );
            }
        }
        // Every pixel votes in full: the total is the sum of the magnitudes.
        let (width, values) = (picture.width, &picture.values);
        let mut magnitudes = 0f32;
        for y in 1..19 {
            for x in 1..39 {
                let gx = values[y * width + x + 1] - values[y * width + x - 1];
                let gy = values[(y + 1) * width + x] - values[(y - 1) * width + x];
                magnitudes += (gx * gx + gy * gy).sqrt();
            }
        }
        assert!((total - magnitudes).abs() < 1e-3 * magnitudes);
    }

    #[test]
    fn a_mask_keeps_only_its_pixels() {
        let picture = plane(20, 20, |x, y| ((x * 7 + y * 13) % 17) as f32 * 10.0);
        let grid = Grid {
            columns: 2,
            rows: 2,
            bins: 8,
        };
        let none = vec![false; 400];
        let histogram = orientation_histogram(&picture, Region::whole(20, 20), Some(&none), grid);
        assert!(histogram.iter().all(|v| *v == 0.0));
        let all = vec![true; 400];
        assert_eq!(
            orientation_histogram(&picture, Region::whole(20, 20), Some(&all), grid),
            orientation_histogram(&picture, Region::whole(20, 20), None, grid)
        );
    }

    #[test]
    fn colours_fall_in_their_bins() {
        let picture = Rgb {
            width: 6,
            height: 1,
            pixels: vec![
                255, 0, 0, // pure red: hue 0°, between bins 11 and 0, top band
                0, 0, 255, // pure blue: 240°, between bins 7 and 8
                10, 10, 10, // black
                128, 128, 130, // grey, middle level
                250, 250, 250, // white
                200, 150, 150, // pale red: saturation 0.25, first band
            ],
        };
        let histogram = colour_histogram(&picture, Region::whole(6, 1), None);
        let top = 2 * HUES;
        assert_eq!(histogram[top + 11], 0.5);
        assert_eq!(histogram[top], 0.5);
        assert_eq!(histogram[top + 7], 0.5);
        assert_eq!(histogram[top + 8], 0.5);
        let grey = HUES * SATURATIONS;
        assert_eq!(histogram[grey..], [1.0, 0.0, 1.0, 1.0]);
        assert_eq!(histogram[11] + histogram[0], 1.0);
        let total: f32 = histogram.iter().sum();
        assert_eq!(total, 6.0);
    }

    #[test]
    fn shrinking_averages_whole_blocks() {
        // 5 × 3 with a long side of 2 allowed: factor 3, one output pixel from the 3 × 3 block.
        let pixels: Vec<u8> = (0..15u8).flat_map(|i| [i, 2 * i, 100]).collect();
        let small = Rgb::shrunk(5, 3, &pixels, 2);
        assert_eq!((small.width, small.height), (1, 1));
        // Mean of 0, 1, 2, 5, 6, 7, 10, 11, 12 is 6; doubled, 12.
        assert_eq!(small.pixels, [6, 12, 100]);
        assert_eq!(Rgb::shrunk(5, 3, &pixels, 5).pixels, pixels);
        assert_eq!(factor(3264, 2448, 256), 13);
        assert_eq!(factor(208, 117, 256), 1);
    }

    #[test]
    fn regions() {
        assert_eq!(
            Region::centred(100, 50, 0.8),
            Region {
                left: 10,
                top: 5,
                right: 90,
                bottom: 45
            }
        );
        let mut mask = vec![false; 30];
        assert_eq!(Region::bounding(&mask, 6), None);
        mask[6 + 2] = true;
        mask[3 * 6 + 4] = true;
        assert_eq!(
            Region::bounding(&mask, 6),
            Some(Region {
                left: 2,
                top: 1,
                right: 5,
                bottom: 4
            })
        );
    }
}
