//! The population study's parts of the report: verdicts with three outcomes and their paired
//! comparisons, box plots of metrics across replicates, and the accuracy-against-effort (Pareto)
//! figure. The caller (`wmr compare`) computes every number; this module only draws and shows.

use crate::plot::{chart_builder, font, legend_strip, padded, printable, rgb, tick_formatter, write_pair, Dash};
use crate::plot::{polyline, Drawing, LegendEntry, Swatch};
use crate::style::{self, Rgb};
use crate::{file_stem, Figure, FigureKind, ReportError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fs;
use std::path::Path;

/// What a comparison asserts of `subject − opponent`: superiority (lower by more than the
/// margin) or non-inferiority (not higher by more than the margin).
pub use wmr_sim::stats::Claim;
/// The outcome of a claim or of one comparison, decided by the caller from a paired confidence
/// interval and a practical-significance margin ([`wmr_sim::stats::decide`]).
pub use wmr_sim::stats::Outcome;

/// One paired comparison behind a verdict: `subject − opponent` of a metric over the same
/// replicates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// The controller the claim is about (e.g. `nn`).
    pub subject: String,
    /// The controller it is compared with.
    pub opponent: String,
    /// What is asserted of `subject − opponent` (it sets which edge of the margin decides).
    pub claim: Claim,
    /// Mean of the subject's metric over the replicates.
    pub subject_mean: f64,
    /// Mean of the opponent's metric.
    pub opponent_mean: f64,
    /// Mean of the paired differences `subject − opponent`.
    pub diff_mean: f64,
    /// Lower bound of the confidence interval of the mean difference.
    pub ci_low: f64,
    /// Upper bound.
    pub ci_high: f64,
    /// Confidence level of the interval, e.g. 0.95 (or higher after a multiplicity correction).
    pub confidence: f64,
    /// Practical-significance margin (same unit as the metric).
    pub margin: f64,
    /// Number of replicate pairs both completed (those the interval is over).
    pub n: usize,
    /// Replicates of the comparison.
    pub replicates: usize,
    /// Replicates the subject completed (the others failed, or their scenario was invalid).
    pub subject_completed: usize,
    /// Replicates the opponent completed.
    pub opponent_completed: usize,
    /// Whether the failed runs decided the outcome (one controller failed in more replicates
    /// than the other by more than the study's share), not the interval.
    pub by_failures: bool,
    /// The comparison's outcome.
    pub outcome: Outcome,
    /// What happens at matched control effort (plain text; empty when not assessed).
    pub matched_effort: String,
}

/// A claim of the seed paper, its outcome and the numbers behind it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Verdict {
    /// Short identifier (`claim_1`, …): the forest plot's file is `forest_{id}` and the
    /// report's anchors use it.
    pub id: String,
    /// A short title for the report's first screen and the forest plot (the claim in full when
    /// empty).
    pub title: String,
    /// The claim.
    pub claim: String,
    /// Its outcome.
    pub outcome: Outcome,
    /// One paragraph with the deciding numbers (plain text).
    pub evidence: String,
    /// What is particular to this claim's setup: who is compared with whom, and where (plain
    /// text).
    pub setup: String,
    /// The scope the claim shares with others drawn from the same population (plain text;
    /// the report states each distinct scope once, in its Setup section).
    pub scope: String,
    /// The paired comparisons it rests on.
    pub comparisons: Vec<Comparison>,
    /// Its forest plot ([`crate::write_forest`]), shown on the report's first screen.
    pub forest: Option<Figure>,
}

impl Verdict {
    /// The name to show for it: its short [`title`](Self::title), or the claim in full when
    /// there is none.
    pub fn heading(&self) -> &str {
        if self.title.is_empty() {
            &self.claim
        } else {
            &self.title
        }
    }
}

/// One metric across the replicates of a scenario, per controller (for box plots).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MetricSamples {
    /// Axis label with unit, e.g. `RMS position error after the transient [m]`.
    pub label: String,
    /// Draw the value axis logarithmically (values spanning decades).
    pub log_scale: bool,
    /// `(controller, values over the replicates)`, in legend order; non-finite values are
    /// left out.
    pub groups: Vec<(String, Vec<f64>)>,
}

