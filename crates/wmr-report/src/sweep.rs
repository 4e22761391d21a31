//! The report of a parameter sweep: `report.html` beside a sweep's `runs.csv`
//! ([`write_sweep_report`]).
//!
//! Read from a complete runs file (`docs/sweeps.md`, "runs.csv") in two streaming passes — the
//! first finds the controllers, the replicates and each axis column's distinct values, the
//! second aggregates — so memory does not grow with the number of runs, except for the box
//! plots' values (at most [`MAX_BOX_VALUES`] per controller and metric: above that, every k-th
//! completed run is kept and the caption says so). The page has:
//!
//! - **Heat maps** for grid axes: the mean of [`HEAT_METRIC`] over the completed runs of each
//!   grid cell (over its samples, replicates and any further grid axes), one panel per
//!   controller, columns = the last swept grid axis, rows = the one before it (one row when only
//!   one grid axis is swept), values in file order (left to right, bottom to top). One colour
//!   scale ([`ColourScale`], [`viridis`]) for every panel, logarithmic when the cell means span
//!   a decade or more; cells with diverged or invalid runs say how many; a cell without a
//!   completed run is grey. Written as `figures/sweep_heatmap.svg` / `.png`.
//! - **Box plots** per controller of [`BOX_METRICS`] over every completed run, when the sweep
//!   has a random (Monte-Carlo) axis or more than one replicate a point ([`crate::write_boxplots`],
//!   `figures/sweep_boxplots.svg` / `.png`; the box statistics are those of [`crate::BoxStats`]).
//! - **The worst runs** of each controller ([`WORST_PER_CONTROLLER`]): diverged runs first, then
//!   by [`HEAT_METRIC`], largest first, each with its point's parameters and the command that
//!   reruns that point alone ([`SweepReportSpec::rerun`]).
//!
//! Which axes are grids and which random comes from the sweep definition when the caller has it
//! ([`SweepReportSpec::axes`]); otherwise it is inferred from the values: an axis with one value
//! is fixed, one with at most [`MAX_GRID_VALUES`] distinct values, each on two points or more on
//! average, is a grid, anything else random (the page says it was inferred). The page uses the
//! study report's style sheet and Content-Security-Policy (no fetch of any kind), embeds its
//! figures as `data:` SVG images and escapes every string read from the runs file.

use crate::html::{base64, esc, CSS};
use crate::plot::{font, format_number, printable, rgb, write_pair, Drawing};
use crate::style::Rgb;
use crate::{write_atomic, Figure, MetricSamples, ReportError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt::Write as _;
use std::fs;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use wmr_sim::sweep::{split_csv_line, Provenance, RowStatus, RunsFile, SweepError};

/// The metric of the heat maps and of the worst-runs ranking.
pub const HEAT_METRIC: &str = "pos_rms_m";

/// The metrics of the box plots: `(runs-file column, axis label with unit)`; all on log axes.
pub const BOX_METRICS: [(&str, &str); 4] = [
    ("pos_rms_m", "RMS position error pos_rms_m [m]"),
    ("pos_max_m", "largest position error pos_max_m [m]"),
    ("heading_rms_rad", "RMS heading error heading_rms_rad [rad]"),
    ("torque_effort_N2m2_s", "control effort Σ‖τ‖²·Δt torque_effort_N2m2_s [N²·m²·s]"),
];

/// Worst runs listed per controller.
pub const WORST_PER_CONTROLLER: usize = 10;

/// Most distinct values of a grid axis drawn in a heat map (and the inference's bound).
pub const MAX_GRID_VALUES: usize = 64;

/// Most values per controller and metric kept for the box plots.
pub const MAX_BOX_VALUES: u64 = 1_000_000;

/// Whether an axis of a sweep is a grid (`values = [...]`) or random (`dist = ...`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum AxisRole {
    /// A grid axis: its values, in file order, are the heat map's rows or columns.
    Grid,
    /// A random axis: a Monte-Carlo draw per point.
    Random,
}

/// What the caller knows about the sweep beyond its runs file.
#[derive(Clone, Debug, Default)]
pub struct SweepReportSpec {
    /// Page title and heading, e.g. `sweep ct_gain_grid`.
    pub title: String,
    /// Paragraphs under the heading (plain text; blank lines separate paragraphs).
    pub description: String,
    /// The role of each axis column, in runs-file order (from the sweep definition); `None`:
    /// inferred from the values (module docs).
    pub axes: Option<Vec<AxisRole>>,
    /// The command that reruns one point alone, with `{point}` where the point index goes, e.g.
    /// `wmr sweep ct_gain_grid --point {point} --out out/points`; `None`: no command is shown.
    pub rerun: Option<String>,
    /// A sentence shown with the commands (where to run them, what they write).
    pub rerun_note: String,
}

/// One cell of a heat map.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatCell {
    /// Column: index into [`HeatMap::x_values`].
    pub x: usize,
    /// Row: index into [`HeatMap::y_values`] (0 when there is one row).
    pub y: usize,
    /// Mean of [`HEAT_METRIC`] over the cell's completed runs with a finite value (`None`: none).
    pub mean: Option<f64>,
    /// Completed runs in the cell.
    pub completed: u64,
    /// Diverged runs in the cell.
    pub diverged: u64,
    /// Invalid runs in the cell.
    pub invalid: u64,
}

