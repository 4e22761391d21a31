//! The robustness envelope's figure and page (`wmr envelope`, docs/envelope.md): a grid of the
//! claims' outcomes, one row per variant of the study scenarios and one column per claim, and a
//! self-contained HTML page with the grid, the variants' edits and every row's deciding
//! comparisons. The caller computes every outcome; this module only draws and shows.
//!
//! ```no_run
//! use wmr_report::envelope::{write_grid, Cell, Grid};
//! use wmr_report::Outcome;
//! let grid = Grid {
//!     title: "Robustness envelope".into(),
//!     claims: vec!["claim_1".into()],
//!     variants: vec!["default".into(), "exact_model".into()],
//!     cells: vec![
//!         vec![Some(Cell { outcome: Outcome::Refuted, text: "9/27".into() })],
//!         vec![Some(Cell { outcome: Outcome::Refuted, text: "3/27".into() })],
//!     ],
//!     note: String::new(),
//! };
//! let (svg, png) = write_grid(std::path::Path::new("out/figures"), "envelope", &grid)?;
//! # Ok::<(), wmr_report::ReportError>(())
//! ```

use crate::html::{base64, esc};
use crate::plot::{font, printable, rgb, write_pair, Drawing};
use crate::style::Rgb;
use crate::{Outcome, ReportError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

/// One cell of the grid: a claim's outcome under a variant and a short text below the word
/// (e.g. `9/27`: deciding comparisons of all).
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// The outcome (the cell's colour and first word).
    pub outcome: Outcome,
    /// A short second line.
    pub text: String,
}

/// The claim × variant grid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Grid {
    /// Figure title.
    pub title: String,
    /// Column labels: the claims' ids.
    pub claims: Vec<String>,
    /// Row labels: the variants' names.
    pub variants: Vec<String>,
    /// `cells[variant][claim]`; `None`: the variant has no such verdict (drawn blank).
    pub cells: Vec<Vec<Option<Cell>>>,
    /// A line under the grid (what the numbers mean); empty for none.
    pub note: String,
}

const LABEL_W: i32 = 300;
const CELL_W: i32 = 210;
const CELL_H: i32 = 52;
const TOP: i32 = 70;
const HEAD_H: i32 = 34;

/// Background and text colour of an outcome (those of the report's verdict cells).
fn colours(o: Outcome) -> (Rgb, Rgb) {
    match o {
        Outcome::Reproduced => (Rgb(0xe4, 0xf3, 0xea), Rgb(0x0a, 0x5a, 0x2c)),
        Outcome::Refuted => (Rgb(0xfb, 0xe0, 0xde), Rgb(0x8c, 0x1d, 0x16)),
        _ => (Rgb(0xff, 0xf4, 0xcc), Rgb(0x5a, 0x4a, 0x00)),
    }
}

/// The word of an outcome (the embedded font has no ✓/✗; the word is the cue besides colour).
fn word(o: Outcome) -> &'static str {
    o.label()
}

impl Drawing for Grid {
    fn size(&self) -> (u32, u32) {
        let w = LABEL_W + CELL_W * self.claims.len().max(1) as i32 + 30;
        let h = TOP + HEAD_H + CELL_H * self.variants.len().max(1) as i32 + 50;
        (w as u32, h as u32)
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (w, _) = self.size();
        let centre = Pos::new(HPos::Center, VPos::Center);
        root.draw_text(&printable(&self.title, 100), &font(22.0).pos(centre), (w as i32 / 2, 28)).map_err(err)?;
        for (j, c) in self.claims.iter().enumerate() {
            let x = LABEL_W + CELL_W * j as i32 + CELL_W / 2;
            root.draw_text(&printable(c, 28), &font(15.0).pos(centre), (x, TOP + HEAD_H / 2)).map_err(err)?;
        }
        let grid_line = RGBColor(0xbb, 0xbb, 0xbb);
        for (i, v) in self.variants.iter().enumerate() {
            let y = TOP + HEAD_H + CELL_H * i as i32;
            let left = Pos::new(HPos::Right, VPos::Center);
            root.draw_text(&printable(v, 36), &font(15.0).pos(left), (LABEL_W - 12, y + CELL_H / 2)).map_err(err)?;
            for j in 0..self.claims.len() {
                let x = LABEL_W + CELL_W * j as i32;
                let cell = self.cells.get(i).and_then(|r| r.get(j)).and_then(Option::as_ref);
                let (bg, fg) = cell.map_or((Rgb(0xf4, 0xf4, 0xf4), Rgb(0x66, 0x66, 0x66)), |c| colours(c.outcome));
                root.draw(&Rectangle::new([(x, y), (x + CELL_W, y + CELL_H)], rgb(bg).filled())).map_err(err)?;
                root.draw(&Rectangle::new([(x, y), (x + CELL_W, y + CELL_H)], grid_line.stroke_width(1))).map_err(err)?;
                let (first, second) =
                    cell.map_or(("—".to_string(), String::new()), |c| (word(c.outcome).to_string(), printable(&c.text, 30)));
                let fg = rgb(fg);
                let style = font(15.0).color(&fg).pos(centre);
                let mid = x + CELL_W / 2;
                if second.is_empty() {
                    root.draw_text(&first, &style, (mid, y + CELL_H / 2)).map_err(err)?;
                } else {
                    root.draw_text(&first, &style, (mid, y + CELL_H / 2 - 10)).map_err(err)?;
                    root.draw_text(&second, &font(13.0).color(&fg).pos(centre), (mid, y + CELL_H / 2 + 11)).map_err(err)?;
                }
            }
        }
        if !self.note.is_empty() {
            let y = TOP + HEAD_H + CELL_H * self.variants.len().max(1) as i32 + 24;
            let grey = RGBColor(0x44, 0x44, 0x44);
            let style = font(13.0).color(&grey).pos(Pos::new(HPos::Left, VPos::Center));
            root.draw_text(&printable(&self.note, 160), &style, (20, y)).map_err(err)?;
        }
        Ok(())
    }
}

