//! Forest plots of the verdicts: one row per paired comparison (opponent × scenario), the mean
//! difference `subject − opponent` with its interval, the practical margin as a shaded band
//! around zero, each row coloured and labelled by its outcome, the claim's outcome in the
//! title — the way non-inferiority and superiority trials are reported (CONSORT 2010 extension
//! for non-inferiority and equivalence trials, Piaggio et al., JAMA 2012, Fig. 1).
//!
//! The SVG carries the plotted numbers in a `<metadata id="wmr-forest">` block, one `<row>` per
//! comparison with its values (in the metric's unit, as the caller gave them) and the pixel
//! positions they were drawn at, so a test can check the drawing against `verdicts.json`.

use crate::figures::{Figure, FigureKind};
use crate::plot::{esc, font, legend_strip, printable, rgb, write_pair, Drawing, LegendEntry, Swatch};
use crate::study::{Comparison, Verdict};
use crate::style::{self, Rgb};
use crate::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::cell::RefCell;
use std::fmt::Write as _;
use std::fs;
use std::path::Path;
use wmr_sim::stats::{Claim, Outcome};

/// How the metric is shown on a forest plot's axis.
#[derive(Clone, Debug, PartialEq)]
pub struct ForestOptions {
    /// Factor from the comparisons' unit to the axis' unit (1000: metres drawn as millimetres).
    pub scale: f64,
    /// The axis' unit, e.g. `mm`.
    pub unit: String,
    /// The metric, e.g. `RMS position error after the transient`.
    pub quantity: String,
}

impl Default for ForestOptions {
    /// The study's headline metric, `pos_rms_after_transient_m`, drawn in millimetres.
    fn default() -> Self {
        Self { scale: 1e3, unit: "mm".into(), quantity: "RMS position error after the transient".into() }
    }
}

/// Draws the forest plot of `verdicts` into `dir` (created if needed) as `{stem}.svg` and
/// `{stem}.png`. One verdict: its rows, titled with its [`Verdict::title`] (or its claim) and
/// outcome. Several: one group per verdict, each headed by its title and outcome, on a common
/// axis. Within a verdict whose comparisons all have the same opponent, rows are labelled by
/// scenario; otherwise rows are grouped under a heading per scenario and labelled by opponent.
/// A comparison without an interval (fewer than two completed pairs) gets a row that says so.
/// `None` when no verdict has a comparison.
pub fn write_forest(dir: &Path, stem: &str, verdicts: &[&Verdict], options: &ForestOptions) -> Result<Option<Figure>, ReportError> {
    let Some(spec) = ForestSpec::new(verdicts, options) else { return Ok(None) };
    fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir { path: dir.to_path_buf(), source })?;
    let (svg, png) = write_pair(dir, &wmr_sim::io::sanitize(stem), &spec)?;
    Ok(Some(Figure { kind: FigureKind::Forest, svg, png, title: spec.title, series: spec.subjects, notes: spec.notes }))
}

/// The opponent of every comparison of `v`, when they all have the same one.
fn single_opponent(v: &Verdict) -> Option<&str> {
    let first = &v.comparisons.first()?.opponent;
    v.comparisons.iter().all(|c| c.opponent == *first).then_some(first.as_str())
}

/// The colour of an outcome on a forest plot and in the report (Okabe–Ito: bluish green,
/// vermillion, blue — told apart with every common colour-vision deficiency, and by marker
/// shape and text as well).
pub fn outcome_colour(o: Outcome) -> Rgb {
    match o {
        Outcome::Reproduced => Rgb(0x00, 0x9e, 0x73),
        Outcome::Refuted => Rgb(0xd5, 0x5e, 0x00),
        _ => Rgb(0x00, 0x72, 0xb2),
    }
}

const WIDTH: u32 = 760;
const TITLE: u32 = 44;
const ROW: u32 = 25;
const AXIS: u32 = 78;
const LEGEND: u32 = 30;
const BAND: Rgb = Rgb(0xdd, 0xdd, 0xdd);

/// One line of the plot, top to bottom.
enum Line {
    /// A verdict's heading (only when several verdicts share the plot).
    Claim { text: String, outcome: Outcome },
    /// A scenario's heading inside a verdict.
    Scenario(String),
    /// A comparison (boxed: a row is much larger than a heading).
    Row(Box<Row>),
}

struct Row {
    group: String,
    label: String,
    c: Comparison,
}