/// One controller's heat map.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// Controller (run) name.
    pub controller: String,
    /// The column axis (the last swept grid axis) and its values as written in the runs file.
    pub x_axis: String,
    /// Column values, in file order.
    pub x_values: Vec<String>,
    /// The row axis (the swept grid axis before it), if any.
    pub y_axis: Option<String>,
    /// Row values in file order (one empty value when there is no row axis).
    pub y_values: Vec<String>,
    /// Every cell, row by row (`y` major).
    pub cells: Vec<HeatCell>,
}

/// A colour scale from `lo` (the low end of [`viridis`]) to `hi` (its high end).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColourScale {
    /// The value at the low end.
    pub lo: f64,
    /// The value at the high end.
    pub hi: f64,
    /// Logarithmic: `t = ln(v/lo) / ln(hi/lo)`; else linear `t = (v − lo)/(hi − lo)`.
    pub log: bool,
}

impl ColourScale {
    /// The scale over finite values: from their smallest to their largest, logarithmic when
    /// all are positive and the largest is at least 10 × the smallest. `None` without a value.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo <= hi).then_some(ColourScale { lo, hi, log: lo > 0.0 && hi >= 10.0 * lo })
    }

    /// Position of `v` on the scale, clamped to `[0, 1]`; 0.5 when `lo == hi`.
    pub fn t(&self, v: f64) -> f64 {
        if self.hi <= self.lo {
            return 0.5;
        }
        let t = if self.log { (v / self.lo).ln() / (self.hi / self.lo).ln() } else { (v - self.lo) / (self.hi - self.lo) };
        if t.is_nan() {
            0.5
        } else {
            t.clamp(0.0, 1.0)
        }
    }

    /// The value at position `t` (the inverse of [`t`](Self::t)).
    pub fn value_at(&self, t: f64) -> f64 {
        if self.log {
            self.lo * (self.hi / self.lo).powf(t)
        } else {
            self.lo + t * (self.hi - self.lo)
        }
    }

    /// The colour of `v`: [`viridis`]`(t(v))`.
    pub fn colour(&self, v: f64) -> Rgb {
        viridis(self.t(v))
    }
}

/// Matplotlib's viridis colour map (van der Walt & Smith 2015: perceptually uniform, readable
/// in grey and with the common colour-vision deficiencies), from its 11 samples at
/// `t = 0, 0.1, …, 1` (`#440154` … `#fde725`), linearly interpolated in sRGB; `t` is clamped to
/// `[0, 1]`. Dark purple is the low end, yellow the high end.
///
/// ```
/// use wmr_report::sweep::viridis;
/// assert_eq!(viridis(0.0).hex(), "#440154");
/// assert_eq!(viridis(1.0).hex(), "#fde725");
/// assert_eq!(viridis(0.5).hex(), "#21918c");
/// ```
pub fn viridis(t: f64) -> Rgb {
    const STOPS: [(u8, u8, u8); 11] = [
        (0x44, 0x01, 0x54),
        (0x48, 0x24, 0x75),
        (0x41, 0x44, 0x87),
        (0x35, 0x5f, 0x8d),
        (0x2a, 0x78, 0x8e),
        (0x21, 0x91, 0x8c),
        (0x22, 0xa8, 0x84),
        (0x44, 0xbf, 0x70),
        (0x7a, 0xd1, 0x51),
        (0xbd, 0xdf, 0x26),
        (0xfd, 0xe7, 0x25),
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * 10.0;
    let i = (t.floor() as usize).min(9);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// One run among the worst of its controller.
#[derive(Clone, Debug, PartialEq)]
pub struct WorstRun {
    /// Point index.
    pub index: u64,
    /// Replicate.
    pub replicate: u64,
    /// The `simulation.seed` it ran with, as written in the runs file.
    pub seed: String,
    /// Controller (run) name.
    pub controller: String,
    /// The point's axis values, as written in the runs file.
    pub params: Vec<String>,
    /// `Completed` or `Diverged`.
    pub status: RowStatus,
    /// Its [`HEAT_METRIC`] (NaN when empty).
    pub pos_rms_m: f64,
    /// Why it diverged (empty when completed).
    pub message: String,
    /// The command that reruns its point alone (from [`SweepReportSpec::rerun`]).
    pub command: Option<String>,
}

/// An axis column of the runs file and what the report made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisSummary {
    /// Column name.
    pub column: String,
    /// Grid or random (given or inferred).
    pub role: AxisRole,
    /// Distinct values seen (counting stops at [`MAX_GRID_VALUES`] + 1).
    pub distinct: usize,
    /// The value when it has only one.
    pub fixed: Option<String>,
}

/// What [`write_sweep_report`] wrote and found.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepReport {
    /// The HTML file.
    pub html: PathBuf,
    /// The axes.
    pub axes: Vec<AxisSummary>,
    /// Whether the axes' roles were inferred from the values.
    pub inferred: bool,
    /// The heat maps (one per controller; empty without a swept grid axis).
    pub heatmaps: Vec<HeatMap>,
    /// Their common colour scale.
    pub scale: Option<ColourScale>,
    /// The heat map figure's `(svg, png)`.
    pub heatmap_files: Option<(PathBuf, PathBuf)>,
    /// The box plots.
    pub boxplots: Option<Figure>,
    /// Per controller, in order of first appearance: its worst runs, worst first.
    pub worst: Vec<(String, Vec<WorstRun>)>,
}