/// One point of a gain sweep: a controller's mean effort and error at one gain scale.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParetoPoint {
    /// Control effort ∫‖τ‖² dt, N²m²s (mean over the replicates swept).
    pub effort: f64,
    /// Tracking error (the study's headline metric), m (mean over the replicates swept).
    pub error: f64,
    /// The factor the controller's gains were scaled by (1 = default gains).
    pub gain_scale: f64,
}

/// A controller's gain sweep.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Front {
    /// Controller name (colour and label as everywhere).
    pub controller: String,
    /// Every swept point, in order of gain scale.
    pub points: Vec<ParetoPoint>,
}

/// One scenario's panel of the Pareto figure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParetoPanel {
    /// Scenario name.
    pub scenario: String,
    /// One front per controller family.
    pub fronts: Vec<Front>,
    /// The common effort budget at which errors are compared (a vertical line), if any.
    pub budget: Option<f64>,
    /// The error axis' label with unit; empty: `tracking error [m]`.
    pub error_label: String,
}

/// Box plots of a scenario's metrics across replicates, one panel per metric, written as
/// `{stem}_boxplots.svg` / `.png` (`stem` = the sanitised scenario name, [`file_stem`] with
/// [`FigureKind::BoxPlots`]). Boxes are horizontal, one row per controller in the given order,
/// labelled with [`style::label`] and drawn in the controller's colour; the statistics are
/// those of [`BoxStats`]. Non-finite values are left out; on a log axis values ≤ 0 are too, and
/// the figure's notes say how many. A panel with no value left is skipped; `None` when no
/// panel is left. The directory is created if needed.
pub fn write_boxplots(dir: &Path, scenario: &str, metrics: &[MetricSamples]) -> Result<Option<Figure>, ReportError> {
    let title = format!("{} — {}", printable(scenario, 80), FigureKind::BoxPlots.title());
    let Some(spec) = BoxSpec::new(title, metrics) else { return Ok(None) };
    fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir { path: dir.to_path_buf(), source })?;
    let (svg, png) = write_pair(dir, &file_stem(scenario, FigureKind::BoxPlots), &spec)?;
    let series = spec.controllers();
    let notes = spec.panels.iter().flat_map(|p| p.notes.iter().cloned()).collect();
    Ok(Some(Figure { kind: FigureKind::BoxPlots, svg, png, title: spec.title, series, notes }))
}

/// Error against effort for every controller family, one panel per scenario, written as
/// `pareto.svg` / `.png`. Log–log axes; each front's points (those with finite, positive
/// effort and error; the notes count the others) are joined in order of gain scale, filled
/// when Pareto-optimal within the front ([`pareto_optimal`]), hollow when dominated, ringed at
/// gain scale 1; the budget is a dashed vertical line labelled `budget`. A panel with no point
/// is skipped; `None` when no panel is left. The directory is created if needed.
pub fn write_pareto(dir: &Path, panels: &[ParetoPanel]) -> Result<Option<Figure>, ReportError> {
    let Some(spec) = ParetoSpec::new(panels) else { return Ok(None) };
    fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir { path: dir.to_path_buf(), source })?;
    let (svg, png) = write_pair(dir, FigureKind::Pareto.slug(), &spec)?;
    let notes = spec.panels.iter().flat_map(|p| p.notes.iter().cloned()).collect();
    Ok(Some(Figure { kind: FigureKind::Pareto, svg, png, title: spec.title.clone(), series: spec.controllers.clone(), notes }))
}

// ---------------------------------------------------------------------------------------------
// Box plots

/// The statistics one box shows, of the finite values of a sample.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxStats {
    /// Number of values.
    pub n: usize,
    /// First quartile, median and third quartile: quantiles with linear interpolation between
    /// order statistics (Hyndman & Fan 1996, type 7: `x[h]` at `h = (n − 1) p`, as R's and
    /// NumPy's defaults).
    pub quartiles: [f64; 3],
    /// Whisker ends: the smallest and largest values within 1.5 × IQR of the box (Tukey 1977).
    pub whiskers: [f64; 2],
    /// Values beyond the whiskers.
    pub outliers: Vec<f64>,
    /// Arithmetic mean.
    pub mean: f64,
}