/// Where a row was drawn (backend pixels), for the SVG's metadata.
#[derive(Clone, Copy, Default)]
struct Drawn {
    y: i32,
    diff: i32,
    low: i32,
    high: i32,
    margin_low: i32,
    margin_high: i32,
}

struct ForestSpec {
    title: String,
    /// The verdicts' subjects, in order of first appearance.
    subjects: Vec<String>,
    /// The second title line of a one-verdict plot: who against whom, and the outcome.
    subtitle: Option<(String, Outcome)>,
    x_desc: String,
    scale: f64,
    lines: Vec<Line>,
    legend: Vec<LegendEntry>,
    notes: Vec<String>,
    label_width: u32,
    drawn: RefCell<Vec<Drawn>>,
}

impl ForestSpec {
    fn new(verdicts: &[&Verdict], options: &ForestOptions) -> Option<ForestSpec> {
        let verdicts: Vec<&&Verdict> = verdicts.iter().filter(|v| !v.comparisons.is_empty()).collect();
        if verdicts.is_empty() {
            return None;
        }
        let heading = |v: &Verdict| printable(v.heading(), 90);
        let mut lines = Vec::new();
        for v in &verdicts {
            if verdicts.len() > 1 {
                lines.push(Line::Claim { text: heading(v), outcome: v.outcome });
            }
            let one_opponent = single_opponent(v).is_some();
            let mut scenario: Option<&str> = None;
            for c in &v.comparisons {
                let label = if one_opponent {
                    printable(&c.scenario, 48)
                } else {
                    if scenario != Some(c.scenario.as_str()) {
                        lines.push(Line::Scenario(printable(&c.scenario, 60)));
                        scenario = Some(&c.scenario);
                    }
                    format!("vs {}", printable(style::label(&c.opponent), 44))
                };
                lines.push(Line::Row(Box::new(Row { group: v.id.clone(), label, c: c.clone() })));
            }
        }
        let mut subjects: Vec<String> = Vec::new();
        for c in verdicts.iter().flat_map(|v| &v.comparisons) {
            if !subjects.contains(&c.subject) {
                subjects.push(c.subject.clone());
            }
        }
        let subject = if let [one] = &subjects[..] { style::label(one).to_string() } else { "subject".into() };
        let (title, subtitle) = if let [v] = verdicts[..] {
            let opp = single_opponent(v).map_or_else(|| "each opponent".to_string(), |o| style::label(o).to_string());
            (heading(v), Some((format!("{subject} − {opp}: {}", v.outcome.label()), v.outcome)))
        } else {
            ("The claims at a glance: paired differences against the margin".to_string(), None)
        };
        let x_desc = format!("{subject} − opponent: {} [{}]", printable(&options.quantity, 60), printable(&options.unit, 12));
        let mut legend: Vec<LegendEntry> = [Outcome::Reproduced, Outcome::Refuted, Outcome::Inconclusive]
            .into_iter()
            .map(|o| LegendEntry { label: o.label().into(), colour: outcome_colour(o), swatch: marker_swatch(o) })
            .collect();
        legend.push(LegendEntry { label: "±margin".into(), colour: BAND, swatch: Swatch::Block });
        let conf: Vec<f64> = {
            let mut c: Vec<f64> = Vec::new();
            for x in verdicts.iter().flat_map(|v| &v.comparisons).map(|c| c.confidence) {
                if x.is_finite() && !c.iter().any(|y| (y - x).abs() < 1e-12) {
                    c.push(x);
                }
            }
            c
        };
        let conf_text = conf.iter().map(|c| format!("{} %", crate::plot::format_number(100.0 * c))).collect::<Vec<_>>().join(", ");
        let mut notes =
            vec![format!("Intervals at {conf_text} confidence (Bonferroni over each claim's comparisons); negative: {subject} better")];
        let no_interval = verdicts.iter().flat_map(|v| &v.comparisons).filter(|c| !(c.ci_low.is_finite() && c.ci_high.is_finite())).count();
        if no_interval > 0 {
            notes.push(format!("{no_interval} comparison(s) without an interval (fewer than two completed pairs)"));
        }
        let by_failures = verdicts.iter().flat_map(|v| &v.comparisons).filter(|c| c.by_failures).count();
        if by_failures > 0 {
            notes.push(format!("{by_failures} comparison(s) decided by failed runs, not by the interval"));
        }
        let label_width = {
            // An estimate without a backend: 9 px a character at 16 px (DejaVu Sans averages
            // about 0.56 em), capped.
            let chars = lines
                .iter()
                .map(|l| match l {
                    Line::Row(r) => r.label.chars().count() + 2,
                    Line::Scenario(s) => s.chars().count(),
                    Line::Claim { .. } => 0,
                })
                .max()
                .unwrap_or(10);
            (chars as f64 * 9.0).clamp(90.0, 300.0) as u32
        };
        Some(ForestSpec {
            title: printable(&title, 140),
            subtitle,
            subjects,
            x_desc,
            scale: options.scale,
            lines,
            legend,
            notes,
            label_width,
            drawn: RefCell::new(Vec::new()),
        })
    }