/// Why the sweep report could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepReportError {
    /// The runs file cannot be read or is not a runs file.
    #[error(transparent)]
    Runs(#[from] SweepError),
    /// A figure or the page could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// Per controller: counts, the mean of [`HEAT_METRIC`], heat cells, box values, worst runs.
struct Controller {
    name: String,
    counts: [u64; 3],
    sum: f64,
    n: u64,
    rows_seen: u64,
    cells: Vec<HeatCell>,
    sums: Vec<f64>,
    boxes: Vec<Vec<f64>>,
    worst: Vec<WorstRun>,
}

struct Columns {
    index: usize,
    replicate: usize,
    seed: usize,
    controller: usize,
    axes: std::ops::Range<usize>,
    status: usize,
    message: usize,
    heat: usize,
    boxes: Vec<usize>,
    width: usize,
}

/// Reads a complete runs file and writes `out_dir/report.html`, with its figures in
/// `out_dir/figures/` (module docs). Every file is written atomically.
pub fn write_sweep_report(runs: &Path, out_dir: &Path, spec: &SweepReportSpec) -> Result<SweepReport, SweepReportError> {
    let bad = |reason: String| SweepError::Conflict { path: runs.to_path_buf(), reason };
    let io = |source: std::io::Error| SweepError::Io { path: runs.to_path_buf(), source };
    let file = RunsFile::open(runs)?;
    let col = |name: &str| file.column(name);
    let c = Columns {
        index: col("index")?,
        replicate: col("replicate")?,
        seed: col("seed")?,
        controller: col("controller")?,
        axes: col("controller")? + 1..col("status")?,
        status: col("status")?,
        message: col("message")?,
        heat: col(HEAT_METRIC)?,
        boxes: BOX_METRICS.iter().map(|(m, _)| col(m)).collect::<Result<_, _>>()?,
        width: file.header.len(),
    };
    let axis_names: Vec<String> = file.header[c.axes.clone()].to_vec();
    let RunsFile { provenance: prov, reader: mut r, .. } = file;
    if let Some(roles) = &spec.axes {
        if roles.len() != axis_names.len() {
            return Err(bad(format!("has {} axis columns, the sweep definition {} axes", axis_names.len(), roles.len())).into());
        }
    }
    // Pass 1: controllers, replicates, points, distinct axis values.
    let mut names: Vec<String> = Vec::new();
    let mut distinct: Vec<Vec<String>> = vec![Vec::new(); axis_names.len()];
    let (mut replicates, mut points, mut last_index) = (0u64, 0u64, None);
    let mut line = String::new();
    let mut lineno = 2u64;
    let row = |r: &mut wmr_sim::io::InputReader, line: &mut String, lineno: &mut u64| -> Result<Option<Vec<String>>, SweepError> {
        line.clear();
        if r.read_line(line).map_err(io)? == 0 {
            return Ok(None);
        }
        *lineno += 1;
        let f = split_csv_line(line.trim_end_matches(['\n', '\r']));
        if f.len() != c.width || RowStatus::from_label(&f[c.status]).is_none() || f[c.index].parse::<u64>().is_err() {
            return Err(bad(format!("line {lineno} is not a row of this file ({} fields, {} expected)", f.len(), c.width)));
        }
        Ok(Some(f))
    };
    while let Some(f) = row(&mut r, &mut line, &mut lineno)? {
        if !names.contains(&f[c.controller]) {
            names.push(f[c.controller].clone());
        }
        replicates = replicates.max(f[c.replicate].parse::<u64>().unwrap_or(0) + 1);
        let index = f[c.index].parse::<u64>().unwrap_or(0);
        if last_index != Some(index) {
            points += 1;
            last_index = Some(index);
        }
        for (d, v) in distinct.iter_mut().zip(&f[c.axes.clone()]) {
            if d.len() <= MAX_GRID_VALUES && !d.contains(v) {
                d.push(v.clone());
            }
        }
    }
    let inferred = spec.axes.is_none();
    let roles: Vec<AxisRole> = match &spec.axes {
        Some(r) => r.clone(),
        None => distinct
            .iter()
            .map(|d| {
                if d.len() <= 1 || (d.len() <= MAX_GRID_VALUES && 2 * d.len() as u64 <= points) {
                    AxisRole::Grid
                } else {
                    AxisRole::Random
                }
            })
            .collect(),
    };
    let axes: Vec<AxisSummary> = axis_names
        .iter()
        .zip(&roles)
        .zip(&distinct)
        .map(|((column, &role), d)| AxisSummary {
            column: column.clone(),
            role,
            distinct: d.len(),
            fixed: (d.len() == 1).then(|| d[0].clone()),
        })
        .collect();
    // The heat map's axes: the last two swept grid axes.
    let swept: Vec<usize> =
        (0..axes.len()).filter(|&a| axes[a].role == AxisRole::Grid && (2..=MAX_GRID_VALUES).contains(&axes[a].distinct)).collect();
    let x_axis = swept.last().copied();
    let y_axis = if swept.len() >= 2 { Some(swept[swept.len() - 2]) } else { None };
    let nx = x_axis.map_or(0, |a| distinct[a].len());
    let ny = y_axis.map_or(1, |a| distinct[a].len());
    let show_boxes = replicates > 1 || axes.iter().any(|a| a.role == AxisRole::Random && a.distinct >= 2);
    let stride = (points.saturating_mul(replicates)).div_ceil(MAX_BOX_VALUES).max(1);
    let mut ctrls: Vec<Controller> = names
        .iter()
        .map(|n| Controller {
            name: n.clone(),
            counts: [0; 3],
            sum: 0.0,
            n: 0,
            rows_seen: 0,
            cells: (0..nx * ny)
                .map(|k| HeatCell { x: k % nx.max(1), y: k / nx.max(1), mean: None, completed: 0, diverged: 0, invalid: 0 })
                .collect(),
            sums: vec![0.0; nx * ny],
            boxes: vec![Vec::new(); BOX_METRICS.len()],
            worst: Vec::new(),
        })
        .collect();
    let mut invalid_points: Vec<(u64, String)> = Vec::new();
    // Pass 2: aggregate.
    let mut r = RunsFile::open(runs)?.reader;
    lineno = 2;
    let num = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
    while let Some(f) = row(&mut r, &mut line, &mut lineno)? {
        let Some(k) = names.iter().position(|n| *n == f[c.controller]) else {
            return Err(bad("changed while the report was read".into()).into());
        };
        let ct = &mut ctrls[k];
        let status = RowStatus::from_label(&f[c.status]).unwrap_or(RowStatus::Invalid);
        let index = f[c.index].parse::<u64>().unwrap_or(0);
        let heat = num(&f[c.heat]);
        ct.counts[match status {
            RowStatus::Completed => 0,
            RowStatus::Diverged => 1,
            _ => 2,
        }] += 1;
        if status == RowStatus::Completed && heat.is_finite() {
            ct.sum += heat;
            ct.n += 1;
        }
        if let Some(xa) = x_axis {
            let pos = |a: usize| distinct[a].iter().position(|v| *v == f[c.axes.start + a]);
            if let (Some(x), Some(y)) = (pos(xa), y_axis.map_or(Some(0), pos)) {
                let cell = &mut ct.cells[y * nx + x];
                match status {
                    RowStatus::Completed => {
                        cell.completed += 1;
                        if heat.is_finite() {
                            ct.sums[y * nx + x] += heat;
                            // `mean` holds the count of finite values until the end.
                            cell.mean = Some(cell.mean.unwrap_or(0.0) + 1.0);
                        }
                    }
                    RowStatus::Diverged => cell.diverged += 1,
                    _ => cell.invalid += 1,
                }
            }
        }
        if status == RowStatus::Completed && show_boxes {
            if ct.rows_seen.is_multiple_of(stride) {
                for (b, &col) in ct.boxes.iter_mut().zip(&c.boxes) {
                    b.push(num(&f[col]));
                }
            }
            ct.rows_seen += 1;
        }
        match status {
            RowStatus::Completed | RowStatus::Diverged => {
                let run = WorstRun {
                    index,
                    replicate: f[c.replicate].parse().unwrap_or(0),
                    seed: f[c.seed].clone(),
                    controller: f[c.controller].clone(),
                    params: f[c.axes.clone()].to_vec(),
                    status,
                    pos_rms_m: heat,
                    message: f[c.message].clone(),
                    command: spec.rerun.as_ref().map(|t| t.replace("{point}", &index.to_string())),
                };
                let full = ct.worst.len() >= WORST_PER_CONTROLLER;
                if !full || worse(&run, &ct.worst[ct.worst.len() - 1]) {
                    let at = ct.worst.iter().position(|w| worse(&run, w)).unwrap_or(ct.worst.len());
                    ct.worst.insert(at, run);
                    ct.worst.truncate(WORST_PER_CONTROLLER);
                }
            }
            _ => {
                if invalid_points.len() < WORST_PER_CONTROLLER && !invalid_points.iter().any(|(i, _)| *i == index) {
                    invalid_points.push((index, f[c.message].clone()));
                }
            }
        }
    }
    let heatmaps: Vec<HeatMap> = match x_axis {
        None => Vec::new(),
        Some(xa) => ctrls
            .iter()
            .map(|ct| HeatMap {
                controller: ct.name.clone(),
                x_axis: axis_names[xa].clone(),
                x_values: distinct[xa].clone(),
                y_axis: y_axis.map(|a| axis_names[a].clone()),
                y_values: y_axis.map_or(vec![String::new()], |a| distinct[a].clone()),
                cells: ct.cells.iter().zip(&ct.sums).map(|(cell, s)| HeatCell { mean: cell.mean.map(|n| s / n), ..cell.clone() }).collect(),
            })
            .collect(),
    };
    let scale = ColourScale::of(heatmaps.iter().flat_map(|h| h.cells.iter().filter_map(|c| c.mean)));
    let fig_dir = out_dir.join("figures");
    let mut heatmap_files = None;
    if let (Some(scale), false) = (scale, heatmaps.is_empty()) {
        fs::create_dir_all(&fig_dir).map_err(|source| ReportError::CreateDir { path: fig_dir.clone(), source })?;
        let extra: Vec<&str> =
            swept.iter().filter(|a| Some(**a) != x_axis && Some(**a) != y_axis).map(|&a| axis_names[a].as_str()).collect();
        let spec = HeatSpec {
            title: format!("{} — mean {HEAT_METRIC} per grid cell", printable(&spec.title, 80)),
            maps: &heatmaps,
            scale,
            averaged: extra.join(", "),
        };
        heatmap_files = Some(write_pair(&fig_dir, "sweep_heatmap", &spec)?);
    }
    let boxplots = if show_boxes {
        let metrics: Vec<MetricSamples> = BOX_METRICS
            .iter()
            .enumerate()
            .map(|(m, (_, label))| MetricSamples {
                label: label.to_string(),
                log_scale: true,
                groups: ctrls.iter().map(|ct| (ct.name.clone(), ct.boxes[m].clone())).collect(),
            })
            .collect();
        crate::write_boxplots(&fig_dir, "sweep", &metrics)?
    } else {
        None
    };
    let report = SweepReport {
        html: out_dir.join("report.html"),
        axes,
        inferred,
        heatmaps,
        scale,
        heatmap_files,
        boxplots,
        worst: ctrls.iter().map(|ct| (ct.name.clone(), ct.worst.clone())).collect(),
    };
    let page = Page { spec, prov: &prov, runs, points, replicates, stride, ctrls: &ctrls, invalid: &invalid_points, report: &report };
    let html = page.render(out_dir)?;
    write_atomic(&report.html, html.as_bytes())?;
    Ok(report)
}

/// The ranking of the worst runs: diverged before completed, then the larger [`HEAT_METRIC`]
/// (NaN counting as the largest), then the lower point index and replicate (so ties keep file
/// order).
fn worse(a: &WorstRun, b: &WorstRun) -> bool {
    let rank = |w: &WorstRun| u8::from(w.status != RowStatus::Diverged);
    let key = |w: &WorstRun| if w.pos_rms_m.is_nan() { f64::INFINITY } else { w.pos_rms_m };
    match rank(a).cmp(&rank(b)) {
        std::cmp::Ordering::Less => true,
        std::cmp::Ordering::Greater => false,
        std::cmp::Ordering::Equal => key(a) > key(b),
    }
}

// ---------------------------------------------------------------------------------------------
// The heat map figure

struct HeatSpec<'a> {
    title: String,
    maps: &'a [HeatMap],
    scale: ColourScale,
    averaged: String,
}