impl BoxStats {
    /// The statistics of the finite values of `values`; `None` when there are none.
    ///
    /// ```
    /// let b = wmr_report::BoxStats::of(&[1.0, 2.0, 3.0, 4.0, 100.0, f64::NAN]).unwrap();
    /// assert_eq!(b.n, 5);
    /// assert_eq!(b.quartiles, [2.0, 3.0, 4.0]);
    /// assert_eq!(b.whiskers, [1.0, 4.0]);
    /// assert_eq!(b.outliers, vec![100.0]);
    /// ```
    pub fn of(values: &[f64]) -> Option<BoxStats> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| wmr_sim::stats::quantile(&v, p);
        let quartiles = [q(0.25), q(0.5), q(0.75)];
        let iqr = quartiles[2] - quartiles[0];
        let (fence_lo, fence_hi) = (quartiles[0] - 1.5 * iqr, quartiles[2] + 1.5 * iqr);
        let inside = || v.iter().copied().filter(|x| (fence_lo..=fence_hi).contains(x));
        let whiskers = [inside().fold(f64::INFINITY, f64::min), inside().fold(f64::NEG_INFINITY, f64::max)];
        let outliers = v.iter().copied().filter(|x| !(fence_lo..=fence_hi).contains(x)).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        Some(BoxStats { n: v.len(), quartiles, whiskers, outliers, mean })
    }
}

struct BoxRow {
    controller: String,
    label: String,
    colour: Rgb,
    stats: BoxStats,
}

struct BoxPanel {
    label: String,
    log: bool,
    rows: Vec<BoxRow>,
    notes: Vec<String>,
}

struct BoxSpec {
    title: String,
    panels: Vec<BoxPanel>,
}

const BOX_WIDTH: u32 = 1100;
const BOX_ROW: u32 = 30;
const BOX_PANEL_EXTRA: u32 = 110;
const TITLE: u32 = 40;

impl BoxSpec {
    fn new(title: String, metrics: &[MetricSamples]) -> Option<BoxSpec> {
        let mut panels = Vec::new();
        for m in metrics {
            let colours = style::colours(m.groups.iter().map(|g| g.0.as_str()));
            let mut rows = Vec::new();
            let (mut dropped, mut empty) = (0usize, Vec::new());
            for ((controller, values), colour) in m.groups.iter().zip(colours) {
                let kept: Vec<f64> = values.iter().copied().filter(|v| v.is_finite() && (!m.log_scale || *v > 0.0)).collect();
                dropped += values.iter().filter(|v| v.is_finite() && m.log_scale && **v <= 0.0).count();
                match BoxStats::of(&kept) {
                    Some(stats) => {
                        rows.push(BoxRow { controller: controller.clone(), label: printable(style::label(controller), 40), colour, stats })
                    }
                    None => empty.push(printable(style::label(controller), 40)),
                }
            }
            if rows.is_empty() {
                continue;
            }
            let label = printable(&m.label, 120);
            let mut notes = Vec::new();
            if dropped > 0 {
                notes.push(format!("{label}: {dropped} value(s) ≤ 0 not shown on the log axis"));
            }
            if !empty.is_empty() {
                notes.push(format!("{label}: no finite value for {}", empty.join(", ")));
            }
            panels.push(BoxPanel { label, log: m.log_scale, rows, notes });
        }
        (!panels.is_empty()).then_some(BoxSpec { title, panels })
    }

    fn controllers(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for r in self.panels.iter().flat_map(|p| &p.rows) {
            if !out.contains(&r.controller) {
                out.push(r.controller.clone());
            }
        }
        out
    }

    fn panel_height(p: &BoxPanel) -> u32 {
        BOX_PANEL_EXTRA + BOX_ROW * p.rows.len() as u32 + if p.notes.is_empty() { 0 } else { 20 }
    }
}

