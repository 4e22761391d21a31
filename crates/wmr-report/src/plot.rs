//! The plotting kit every drawing of this crate is made with: the embedded font, colours,
//! line styles, legends, axis ranges and tick labels, text made safe to draw, the number format
//! shared by figures, the playback and the HTML pages ([`format_number`]), and the two
//! backends (SVG and PNG) a [`Drawing`] is rendered on and written with ([`write_pair`]).
//!
//! The bottom layer of the crate's modules: it uses [`style`](crate::style) and the crate
//! root's error and file writing only, and the figures ([`write_figures`](crate::write_figures),
//! the box plots and the Pareto figure, the envelope grid, the sweep heat maps, the playback
//! GIF) and the pages all build on it.

use crate::style::Rgb;
use crate::{write_atomic, ReportError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

// ---------------------------------------------------------------------------------------------
// Text and numbers

/// User text for drawing: at most `max` characters, control characters (not allowed in SVG's
/// XML) replaced by U+FFFD.
pub(crate) fn printable(s: &str, max: usize) -> String {
    s.chars().take(max).map(|c| if c.is_control() { '\u{fffd}' } else { c }).collect()
}

/// HTML- and XML-escapes text for element content and quoted attribute values.
pub(crate) fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            // Control characters other than tab/newline are not allowed in HTML text.
            c if c.is_control() && c != '\n' && c != '\t' && c != '\r' => out.push('\u{fffd}'),
            c => out.push(c),
        }
    }
    out
}

/// A number for a table or a caption: four significant digits in fixed point
/// (`0.02360`, `12.35`, `1234`), and three significant digits in scientific notation when its
/// magnitude is below 10⁻³ or at least 10⁵ (`1.90e-7`, `2.35e5`), so a sub-millimetre length
/// never shows as `0.0000`. Zero is `0`; NaN is `n/a`, infinities `inf` / `-inf`.
///
/// ```
/// use wmr_report::format_number;
/// assert_eq!(format_number(1.9e-7), "1.90e-7");
/// assert_eq!(format_number(0.0236), "0.02360");
/// assert_eq!(format_number(-12.345), "-12.35");
/// assert_eq!(format_number(0.0), "0");
/// assert_eq!(format_number(f64::NAN), "n/a");
/// ```
pub fn format_number(v: f64) -> String {
    if v.is_nan() {
        return "n/a".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.decimals$}");
    // Rounding can carry into a new digit (9.9996 → 10.000): one decimal fewer then.
    let digits = s.chars().filter(char::is_ascii_digit).skip_while(|c| *c == '0').count();
    if digits > 4 && decimals > 0 {
        let d = decimals - 1;
        return format!("{v:.d$}");
    }
    s
}

// ---------------------------------------------------------------------------------------------
// Font and colours

/// The embedded font: DejaVu Sans, subset to Latin, Greek, punctuation, sub/superscripts and a
/// few math symbols (`assets/README.md`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");

/// The family name the font is registered under. PNG text is drawn with the embedded font; SVG
/// text names this list as its CSS `font-family`, so a viewer without DejaVu Sans falls back to
/// its own sans-serif font.
const FONT_FAMILY: &str = "DejaVu Sans, Verdana, sans-serif";

/// Registers the embedded font with plotters (once); `false` if it is not a valid font.
pub(crate) fn register_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font(FONT_FAMILY, FontStyle::Bold, FONT).is_ok()
    })
}

/// Text in the embedded font, black, `size` pixels.
pub(crate) fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font()).color(&BLACK)
}

/// A [`style`](crate::style) colour as plotters' colour.
pub(crate) fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

// ---------------------------------------------------------------------------------------------
// Drawings and their backends