const MAX_WIDTH: u32 = 1100;
const TITLE: u32 = 44;
const BAR_AREA: i32 = 190;
const NO_DATA: Rgb = Rgb(0xd0, 0xd0, 0xd0);

impl HeatSpec<'_> {
    fn dims(&self) -> (usize, usize) {
        self.maps.first().map_or((1, 1), |m| (m.x_values.len().max(1), m.y_values.len().max(1)))
    }

    fn cell_h(&self) -> i32 {
        let (_, ny) = self.dims();
        if ny == 1 {
            56
        } else {
            (360 / ny as i32).clamp(30, 64)
        }
    }

    /// Left margin (row labels, about 8 px a character at 14 px) and cell width, px.
    fn columns(&self) -> (i32, i32) {
        let (nx, _) = self.dims();
        let chars = self.maps.first().map_or(0, |m| m.y_values.iter().map(|v| printable(v, 24).chars().count()).max().unwrap_or(0));
        let left = 20 + (8 * chars as i32).max(40) + 12;
        (left, ((MAX_WIDTH as i32 - left - BAR_AREA - 20) / nx as i32).min(130))
    }

    fn panel_height(&self) -> u32 {
        let (_, ny) = self.dims();
        let grid = (ny as i32 * self.cell_h()).max(140);
        (36 + 26 + grid + 34 + 34) as u32
    }
}