impl Drawing for BoxSpec {
    fn size(&self) -> (u32, u32) {
        (BOX_WIDTH, TITLE + self.panels.iter().map(BoxSpec::panel_height).sum::<u32>())
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let mut area = root.titled(&self.title, font(22.0)).map_err(|e| e.to_string())?;
        for p in &self.panels {
            let (this, rest) = area.split_vertically(BoxSpec::panel_height(p));
            draw_box_panel(&this, p)?;
            area = rest;
        }
        Ok(())
    }
}

fn draw_box_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &BoxPanel) -> Result<(), String> {
    let values = || p.rows.iter().flat_map(|r| r.stats.whiskers.into_iter().chain(r.stats.outliers.iter().copied()).chain([r.stats.mean]));
    let (lo, hi) = crate::data::bounds(values()).unwrap_or((0.0, 1.0));
    let label_w = p.rows.iter().map(|r| area.estimate_text_size(&r.label, &font(14.0)).map(|s| s.0).unwrap_or(100)).max().unwrap_or(100);
    let caption = p.notes.join("; ");
    let n = p.rows.len();
    let y = -0.6..n as f64 - 0.4;
    let mut builder = chart_builder(area, &caption);
    builder.y_label_area_size(label_w + 24);
    if p.log {
        let (lo, hi) = if hi / lo < 4.0 { ((lo * hi).sqrt() / 2.0, (lo * hi).sqrt() * 2.0) } else { (lo / 1.3, hi * 1.3) };
        let chart = builder.build_cartesian_2d((lo..hi).log_scale(), y).map_err(|e| e.to_string())?;
        box_rows(chart, p, lo, tick_formatter(lo, hi, true))
    } else {
        let x = padded(Some((lo, hi)), true);
        let (a, b) = (x.start, x.end);
        let chart = builder.build_cartesian_2d(x, y).map_err(|e| e.to_string())?;
        box_rows(chart, p, a, tick_formatter(a, b, false))
    }
}