/// Something drawn the same way on the SVG and the bitmap backend.
pub(crate) trait Drawing {
    /// Pixel size.
    fn size(&self) -> (u32, u32);
    /// Draws everything onto `root` (already white).
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
    /// A `<metadata>` element for the SVG, made after drawing (the plotted numbers and where
    /// they were drawn, for tests and readers); `None` by default.
    fn svg_metadata(&self) -> Option<String> {
        None
    }
    /// Whether the PNG is compressed harder (about half the bytes, twice the time): for small
    /// figures meant to be shared, such as the forest plots. Fast compression by default.
    fn compact_png(&self) -> bool {
        false
    }
}

/// Writes a drawing as `{stem}.svg` and `{stem}.png` in `dir` (atomically); returns the paths.
pub(crate) fn write_pair(dir: &Path, stem: &str, d: &impl Drawing) -> Result<(PathBuf, PathBuf), ReportError> {
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    write_atomic(&svg_path, render_svg(d, &svg_path)?.as_bytes())?;
    write_atomic(&png_path, &render_png(d, &png_path)?)?;
    Ok((svg_path, png_path))
}

fn render_svg(d: &impl Drawing, path: &Path) -> Result<String, ReportError> {
    if !register_font() {
        return Err(ReportError::Font { path: path.to_path_buf() });
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, d.size()).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| e.to_string())
            .and_then(|()| d.draw_on(&root))
            .and_then(|()| root.present().map_err(|e| e.to_string()))
    }
    .map_err(|message| ReportError::Render { path: path.to_path_buf(), message })?;
    if let Some(meta) = d.svg_metadata() {
        // Right after the root element's start tag.
        if let Some(end) = svg.find("<svg").and_then(|k| svg[k..].find('>').map(|e| k + e + 1)) {
            svg.insert_str(end, &meta);
        }
    }
    Ok(svg)
}

fn render_png(d: &impl Drawing, path: &Path) -> Result<Vec<u8>, ReportError> {
    if !register_font() {
        return Err(ReportError::Font { path: path.to_path_buf() });
    }
    let (w, h) = d.size();
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let backend = BitMapBackend::with_buffer_and_format(&mut pixels, (w, h))
            .map_err(|e| ReportError::Render { path: path.to_path_buf(), message: e.to_string() })?;
        let root: DrawingArea<BitMapBackend, Shift> = backend.into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| e.to_string())
            .and_then(|()| d.draw_on(&root))
            .and_then(|()| root.present().map_err(|e| e.to_string()))
    }
    .map_err(|message| ReportError::Render { path: path.to_path_buf(), message })?;
    let encode = |pixels: &[u8]| -> Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(if d.compact_png() { png::Compression::High } else { png::Compression::Fast });
        let mut writer = enc.write_header()?;
        writer.write_image_data(pixels)?;
        writer.finish()?;
        Ok(out)
    };
    encode(&pixels).map_err(|e| ReportError::Encode { path: path.to_path_buf(), message: e.to_string() })
}

// ---------------------------------------------------------------------------------------------
// Lines and legends

/// Width of a data line, pixels.
pub(crate) const LINE_WIDTH: u32 = 2;

/// How a line is stroked.
#[derive(Clone, Copy, PartialEq, Debug)]
pub(crate) enum Dash {
    Solid,
    Dashed,
}