    fn rows(&self) -> impl Iterator<Item = &Row> {
        self.lines.iter().filter_map(|l| match l {
            Line::Row(r) => Some(&**r),
            _ => None,
        })
    }

    /// The x range: every finite interval end, every margin and zero, padded by 6 %.
    fn x_range(&self) -> (f64, f64) {
        let s = self.scale;
        let values = self.rows().flat_map(|r| [r.c.ci_low * s, r.c.ci_high * s, r.c.diff_mean * s, -r.c.margin * s, r.c.margin * s]);
        let (lo, hi) = crate::data::bounds(values.chain([0.0])).unwrap_or((-1.0, 1.0));
        let pad = 0.06 * (hi - lo).max(1e-9);
        (lo - pad, hi + pad)
    }
}

fn marker_swatch(o: Outcome) -> Swatch {
    match o {
        Outcome::Reproduced => Swatch::Dot { filled: true },
        Outcome::Refuted => Swatch::Square,
        _ => Swatch::Dot { filled: false },
    }
}

impl Drawing for ForestSpec {
    fn size(&self) -> (u32, u32) {
        let title = if self.subtitle.is_some() { TITLE + 22 } else { TITLE };
        (WIDTH, title + LEGEND + ROW * self.lines.len() as u32 + AXIS)
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let size = if self.title.chars().count() > 72 { 16.0 } else { 18.0 };
        let body = root.titled(&self.title, font(size)).map_err(err)?;
        let body = match &self.subtitle {
            Some((text, outcome)) => {
                let colour = rgb(outcome_colour(*outcome));
                body.titled(text, font(16.0).color(&colour)).map_err(err)?
            }
            None => body,
        };
        let body = legend_strip(&body, &self.legend)?;
        let n = self.lines.len();
        let (lo, hi) = self.x_range();
        let mut builder = ChartBuilder::on(&body);
        builder.margin(8).margin_right(128).x_label_area_size(AXIS as i32 - 24).y_label_area_size(self.label_width as i32 + 18);
        let mut chart = builder.build_cartesian_2d(lo..hi, 0.0..n as f64).map_err(err)?;
        let fmt = crate::plot::tick_formatter(lo, hi, false);
        let none = |_: &f64| String::new();
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc(self.x_desc.as_str())
            .x_label_formatter(&fmt)
            .y_label_formatter(&none)
            .y_labels(0)
            .label_style(font(15.0))
            .axis_desc_style(font(14.0))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(WHITE)
            .x_labels(8)
            .draw()
            .map_err(err)?;
        let s = self.scale;
        let y_of = |k: usize| (n - 1 - k) as f64 + 0.5;
        let mut drawn = Vec::new();
        // Bands first, then the zero line, then the intervals, so nothing hides an interval.
        for (k, line) in self.lines.iter().enumerate() {
            if let Line::Row(r) = line {
                let (y, m) = (y_of(k), r.c.margin * s);
                if m.is_finite() && m > 0.0 {
                    chart.draw_series([Rectangle::new([(-m, y - 0.5), (m, y + 0.5)], rgb(BAND).filled())]).map_err(err)?;
                }
            }
        }
        chart.draw_series([PathElement::new(vec![(0.0, 0.0), (0.0, n as f64)], BLACK.stroke_width(1))]).map_err(err)?;
        let left = font(16.0).pos(Pos::new(HPos::Right, VPos::Center));
        let right = font(15.0).pos(Pos::new(HPos::Left, VPos::Center));
        for (k, line) in self.lines.iter().enumerate() {
            let y = y_of(k);
            match line {
                Line::Claim { text, outcome } => {
                    let colour = rgb(outcome_colour(*outcome));
                    let style = font(16.0).color(&colour).pos(Pos::new(HPos::Left, VPos::Center));
                    let at = EmptyElement::at((lo, y))
                        + Text::new(format!("{text} — {}", outcome.label()), (-(self.label_width as i32) - 12, 0), style);
                    chart.draw_series([at]).map_err(err)?;
                }
                Line::Scenario(text) => {
                    let style = font(15.0).color(&RGBColor(0x44, 0x44, 0x44)).pos(Pos::new(HPos::Left, VPos::Center));
                    chart
                        .draw_series([EmptyElement::at((lo, y)) + Text::new(text.clone(), (-(self.label_width as i32) - 4, 0), style)])
                        .map_err(err)?;
                }
                Line::Row(r) => {
                    let c = &r.c;
                    let colour = rgb(outcome_colour(c.outcome));
                    let (dl, dh, dm) = (c.ci_low * s, c.ci_high * s, c.diff_mean * s);
                    chart.draw_series([EmptyElement::at((lo, y)) + Text::new(r.label.clone(), (-8, 0), left.clone())]).map_err(err)?;
                    let mut word = c.outcome.label().to_string();
                    if c.by_failures {
                        word.push_str(", by failures");
                    }
                    if dl.is_finite() && dh.is_finite() {
                        let h = 0.1;
                        chart.draw_series([Rectangle::new([(dl, y - h), (dh, y + h)], colour.filled())]).map_err(err)?;
                        let cap = |x: f64| PathElement::new(vec![(x, y - 0.28), (x, y + 0.28)], colour.stroke_width(2));
                        chart.draw_series([cap(dl), cap(dh)]).map_err(err)?;
                    } else {
                        word.push_str(" (no interval)");
                    }
                    if dm.is_finite() {
                        let at = EmptyElement::at((dm, y));
                        match c.outcome {
                            Outcome::Reproduced => chart.draw_series([at + Circle::new((0, 0), 6, colour.filled())]),
                            Outcome::Refuted => chart.draw_series([at + Rectangle::new([(-6, -6), (6, 6)], colour.filled())]),
                            _ => chart.draw_series([at
                                + Circle::new((0, 0), 6, WHITE.filled())
                                + Circle::new((0, 0), 6, colour.stroke_width(2))]),
                        }
                        .map_err(err)?;
                    }
                    chart.draw_series([EmptyElement::at((hi, y)) + Text::new(word, (10, 0), right.clone())]).map_err(err)?;
                    let px = |x: f64| if x.is_finite() { chart.backend_coord(&(x, y)).0 } else { i32::MIN };
                    let m = c.margin * s;
                    drawn.push(Drawn {
                        y: chart.backend_coord(&(0.0, y)).1,
                        diff: px(dm),
                        low: px(dl),
                        high: px(dh),
                        margin_low: px(-m),
                        margin_high: px(m),
                    });
                }
            }
        }
        *self.drawn.borrow_mut() = drawn;
        Ok(())
    }