fn box_rows<DB, X>(
    mut chart: ChartContext<'_, DB, Cartesian2d<X, plotters::coord::types::RangedCoordf64>>,
    p: &BoxPanel,
    x_left: f64,
    x_fmt: impl Fn(&f64) -> String,
) -> Result<(), String>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let none = |_: &f64| String::new();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_desc(p.label.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&none)
        .label_style(font(14.0))
        .axis_desc_style(font(16.0))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(if p.log { WHITE } else { RGBColor(242, 242, 242) })
        .x_labels(10)
        .draw()
        .map_err(err)?;
    let n = p.rows.len();
    for (i, r) in p.rows.iter().enumerate() {
        let y = (n - 1 - i) as f64;
        let c = rgb(r.colour);
        let s = &r.stats;
        let [q1, med, q3] = s.quartiles;
        let h = 0.32;
        chart.draw_series([Rectangle::new([(q1, y - h), (q3, y + h)], c.mix(0.22).filled())]).map_err(err)?;
        chart.draw_series([Rectangle::new([(q1, y - h), (q3, y + h)], c.stroke_width(2))]).map_err(err)?;
        let line = |a: (f64, f64), b: (f64, f64), w: u32| PathElement::new(vec![a, b], c.stroke_width(w));
        chart
            .draw_series([
                line((med, y - h), (med, y + h), 4),
                line((s.whiskers[0], y), (q1, y), 2),
                line((q3, y), (s.whiskers[1], y), 2),
                line((s.whiskers[0], y - h / 2.0), (s.whiskers[0], y + h / 2.0), 2),
                line((s.whiskers[1], y - h / 2.0), (s.whiskers[1], y + h / 2.0), 2),
            ])
            .map_err(err)?;
        chart.draw_series(s.outliers.iter().map(|v| Circle::new((*v, y), 3, c.filled()))).map_err(err)?;
        chart.draw_series([Cross::new((s.mean, y), 5, BLACK.stroke_width(2))]).map_err(err)?;
        let style = font(14.0).pos(Pos::new(HPos::Right, VPos::Center));
        chart.draw_series([EmptyElement::at((x_left, y)) + Text::new(r.label.clone(), (-8, 0), style)]).map_err(err)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Pareto fronts

/// Which points of a front are Pareto-optimal: no other point has effort and error both no
/// larger and one of them smaller. Points with a non-finite coordinate are never optimal
/// and never dominate.
///
/// ```
/// use wmr_report::{pareto_optimal, ParetoPoint};
/// let p = |effort, error| ParetoPoint { effort, error, gain_scale: 1.0 };
/// assert_eq!(pareto_optimal(&[p(1.0, 3.0), p(2.0, 1.0), p(3.0, 2.0), p(1.0, 3.0)]), vec![true, true, false, true]);
/// ```
pub fn pareto_optimal(points: &[ParetoPoint]) -> Vec<bool> {
    let ok = |p: &ParetoPoint| p.effort.is_finite() && p.error.is_finite();
    points
        .iter()
        .map(|p| {
            ok(p)
                && !points.iter().any(|q| ok(q) && q.effort <= p.effort && q.error <= p.error && (q.effort < p.effort || q.error < p.error))
        })
        .collect()
}

struct FrontDraw {
    colour: Rgb,
    /// `(effort, error, optimal, default gains)`, in gain order.
    points: Vec<(f64, f64, bool, bool)>,
}

struct ParetoPanelDraw {
    caption: String,
    error_label: String,
    fronts: Vec<FrontDraw>,
    budget: Option<f64>,
    notes: Vec<String>,
}

struct ParetoSpec {
    title: String,
    controllers: Vec<String>,
    legend: Vec<LegendEntry>,
    panels: Vec<ParetoPanelDraw>,
}

const PARETO_PANEL: u32 = 430;
/// The effort axis' label (Σ‖τ‖²·Δt is the discrete form of ∫‖τ‖² dt; the embedded font has no ∫).
const EFFORT_DESC: &str = "control effort Σ‖τ‖²·Δt [N²·m²·s]";

impl ParetoSpec {
    fn new(panels: &[ParetoPanel]) -> Option<ParetoSpec> {
        let mut controllers: Vec<String> = Vec::new();
        let mut out = Vec::new();
        for p in panels {
            let colours = style::colours(p.fronts.iter().map(|f| f.controller.as_str()));
            let mut fronts = Vec::new();
            let mut dropped = 0;
            for (f, colour) in p.fronts.iter().zip(colours) {
                let mut pts: Vec<ParetoPoint> = f.points.clone();
                pts.sort_by(|a, b| a.gain_scale.total_cmp(&b.gain_scale));
                let valid = |q: &ParetoPoint| q.effort.is_finite() && q.error.is_finite() && q.effort > 0.0 && q.error > 0.0;
                dropped += pts.iter().filter(|q| !valid(q)).count();
                pts.retain(valid);
                if pts.is_empty() {
                    continue;
                }
                let optimal = pareto_optimal(&pts);
                let points = pts.iter().zip(optimal).map(|(q, o)| (q.effort, q.error, o, (q.gain_scale - 1.0).abs() < 1e-9)).collect();
                if !controllers.contains(&f.controller) {
                    controllers.push(f.controller.clone());
                }
                fronts.push(FrontDraw { colour, points });
            }
            if fronts.is_empty() {
                continue;
            }
            let caption = printable(&p.scenario, 80);
            let mut notes = Vec::new();
            if dropped > 0 {
                notes.push(format!("{caption}: {dropped} point(s) with a non-finite or non-positive effort or error not shown"));
            }
            let error_label = if p.error_label.is_empty() { "tracking error [m]".to_string() } else { printable(&p.error_label, 80) };
            let budget = p.budget.filter(|b| b.is_finite() && *b > 0.0);
            out.push(ParetoPanelDraw { caption, error_label, fronts, budget, notes });
        }
        if out.is_empty() {
            return None;
        }
        let colours = style::colours(controllers.iter().map(String::as_str));
        let grey = Rgb(0x44, 0x44, 0x44);
        let mut legend: Vec<LegendEntry> = controllers
            .iter()
            .zip(colours)
            .map(|(c, colour)| LegendEntry { label: printable(style::label(c), 60), colour, swatch: Swatch::LineDot })
            .collect();
        legend.push(LegendEntry { label: "Pareto-optimal in its sweep".into(), colour: grey, swatch: Swatch::Dot { filled: true } });
        legend.push(LegendEntry { label: "dominated".into(), colour: grey, swatch: Swatch::Dot { filled: false } });
        legend.push(LegendEntry { label: "default gains (×1)".into(), colour: grey, swatch: Swatch::Ring });
        if out.iter().any(|p| p.budget.is_some()) {
            legend.push(LegendEntry { label: "effort budget".into(), colour: grey, swatch: Swatch::Line(Dash::Dashed) });
        }
        Some(ParetoSpec { title: FigureKind::Pareto.title().to_string(), controllers, legend, panels: out })
    }
}

impl Drawing for ParetoSpec {
    fn size(&self) -> (u32, u32) {
        // Legend rows are estimated at 4 entries a row.
        let legend = 24 * self.legend.len().div_ceil(4) as u32 + 6;
        (BOX_WIDTH, TITLE + legend + PARETO_PANEL * self.panels.len() as u32)
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let body = root.titled(&self.title, font(22.0)).map_err(|e| e.to_string())?;
        let body = legend_strip(&body, &self.legend)?;
        for (p, area) in self.panels.iter().zip(body.split_evenly((self.panels.len(), 1))) {
            draw_pareto_panel(&area, p)?;
        }
        Ok(())
    }
}

fn draw_pareto_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &ParetoPanelDraw) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let pts = || p.fronts.iter().flat_map(|f| f.points.iter());
    let (x0, x1) = crate::data::bounds(pts().map(|q| q.0).chain(p.budget)).unwrap_or((1.0, 10.0));
    let (y0, y1) = crate::data::bounds(pts().map(|q| q.1)).unwrap_or((1.0, 10.0));
    // At least a factor 4 around the data, centred on their geometric mean.
    let widen = |a: f64, b: f64| {
        if b / a < 4.0 {
            let g = (a * b).sqrt();
            (g / 2.0, g * 2.0)
        } else {
            (a / 1.3, b * 1.3)
        }
    };
    let ((x0, x1), (y0, y1)) = (widen(x0, x1), widen(y0, y1));
    let caption = std::iter::once(format!("scenario: {}", p.caption)).chain(p.notes.iter().cloned()).collect::<Vec<_>>().join("; ");
    let mut chart = chart_builder(area, &caption).build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale()).map_err(err)?;
    let (xf, yf) = (tick_formatter(x0, x1, true), tick_formatter(y0, y1, true));
    chart
        .configure_mesh()
        .x_desc(EFFORT_DESC)
        .y_desc(p.error_label.as_str())
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .label_style(font(14.0))
        .axis_desc_style(font(16.0))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(WHITE)
        .draw()
        .map_err(err)?;
    if let Some(b) = p.budget {
        let grey = RGBColor(0x44, 0x44, 0x44);
        chart.draw_series(DashedLineSeries::new([(b, y0), (b, y1)], 8, 6, grey.stroke_width(2))).map_err(err)?;
        let style = font(14.0).color(&grey).pos(Pos::new(HPos::Left, VPos::Top));
        chart.draw_series([EmptyElement::at((b, y1)) + Text::new("budget", (5, 4), style)]).map_err(err)?;
    }
    for f in &p.fronts {
        let c = rgb(f.colour);
        polyline(area, f.points.iter().map(|q| chart.backend_coord(&(q.0, q.1))), c.stroke_width(2))?;
        for &(x, y, optimal, default) in &f.points {
            let dot = if optimal { Circle::new((x, y), 5, c.filled()) } else { Circle::new((x, y), 5, WHITE.filled()) };
            chart.draw_series([dot]).map_err(err)?;
            if !optimal {
                chart.draw_series([Circle::new((x, y), 5, c.stroke_width(2))]).map_err(err)?;
            }
            if default {
                chart.draw_series([Circle::new((x, y), 9, BLACK.stroke_width(2))]).map_err(err)?;
            }
        }
    }
    Ok(())
}