/// Draws a solid polyline given in backend pixels onto `area`, with consecutive repeated
/// pixels merged. On the bitmap backend the line is also cut where it turns by more than 90°:
/// plotters-backend 0.3.7 rasterises a wide line as a polygon whose inner corner at a sharp
/// turn is the intersection of the two offset edges, which for an almost reversing zigzag
/// (fast ripple on a zoomed axis) lies far outside the plot, and caps only the outer corner.
/// SVG viewers join lines themselves, so SVG paths are kept whole.
pub(crate) fn polyline<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    pixels: impl Iterator<Item = (i32, i32)>,
    shape: ShapeStyle,
) -> Result<(), String> {
    let (bx, by) = area.get_base_pixel();
    let mut pts: Vec<(i32, i32)> = pixels.map(|(x, y)| (x - bx, y - by)).collect();
    pts.dedup();
    if pts.is_empty() {
        return Ok(());
    }
    let bitmap = std::any::type_name::<DB>().contains("BitMapBackend");
    let mut start = 0;
    for k in 1..pts.len().saturating_sub(1) {
        let (a, b, c) = (pts[k - 1], pts[k], pts[k + 1]);
        let dot = i64::from(b.0 - a.0) * i64::from(c.0 - b.0) + i64::from(b.1 - a.1) * i64::from(c.1 - b.1);
        if bitmap && dot < 0 {
            area.draw(&PathElement::new(pts[start..=k].to_vec(), shape)).map_err(|e| e.to_string())?;
            start = k;
        }
    }
    area.draw(&PathElement::new(pts[start..].to_vec(), shape)).map_err(|e| e.to_string())
}

const LEGEND_FONT: f64 = 15.0;
const LEGEND_ROW: i32 = 24;
const SWATCH: i32 = 26;

/// What a legend entry's swatch looks like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Swatch {
    /// A line, solid or dashed.
    Line(Dash),
    /// A line through a filled dot.
    LineDot,
    /// A dot, filled or hollow.
    Dot { filled: bool },
    /// A dot inside a black ring.
    Ring,
    /// A filled square marker.
    Square,
    /// A filled block (a shaded band).
    Block,
}

/// One entry of a legend strip.
#[derive(Clone, Debug)]
pub(crate) struct LegendEntry {
    pub(crate) label: String,
    pub(crate) colour: Rgb,
    pub(crate) swatch: Swatch,
}

/// Draws a legend in rows under the title and returns the area left for the panels. A legend
/// outside the panels never hides data; rows wrap, so 16 entries and more stay readable.
pub(crate) fn legend_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
) -> Result<DrawingArea<DB, Shift>, String> {
    if entries.is_empty() {
        return Ok(area.clone());
    }
    let style = font(LEGEND_FONT);
    let (width, _) = area.dim_in_pixel();
    let max_row = i32::try_from(width).unwrap_or(i32::MAX).saturating_sub(60);
    // Greedy rows of (entry, width).
    let mut rows: Vec<Vec<(usize, i32)>> = vec![Vec::new()];
    let mut row_w = 0;
    for (k, e) in entries.iter().enumerate() {
        let (tw, _) = area.estimate_text_size(&e.label, &style).map_err(|e| e.to_string())?;
        let w = SWATCH + 8 + i32::try_from(tw).unwrap_or(0) + 28;
        if row_w + w > max_row && !rows.last().is_some_and(Vec::is_empty) {
            rows.push(Vec::new());
            row_w = 0;
        }
        row_w += w;
        if let Some(r) = rows.last_mut() {
            r.push((k, w));
        }
    }
    let height = LEGEND_ROW * i32::try_from(rows.len()).unwrap_or(1) + 6;
    let (strip, rest) = area.split_vertically(height);
    for (r, row) in rows.iter().enumerate() {
        let total: i32 = row.iter().map(|e| e.1).sum();
        let mut x = (i32::try_from(width).unwrap_or(0) - total) / 2;
        let y = LEGEND_ROW * i32::try_from(r).unwrap_or(0) + LEGEND_ROW / 2 + 2;
        for &(k, w) in row {
            let e = &entries[k];
            let colour = rgb(e.colour);
            let shape = ShapeStyle::from(colour).stroke_width(LINE_WIDTH + 1);
            let mid = x + SWATCH / 2;
            let drawn = match e.swatch {
                Swatch::Line(Dash::Solid) => strip.draw(&PathElement::new(vec![(x, y), (x + SWATCH, y)], shape)),
                Swatch::Line(Dash::Dashed) => strip
                    .draw(&PathElement::new(vec![(x, y), (x + 10, y)], shape))
                    .and_then(|()| strip.draw(&PathElement::new(vec![(x + 16, y), (x + SWATCH, y)], shape))),
                Swatch::LineDot => strip
                    .draw(&PathElement::new(vec![(x, y), (x + SWATCH, y)], shape))
                    .and_then(|()| strip.draw(&Circle::new((mid, y), 5, colour.filled()))),
                Swatch::Dot { filled: true } => strip.draw(&Circle::new((mid, y), 5, colour.filled())),
                Swatch::Dot { filled: false } => strip.draw(&Circle::new((mid, y), 5, colour.stroke_width(2))),
                Swatch::Square => strip.draw(&Rectangle::new([(mid - 5, y - 5), (mid + 5, y + 5)], colour.filled())),
                Swatch::Block => strip.draw(&Rectangle::new([(x, y - 7), (x + SWATCH, y + 7)], colour.filled())),
                Swatch::Ring => strip
                    .draw(&Circle::new((mid, y), 5, colour.filled()))
                    .and_then(|()| strip.draw(&Circle::new((mid, y), 9, BLACK.stroke_width(2)))),
            };
            drawn.map_err(|e| e.to_string())?;
            let text = Text::new(e.label.as_str(), (x + SWATCH + 8, y), style.pos(Pos::new(HPos::Left, VPos::Center)));
            strip.draw(&text).map_err(|e| e.to_string())?;
            x += w;
        }
    }
    Ok(rest)
}