    fn compact_png(&self) -> bool {
        true
    }

    fn svg_metadata(&self) -> Option<String> {
        let drawn = self.drawn.borrow();
        let mut m = String::from("<metadata id=\"wmr-forest\">");
        let _ = write!(m, "<axis scale=\"{}\"/>", self.scale);
        for (r, d) in self.rows().zip(drawn.iter()) {
            let c = &r.c;
            let claim = match c.claim {
                Claim::NotHigher => "not_higher",
                _ => "lower",
            };
            let _ = write!(
                m,
                "<row group=\"{}\" scenario=\"{}\" subject=\"{}\" opponent=\"{}\" claim=\"{claim}\" outcome=\"{}\" \
                 diff=\"{}\" low=\"{}\" high=\"{}\" margin=\"{}\" y=\"{}\" x-diff=\"{}\" x-low=\"{}\" x-high=\"{}\" \
                 x-margin-low=\"{}\" x-margin-high=\"{}\"/>",
                esc(&r.group),
                esc(&c.scenario),
                esc(&c.subject),
                esc(&c.opponent),
                c.outcome.label(),
                c.diff_mean,
                c.ci_low,
                c.ci_high,
                c.margin,
                d.y,
                d.diff,
                d.low,
                d.high,
                d.margin_low,
                d.margin_high
            );
        }
        m.push_str("</metadata>");
        Some(m)
    }
}