impl Drawing for HeatSpec<'_> {
    fn size(&self) -> (u32, u32) {
        let note = if self.averaged.is_empty() { 0 } else { 24 };
        let (nx, _) = self.dims();
        let (left, cell_w) = self.columns();
        let width = (left + nx as i32 * cell_w + BAR_AREA + 20).max(700) as u32;
        (width, TITLE + note + self.panel_height() * self.maps.len() as u32)
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let mut area = root.titled(&self.title, font(22.0)).map_err(|e| e.to_string())?;
        if !self.averaged.is_empty() {
            let (note, rest) = area.split_vertically(24);
            let text = format!("averaged over the other grid axes: {}", printable(&self.averaged, 100));
            note.draw(&Text::new(text, (20, 4), font(14.0))).map_err(|e| e.to_string())?;
            area = rest;
        }
        for m in self.maps {
            let (this, rest) = area.split_vertically(self.panel_height());
            self.draw_panel(&this, m)?;
            area = rest;
        }
        Ok(())
    }
}

impl HeatSpec<'_> {
    fn draw_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, m: &HeatMap) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (nx, ny) = self.dims();
        let label_font = font(14.0);
        let caption =
            format!("{} — mean {HEAT_METRIC} [m] over each cell's completed runs", printable(crate::style::label(&m.controller), 60));
        area.draw(&Text::new(caption, (20, 8), font(16.0))).map_err(err)?;
        let y_labels: Vec<String> = m.y_values.iter().map(|v| printable(v, 24)).collect();
        let (left, cell_w) = self.columns();
        let cell_h = self.cell_h();
        let top = 36 + 26;
        let grid_h = ny as i32 * cell_h;
        // The row axis' name above its labels.
        if let Some(y) = &m.y_axis {
            area.draw(&Text::new(printable(y, 40), (20, top - 22), font(15.0))).map_err(err)?;
        }
        for cell in &m.cells {
            // Row 0 at the bottom.
            let x0 = left + cell.x as i32 * cell_w;
            let y0 = top + (ny - 1 - cell.y) as i32 * cell_h;
            let fill = cell.mean.map_or(NO_DATA, |v| self.scale.colour(v));
            area.draw(&Rectangle::new([(x0, y0), (x0 + cell_w, y0 + cell_h)], rgb(fill).filled())).map_err(err)?;
            area.draw(&Rectangle::new([(x0, y0), (x0 + cell_w, y0 + cell_h)], WHITE.stroke_width(1))).map_err(err)?;
            let dark = cell.mean.is_some_and(|v| self.scale.t(v) < 0.55);
            let ink = if dark { WHITE } else { BLACK };
            let mut lines = vec![match cell.mean {
                Some(v) => format_number(v),
                None if cell.diverged > 0 => "diverged".into(),
                None if cell.invalid > 0 => "invalid".into(),
                None => "no run".into(),
            }];
            if cell.diverged > 0 && cell.mean.is_some() {
                lines.push(format!("{} diverged", cell.diverged));
            }
            if cell.invalid > 0 && cell.mean.is_some() {
                lines.push(format!("{} invalid", cell.invalid));
            }
            let size = if cell_w >= 70 { 13.0 } else { 10.0 };
            let n = lines.len() as i32;
            for (k, l) in lines.iter().enumerate() {
                let y = y0 + cell_h / 2 + (2 * k as i32 - (n - 1)) * 8;
                let style = font(size).color(&ink).pos(Pos::new(HPos::Center, VPos::Center));
                area.draw(&Text::new(l.clone(), (x0 + cell_w / 2, y), style)).map_err(err)?;
            }
        }
        // Row labels, column labels, the column axis' name.
        if m.y_axis.is_some() {
            for (j, l) in y_labels.iter().enumerate() {
                let y = top + (ny - 1 - j) as i32 * cell_h + cell_h / 2;
                let style = label_font.pos(Pos::new(HPos::Right, VPos::Center));
                area.draw(&Text::new(l.clone(), (left - 8, y), style)).map_err(err)?;
            }
        }
        let max_chars = (cell_w / 8).max(3) as usize;
        for (i, v) in m.x_values.iter().enumerate() {
            let style = label_font.pos(Pos::new(HPos::Center, VPos::Top));
            area.draw(&Text::new(printable(v, max_chars), (left + i as i32 * cell_w + cell_w / 2, top + grid_h + 6), style))
                .map_err(err)?;
        }
        let style = font(15.0).pos(Pos::new(HPos::Center, VPos::Top));
        area.draw(&Text::new(printable(&m.x_axis, 60), (left + nx as i32 * cell_w / 2, top + grid_h + 30), style)).map_err(err)?;
        // The colour bar: 64 strips, low end at the bottom, 5 ticks.
        let bar_x = left + nx as i32 * cell_w + 36;
        let bar_h = grid_h.max(140);
        let strips = 64;
        for s in 0..strips {
            let t = (f64::from(s) + 0.5) / f64::from(strips);
            let y1 = top + bar_h - s * bar_h / strips;
            let y0 = top + bar_h - (s + 1) * bar_h / strips;
            area.draw(&Rectangle::new([(bar_x, y0), (bar_x + 22, y1)], rgb(viridis(t)).filled())).map_err(err)?;
        }
        area.draw(&Rectangle::new([(bar_x, top), (bar_x + 22, top + bar_h)], BLACK.stroke_width(1))).map_err(err)?;
        for k in 0..=4 {
            let t = f64::from(k) / 4.0;
            let y = top + bar_h - (t * f64::from(bar_h)).round() as i32;
            area.draw(&PathElement::new(vec![(bar_x + 22, y), (bar_x + 27, y)], BLACK.stroke_width(1))).map_err(err)?;
            let style = font(13.0).pos(Pos::new(HPos::Left, VPos::Center));
            area.draw(&Text::new(format_number(self.scale.value_at(t)), (bar_x + 30, y), style)).map_err(err)?;
        }
        let bar_desc = format!("{HEAT_METRIC} [m]{}", if self.scale.log { ", log scale" } else { "" });
        area.draw(&Text::new(bar_desc, (bar_x - 10, top - 22), font(14.0))).map_err(err)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// The page