// ---------------------------------------------------------------------------------------------
// Axes

/// A chart on `area` with the crate's margins and label areas, and `caption` above it (if any).
pub(crate) fn chart_builder<'a, 'b, DB: DrawingBackend>(area: &'a DrawingArea<DB, Shift>, caption: &str) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.margin(10).margin_right(24).x_label_area_size(46).y_label_area_size(86);
    if !caption.is_empty() {
        b.caption(caption, font(14.0));
    }
    b
}

/// Pixel size of the plotting area a chart on `area` gets.
pub(crate) fn plot_size<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, caption: &str) -> Result<(u32, u32), String> {
    let chart = chart_builder(area, caption).build_cartesian_2d(0.0..1.0, 0.0..1.0).map_err(|e| e.to_string())?;
    Ok(chart.plotting_area().dim_in_pixel())
}

/// Widens one range so both axes have the same units per pixel, keeping both centred.
pub(crate) fn equalise(x: &mut Range<f64>, y: &mut Range<f64>, pw: u32, ph: u32) {
    let (pw, ph) = (f64::from(pw.max(1)), f64::from(ph.max(1)));
    let scale = ((x.end - x.start) / pw).max((y.end - y.start) / ph);
    let widen = |r: &mut Range<f64>, px: f64| {
        let mid = 0.5 * (r.start + r.end);
        *r = mid - 0.5 * scale * px..mid + 0.5 * scale * px;
    };
    widen(x, pw);
    widen(y, ph);
}

/// A non-empty finite range around the data: 5 % padding when `pad`, a unit-ish range when
/// there is no data or a single value.
pub(crate) fn padded(b: Option<(f64, f64)>, pad: bool) -> Range<f64> {
    let (lo, hi) = b.unwrap_or((0.0, 1.0));
    let span = hi - lo;
    if !span.is_finite() || span <= 1e-12 * hi.abs().max(lo.abs()) {
        let d = (0.1 * hi.abs()).max(1e-3);
        return lo - d..hi + d;
    }
    let p = if pad { 0.05 * span } else { 0.0 };
    lo - p..hi + p
}