/// Writes the grid as `{stem}.svg` and `{stem}.png` in `dir` (created if needed) and returns
/// their paths. PNG text uses the embedded font, as every figure of this crate.
pub fn write_grid(dir: &Path, stem: &str, grid: &Grid) -> Result<(PathBuf, PathBuf), ReportError> {
    fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir { path: dir.to_path_buf(), source })?;
    write_pair(dir, stem, grid)
}

/// The envelope's HTML page.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Page {
    /// Page title.
    pub title: String,
    /// Paragraphs under the title (plain text; blank lines separate them).
    pub intro: String,
    /// The grid's SVG file, embedded as a `data:` image (`None`: no figure).
    pub grid_svg: Option<PathBuf>,
    /// The variants: `(name, description, edits in one line)`.
    pub variants: Vec<(String, String, String)>,
    /// The rows' table: headers and plain-text cells; the column named `outcome` is coloured.
    pub headers: Vec<String>,
    /// One row per (variant, claim).
    pub rows: Vec<Vec<String>>,
}

/// The page as HTML: no external resources, everything from the caller escaped.
pub fn render_page(page: &Page) -> Result<String, ReportError> {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n\
         body {{ font-family: system-ui, sans-serif; margin: 1.5rem; max-width: 80rem; }}\n\
         table {{ border-collapse: collapse; font-size: 0.9rem; }}\n\
         th, td {{ border: 1px solid #ccc; padding: 0.25rem 0.5rem; text-align: left; vertical-align: top; }}\n\
         th {{ background: #f4f4f4; }}\n\
         td.reproduced {{ color: #0a5a2c; background: #e4f3ea; font-weight: bold; }}\n\
         td.refuted {{ color: #8c1d16; background: #fbe0de; font-weight: bold; }}\n\
         td.inconclusive {{ color: #5a4a00; background: #fff4cc; font-style: italic; }}\n\
         img {{ max-width: 100%; }}\n</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        esc(&page.title),
        esc(&page.title)
    );
    for p in page.intro.split("\n\n").filter(|p| !p.trim().is_empty()) {
        let _ = writeln!(h, "<p>{}</p>", esc(p.trim()));
    }
    if let Some(svg) = &page.grid_svg {
        let bytes = fs::read(svg).map_err(|source| ReportError::ReadFigure { path: svg.clone(), source })?;
        let _ = write!(h, "<figure><img alt=\"{}\" src=\"data:image/svg+xml;base64,", esc(&page.title));
        base64(&mut h, &bytes);
        h.push_str("\"></figure>\n");
    }
    h.push_str("<h2>Variants</h2>\n<table>\n<thead><tr><th>variant</th><th>what it changes</th><th>edits</th></tr></thead>\n<tbody>\n");
    for (n, d, e) in &page.variants {
        let _ = writeln!(h, "<tr><td>{}</td><td>{}</td><td><code>{}</code></td></tr>", esc(n), esc(d), esc(e));
    }
    h.push_str("</tbody>\n</table>\n<h2>Verdicts per variant</h2>\n<table>\n<thead><tr>");
    for c in &page.headers {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    h.push_str("</tr></thead>\n<tbody>\n");
    let outcome_col = page.headers.iter().position(|c| c == "outcome");
    for r in &page.rows {
        h.push_str("<tr>");
        for (k, c) in r.iter().enumerate() {
            if Some(k) == outcome_col && ["reproduced", "refuted", "inconclusive"].contains(&c.as_str()) {
                let _ = write!(h, "<td class=\"{c}\">{}</td>", esc(c));
            } else {
                let _ = write!(h, "<td>{}</td>", esc(c));
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody>\n</table>\n</body>\n</html>\n");
    Ok(h)
}

/// Writes [`render_page`] to `path` atomically.
pub fn write_page(path: &Path, page: &Page) -> Result<(), ReportError> {
    crate::write_atomic(path, render_page(page)?.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_and_page_are_written_and_escaped() {
        let dir = tempfile::tempdir().unwrap();
        let grid = Grid {
            title: "envelope".into(),
            claims: vec!["claim_1".into(), "claim_2".into()],
            variants: vec!["default".into(), "<b>".into()],
            cells: vec![vec![Some(Cell { outcome: Outcome::Refuted, text: "3/27".into() }), None], vec![]],
            note: "n/m: deciding comparisons of all".into(),
        };
        let (svg, png) = write_grid(dir.path(), "envelope", &grid).unwrap();
        let text = fs::read_to_string(&svg).unwrap();
        roxmltree::Document::parse(&text).expect("well-formed SVG");
        assert!(text.contains("claim_1") && text.contains("refuted"), "{text}");
        assert!(fs::read(&png).unwrap().starts_with(b"\x89PNG"));
        let page = Page {
            title: "t".into(),
            intro: "a\n\nb".into(),
            grid_svg: Some(svg),
            variants: vec![("<v>".into(), "d".into(), "unset model".into())],
            headers: vec!["variant".into(), "outcome".into()],
            rows: vec![vec!["<v>".into(), "refuted".into()]],
        };
        let html = render_page(&page).unwrap();
        assert!(html.contains("&lt;v&gt;") && !html.contains("<v>") && html.contains("<td class=\"refuted\">"), "{html}");
        assert!(html.contains("data:image/svg+xml;base64,"));
    }
}