struct Page<'a> {
    spec: &'a SweepReportSpec,
    prov: &'a Provenance,
    runs: &'a Path,
    points: u64,
    replicates: u64,
    stride: u64,
    ctrls: &'a [Controller],
    invalid: &'a [(u64, String)],
    report: &'a SweepReport,
}

impl Page<'_> {
    fn render(&self, out_dir: &Path) -> Result<String, ReportError> {
        let r = self.report;
        let mut h = String::with_capacity(1 << 18);
        let title = esc(&self.spec.title);
        h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
        h.push_str(
            "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'; img-src data:\">\n",
        );
        h.push_str("<link rel=\"icon\" href=\"data:,\">\n");
        let _ = writeln!(h, "<title>{title}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n<header>\n<h1>{title}</h1>");
        for p in self.spec.description.split("\n\n").map(str::trim).filter(|p| !p.is_empty()) {
            let _ = writeln!(h, "<p>{}</p>", esc(p));
        }
        let file = self.runs.file_name().map_or_else(|| self.runs.display().to_string(), |f| f.to_string_lossy().into_owned());
        let _ = writeln!(
            h,
            "<p class=\"muted\">From <code>{}</code> (sweep hash <code>{}</code>): {} points × {} rows = {} runs, {} replicate{} a point. \
             Summary statistics of every metric: <code>summary.csv</code>, <code>summary.json</code>.</p>",
            esc(&file),
            esc(&self.prov.hash),
            self.points,
            self.prov.rows_per_point,
            self.points * self.prov.rows_per_point,
            self.replicates,
            if self.replicates == 1 { "" } else { "s" }
        );
        h.push_str("<nav><ol>\n<li><a href=\"#axes\">Axes and runs</a></li>\n");
        if r.heatmap_files.is_some() {
            h.push_str("<li><a href=\"#heatmap\">Heat map</a></li>\n");
        }
        if r.boxplots.is_some() {
            h.push_str("<li><a href=\"#boxplots\">Distributions</a></li>\n");
        }
        h.push_str("<li><a href=\"#worst\">Worst runs</a></li>\n</ol></nav>\n</header>\n<main>\n");
        self.axes(&mut h);
        self.heatmap(&mut h, out_dir)?;
        if let Some(f) = &r.boxplots {
            h.push_str("<section id=\"boxplots\">\n<h2>Distributions</h2>\n");
            let mut caption = String::from(
                "One panel per metric, one box per controller over every completed run of the sweep (all points and replicates): \
                 the box spans the quartiles, the thick bar is the median, the whiskers reach the most extreme values within \
                 1.5 × IQR of the box (Tukey), dots beyond them are outliers, the black cross is the mean; log axes.",
            );
            if self.stride > 1 {
                let _ = write!(caption, " Every {}th completed run of each controller is drawn (at most {MAX_BOX_VALUES}).", self.stride);
            }
            for n in &f.notes {
                let _ = write!(caption, " {}.", n.trim_end_matches('.'));
            }
            figure(&mut h, "boxplots", &f.title, &caption, &f.svg, &f.png, out_dir)?;
            h.push_str("</section>\n");
        }
        self.worst(&mut h);
        h.push_str("</main>\n</body>\n</html>\n");
        Ok(h)
    }

    fn axes(&self, h: &mut String) {
        let r = self.report;
        h.push_str("<section id=\"axes\">\n<h2>Axes and runs</h2>\n<table class=\"axes\">\n<thead><tr><th>Axis</th><th>Kind</th><th>Values</th></tr></thead>\n<tbody>\n");
        for a in &r.axes {
            let kind = match (a.role, &a.fixed) {
                (_, Some(_)) => "fixed",
                (AxisRole::Grid, None) => "grid",
                (AxisRole::Random, None) => "random",
            };
            let values = match &a.fixed {
                Some(v) => v.clone(),
                None if a.distinct > MAX_GRID_VALUES => format!("more than {MAX_GRID_VALUES} distinct"),
                None => format!("{} distinct", a.distinct),
            };
            let _ = writeln!(h, "<tr><td><code>{}</code></td><td>{kind}</td><td>{}</td></tr>", esc(&a.column), esc(&values));
        }
        h.push_str("</tbody>\n</table>\n");
        if r.inferred {
            let _ = writeln!(
                h,
                "<p class=\"muted\">Grid and random axes were inferred from the values (the sweep definition was not given): \
                 at most {MAX_GRID_VALUES} distinct values, each on two points or more on average, is a grid.</p>"
            );
        }
        h.push_str("<table class=\"runs\">\n<thead><tr><th>Controller</th><th>Completed</th><th>Diverged</th><th>Invalid</th>");
        let _ = writeln!(h, "<th>Mean {HEAT_METRIC} [m] (completed)</th></tr></thead>\n<tbody>");
        for c in self.ctrls {
            let mean = if c.n > 0 { format_number(c.sum / c.n as f64) } else { "n/a".into() };
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
                esc(&c.name),
                c.counts[0],
                c.counts[1],
                c.counts[2],
                esc(&mean)
            );
        }
        h.push_str("</tbody>\n</table>\n");
        if !self.invalid.is_empty() {
            h.push_str("<p>Invalid points (their scenario failed validation; first ones):</p>\n<ul class=\"invalid\">\n");
            for (i, m) in self.invalid {
                let _ = writeln!(h, "<li>point {i}: {}</li>", esc(m));
            }
            h.push_str("</ul>\n");
        }
        h.push_str("</section>\n");
    }

    fn heatmap(&self, h: &mut String, out_dir: &Path) -> Result<(), ReportError> {
        let r = self.report;
        let (Some((svg, png)), Some(scale)) = (&r.heatmap_files, r.scale) else { return Ok(()) };
        h.push_str("<section id=\"heatmap\">\n<h2>Heat map</h2>\n");
        let first = &r.heatmaps[0];
        let rows = first.y_axis.as_deref().map_or(String::new(), |y| format!(", rows: {y} (first value at the bottom)"));
        let caption = format!(
            "Mean {HEAT_METRIC} over the completed runs of each grid cell (its samples and replicates), one panel per controller; \
             columns: {}{rows}, values in sweep-file order. One colour scale for every panel (viridis, {}, {} to {} m); \
             a cell says how many of its runs diverged or were invalid, grey cells have no completed run.",
            first.x_axis,
            if scale.log { "logarithmic" } else { "linear" },
            format_number(scale.lo),
            format_number(scale.hi),
        );
        let title = format!("mean {HEAT_METRIC} per grid cell");
        figure(h, "heatmap", &title, &caption, svg, png, out_dir)?;
        h.push_str("<details><summary>The numbers</summary>\n");
        for m in &r.heatmaps {
            let _ = writeln!(
                h,
                "<h3>{}</h3>\n<table class=\"heat\">\n<thead><tr><th>{} \\ {}</th>",
                esc(&m.controller),
                esc(m.y_axis.as_deref().unwrap_or("")),
                esc(&m.x_axis)
            );
            for v in &m.x_values {
                let _ = write!(h, "<th>{}</th>", esc(v));
            }
            h.push_str("</tr></thead>\n<tbody>\n");
            for j in (0..m.y_values.len()).rev() {
                let _ = write!(h, "<tr><th>{}</th>", esc(&m.y_values[j]));
                for c in m.cells.iter().filter(|c| c.y == j) {
                    let v = c.mean.map_or("n/a".to_string(), format_number);
                    let extra = if c.diverged + c.invalid > 0 {
                        format!(" ({} diverged, {} invalid)", c.diverged, c.invalid)
                    } else {
                        String::new()
                    };
                    let _ = write!(h, "<td class=\"num\">{}{}</td>", esc(&v), esc(&extra));
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</tbody>\n</table>\n");
        }
        h.push_str("</details>\n</section>\n");
        Ok(())
    }

    fn worst(&self, h: &mut String) {
        let r = self.report;
        h.push_str("<section id=\"worst\">\n<h2>Worst runs</h2>\n");
        let _ = writeln!(
            h,
            "<p class=\"muted\">Per controller, the {WORST_PER_CONTROLLER} worst runs: diverged runs first, then by {HEAT_METRIC}, largest first.{}</p>",
            if self.spec.rerun.is_some() { " The command reruns that point alone (every replicate and controller of it)." } else { "" }
        );
        if !self.spec.rerun_note.is_empty() {
            let _ = writeln!(h, "<p class=\"muted\">{}</p>", esc(&self.spec.rerun_note));
        }
        for (name, runs) in &r.worst {
            let _ = writeln!(h, "<h3>{}</h3>", esc(name));
            if runs.is_empty() {
                h.push_str("<p class=\"muted\">No completed or diverged run.</p>\n");
                continue;
            }
            h.push_str("<table class=\"worst\">\n<thead><tr><th>#</th><th>Point</th><th>Replicate</th><th>Seed</th>");
            for a in &r.axes {
                let _ = write!(h, "<th>{}</th>", esc(&a.column));
            }
            let _ = writeln!(h, "<th>Status</th><th>{HEAT_METRIC} [m]</th><th>Rerun</th></tr></thead>\n<tbody>");
            for (k, w) in runs.iter().enumerate() {
                let class = if w.status == RowStatus::Diverged { "diverged" } else { "completed" };
                let _ = write!(
                    h,
                    "<tr class=\"{class}\" data-point=\"{}\" data-replicate=\"{}\" data-controller=\"{}\"><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>",
                    w.index,
                    w.replicate,
                    esc(&w.controller),
                    k + 1,
                    w.index,
                    w.replicate,
                    esc(&w.seed)
                );
                for p in &w.params {
                    let _ = write!(h, "<td>{}</td>", esc(p));
                }
                let status = if w.status == RowStatus::Diverged {
                    format!("<span class=\"badge failed\">diverged</span> {}", esc(&w.message))
                } else {
                    "completed".into()
                };
                let _ = write!(h, "<td>{status}</td><td class=\"num\">{}</td>", esc(&format_number(w.pos_rms_m)));
                match &w.command {
                    Some(cmd) => {
                        let _ = writeln!(h, "<td><code class=\"rerun\">{}</code></td></tr>", esc(cmd));
                    }
                    None => h.push_str("<td></td></tr>\n"),
                }
            }
            h.push_str("</tbody>\n</table>\n");
        }
        h.push_str("</section>\n");
    }
}

/// A figure embedded as a `data:` SVG image, with a caption and links to its files.
fn figure(h: &mut String, id: &str, title: &str, caption: &str, svg: &Path, png: &Path, out_dir: &Path) -> Result<(), ReportError> {
    let bytes = fs::read(svg).map_err(|source| ReportError::ReadFigure { path: svg.to_path_buf(), source })?;
    let _ = write!(h, "<figure id=\"fig-{id}\">\n<img alt=\"{}\" src=\"data:image/svg+xml;base64,", esc(title));
    base64(h, &bytes);
    let _ = write!(h, "\">\n<figcaption><b>{}.</b> {}", esc(title), esc(caption));
    let rel = |p: &Path| p.strip_prefix(out_dir).ok().and_then(|r| r.to_str()).map(|s| s.replace('\\', "/"));
    if let (Some(s), Some(p)) = (rel(svg), rel(png)) {
        let _ = write!(h, " <a href=\"{}\">SVG</a> · <a href=\"{}\">PNG</a>", esc(&s), esc(&p));
    }
    h.push_str("</figcaption>\n</figure>\n");
    Ok(())
}