/// Tick labels with as many decimals as the range needs; powers of ten (`2×10⁻⁶`, `10⁻³`)
/// on log axes and for tiny or huge values.
pub(crate) fn tick_formatter(lo: f64, hi: f64, log: bool) -> impl Fn(&f64) -> String {
    let span = (hi - lo).abs();
    let big = lo.abs().max(hi.abs());
    move |v: &f64| {
        let v = *v;
        // A tick at zero computed as lo + k·step lands a rounding error off it (1.4×10⁻²⁰).
        if v == 0.0 || !v.is_finite() || (!log && v.abs() < 1e-9 * span) {
            return "0".into();
        }
        if log || big >= 1e5 || span < 1e-3 {
            return power_of_ten(v);
        }
        let decimals = (-(span / 5.0).log10().floor()).clamp(0.0, 6.0) as usize;
        let s = format!("{v:.decimals$}");
        if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
            "0".into()
        } else {
            s
        }
    }
}

/// `m×10ᵉ` with a one-decimal mantissa, `10ᵉ` when the mantissa is 1.
fn power_of_ten(v: f64) -> String {
    let s = format!("{v:.1e}");
    let Some((mantissa, exp)) = s.split_once('e') else { return s };
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let sup: String = exp
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => d.to_digit(10).map_or(d, |d| SUP[d as usize]),
        })
        .collect();
    let mantissa = mantissa.trim_end_matches(".0");
    match mantissa {
        "1" => format!("10{sup}"),
        "-1" => format!("−10{sup}"),
        m => format!("{}×10{sup}", m.replace('-', "−")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equalised_ranges_have_equal_scale_and_contain_the_data() {
        let (mut x, mut y) = (0.0..10.0, -1.0..1.0);
        equalise(&mut x, &mut y, 800, 600);
        let sx = (x.end - x.start) / 800.0;
        let sy = (y.end - y.start) / 600.0;
        assert!((sx - sy).abs() < 1e-12);
        assert!(x.start <= 0.0 && x.end >= 10.0 && y.start <= -1.0 && y.end >= 1.0);
    }

    #[test]
    fn degenerate_ranges_are_widened() {
        for b in [None, Some((0.0, 0.0)), Some((5.0, 5.0)), Some((-1e300, 1e300))] {
            let r = padded(b, true);
            assert!(r.start.is_finite() && r.end.is_finite() && r.end > r.start, "{b:?} -> {r:?}");
        }
    }

    #[test]
    fn tick_labels() {
        let f = tick_formatter(0.0, 10.0, false);
        assert_eq!(f(&2.0), "2");
        let f = tick_formatter(-0.05, 0.05, false);
        assert_eq!(f(&0.02), "0.02");
        let f = tick_formatter(0.0, 1e-5, false);
        assert_eq!(f(&5e-6), "5×10⁻⁶");
        assert_eq!(f(&-2.5e-6), "−2.5×10⁻⁶");
        let f = tick_formatter(1e-6, 1.0, true);
        assert_eq!(f(&1e-4), "10⁻⁴");
        assert_eq!(f(&1.0), "10⁰");
        assert_eq!(f(&0.0), "0");
        let f = tick_formatter(0.0, 1e6, false);
        assert_eq!(f(&2e5), "2×10⁵");
        let f = tick_formatter(-1.5e-4, 1.5e-4, false);
        assert_eq!(f(&1.4e-20), "0");
        assert_eq!(f(&5e-5), "5×10⁻⁵");
    }

    #[test]
    fn numbers_for_tables_never_round_to_zero() {
        for (v, want) in [
            (1.9e-7, "1.90e-7"),
            (-2.0e-6, "-2.00e-6"),
            (9.996e-4, "1.00e-3"),
            (1e-3, "0.001000"),
            (0.0236, "0.02360"),
            (9.9996, "10.00"),
            (12.345, "12.35"),
            (99999.0, "99999"),
            (123456.0, "1.23e5"),
            (0.0, "0"),
            (f64::NAN, "n/a"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(format_number(v), want, "{v}");
        }
        // Any non-zero value keeps at least three significant digits.
        for k in -12..8 {
            let v = 1.2345 * 10f64.powi(k);
            let s = format_number(v);
            let back: f64 = s.parse().unwrap();
            assert!((back - v).abs() <= 0.005 * v, "{v} -> {s}");
        }
    }
}
