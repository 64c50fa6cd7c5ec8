//! The coverage picture: one row per product with its 36 cells as a 3 × 12 block coloured by
//! state, laid out in columns of 25 products so 100 products stay on one readable page. Plain
//! SVG text, so the CLI writes it as is and the service can embed it in HTML.

use std::fmt::Write as _;

use curator_schema::Elevation;
use curator_schema::svg::escape;

use super::{CellState, ShortReport};

const PRODUCTS_PER_COLUMN: usize = 25;
const CELL: usize = 8;
const PITCH: usize = CELL + 1;
const LABEL_WIDTH: usize = 58;
const STATUS_WIDTH: usize = 70;
const COLUMN_WIDTH: usize = LABEL_WIDTH + 12 * PITCH + STATUS_WIDTH;
const ROW_HEIGHT: usize = 3 * PITCH + 8;
const TOP: usize = 64;
const MARGIN: usize = 16;
const LEGEND_HEIGHT: usize = 70;

/// Fill and outline of a state, and its name in tooltips and the legend.
fn style(state: CellState) -> (&'static str, &'static str, &'static str) {
    match state {
        CellState::Sound => ("#2e9d4a", "none", "sound"),
        CellState::Missing => ("#eeeeee", "#999999", "missing"),
        CellState::Duplicate => ("#f28c28", "none", "duplicate"),
        CellState::BadMask => ("#8e44ad", "none", "bad mask"),
        CellState::WrongSize => ("#e53935", "none", "wrong size"),
        CellState::Unsound => ("#7b1010", "none", "unsound"),
    }
}

/// Draws the report's coverage as an SVG document.
pub fn coverage_svg(report: &ShortReport) -> String {
    let n = report.coverage.len();
    let columns = n.div_ceil(PRODUCTS_PER_COLUMN).max(1);
    let rows = n.min(PRODUCTS_PER_COLUMN);
    // At least as wide as the legend's six entries and the title, however few the products.
    let width = MARGIN * 2 + (columns * COLUMN_WIDTH).max(6 * 100);
    let grid_bottom = TOP + rows * ROW_HEIGHT;
    let height = grid_bottom + LEGEND_HEIGHT;
    let mut svg = String::new();
    // Writing to a String cannot fail, so the results are ignored.
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(
        svg,
        r##"<rect x="0" y="0" width="{width}" height="{height}" fill="#ffffff"/>"##
    );
    let _ = writeln!(
        svg,
        r#"<text x="{MARGIN}" y="24" font-size="16" font-weight="bold">{}</text>"#,
        escape(&format!(
            "SHORT model-view coverage: {} products, {} covered",
            report.products, report.covered
        ))
    );
    let _ = writeln!(
        svg,
        r##"<text x="{MARGIN}" y="42" fill="#555555">{}</text>"##,
        escape(
            "each block: rotations 0° to 330° left to right; elevations 68 cm (top), 47 cm, 17 cm (bottom)"
        )
    );
    for column in 0..columns {
        let x = MARGIN + column * COLUMN_WIDTH + LABEL_WIDTH;
        let _ = writeln!(
            svg,
            r##"<text x="{x}" y="{}" font-size="9" fill="#555555">0°</text><text x="{}" y="{}" font-size="9" fill="#555555" text-anchor="end">330°</text>"##,
            TOP - 4,
            x + 12 * PITCH,
            TOP - 4
        );
    }

    for (index, product) in report.coverage.iter().enumerate() {
        let x0 = MARGIN + (index / PRODUCTS_PER_COLUMN) * COLUMN_WIDTH;
        let y0 = TOP + (index % PRODUCTS_PER_COLUMN) * ROW_HEIGHT;
        let sound = product
            .cells
            .iter()
            .flatten()
            .filter(|s| **s == CellState::Sound)
            .count();
        let _ = writeln!(
            svg,
            r#"<g class="product" data-product="{id}"><text x="{x0}" y="{}">{id}</text>"#,
            y0 + 3 * PITCH - 5,
            id = escape(&product.product_id)
        );
        for (e, row) in product.cells.iter().enumerate() {
            // 17 cm at the bottom, as the camera sits lowest there.
            let y = y0 + (2 - e) * PITCH;
            for (r, &state) in row.iter().enumerate() {
                let (fill, stroke, name) = style(state);
                let tip = format!(
                    "{} {} cm {}°: {name}",
                    product.product_id,
                    Elevation::HEIGHTS_CM[e],
                    r * 30
                );
                let _ = writeln!(
                    svg,
                    r#"<rect x="{}" y="{y}" width="{CELL}" height="{CELL}" fill="{fill}" stroke="{stroke}" stroke-width="0.6"><title>{}</title></rect>"#,
                    x0 + LABEL_WIDTH + r * PITCH,
                    escape(&tip)
                );
            }
        }
        let (status, colour) = if product.covered {
            ("covered".to_owned(), "#2e9d4a")
        } else {
            (format!("{sound}/36"), "#7b1010")
        };
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="{}" fill="{colour}">{}</text></g>"#,
            x0 + LABEL_WIDTH + 12 * PITCH + 6,
            y0 + 3 * PITCH - 5,
            escape(&status)
        );
    }

    let legend_y = grid_bottom + 20;
    for (i, state) in CellState::ALL.into_iter().enumerate() {
        let (fill, stroke, name) = style(state);
        let x = MARGIN + i * 100;
        let _ = writeln!(
            svg,
            r#"<g class="legend"><rect x="{x}" y="{legend_y}" width="{CELL}" height="{CELL}" fill="{fill}" stroke="{stroke}" stroke-width="0.6"/><text x="{}" y="{}">{}</text></g>"#,
            x + CELL + 4,
            legend_y + CELL,
            escape(name)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::short::ShortConfig;
    use crate::short::checks::{check_short, tests::Fixture};
    use curator_schema::{AssetRole, FirstRelease};

    #[test]
    fn draws_one_row_per_product_with_cell_tooltips() {
        let mut fx = Fixture::default();
        for n in 1..=30 {
            fx.complete(n, FirstRelease::Short30);
        }
        // Remove the 47 cm 210° view and mask of prd007.
        fx.inventory.records.retain(|r| {
            !(r.product_id.number() == 7
                && r.elevation_cm == Some(47)
                && r.rotation_deg == Some(210))
        });
        assert!(
            fx.inventory
                .records
                .iter()
                .any(|r| r.role == AssetRole::ModelView)
        );
        let report = check_short(&fx.inventory, &fx.analyses, &ShortConfig::default());
        let svg = coverage_svg(&report);
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches(r#"<g class="product""#).count(), 30);
        assert_eq!(svg.matches("<title>").count(), 30 * 36);
        assert!(svg.contains("<title>prd007 47 cm 210°: missing</title>"));
        assert!(svg.contains("<title>prd001 17 cm 0°: sound</title>"));
        assert!(svg.contains("30 products, 29 covered"));
        assert!(svg.contains(">35/36<"));
        assert!(svg.contains("68 cm (top)"));
        assert_eq!(svg.matches(r#"<g class="legend""#).count(), 6);
        // Two columns: 30 products do not fit in one of 25.
        let width = 2 * MARGIN + (2 * COLUMN_WIDTH).max(600);
        assert!(svg.contains(&format!(r#"width="{width}""#)));
    }

    #[test]
    fn escapes_text() {
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }
}
