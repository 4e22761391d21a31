//! The figures of one scenario (the seed's Figs. 8–16), drawn with the plotting kit of
//! [`plot`](crate::plot) to SVG and PNG, and what describes any figure of the crate: its kind
//! ([`FigureKind`], which also names the population study's box plots and Pareto figure) and
//! the files written ([`Figure`]).
//!
//! Each figure is first turned into a [`Spec`] — panels of decimated polylines with their
//! labels, colours and axis scales — once, and the spec is then drawn on both backends.

use crate::data::{self, Segments};
use crate::plot::{chart_builder, equalise, font, format_number, legend_strip, padded, plot_size, polyline, printable, rgb};
use crate::plot::{tick_formatter, write_pair, Dash, Drawing, LegendEntry, Swatch, LINE_WIDTH};
use crate::style::{self, Rgb};
use crate::{file_stem, ReportError, Series};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};
use wmr_core::control::Signal;
use wmr_sim::log::LogRow;

/// Most points drawn per series and panel; longer logs are decimated (min/max per bucket for
/// time series, a stride for x–y paths), so a 120 s × 1 kHz run draws as fast as a short one.
pub const MAX_POINTS_PER_SERIES: usize = 4000;

const TIME_DESC: &str = "t [s]";
const WIDTH: u32 = 1100;
const PANEL_HEIGHT: u32 = 280;
const TITLE_HEIGHT: u32 = 40;
const TRAJECTORY_SIZE: (u32, u32) = (960, 860);

/// What a figure shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum FigureKind {
    /// x–y path of each robot against the reference, equal axis scale (seed Figs. 8, 11, 13).
    Trajectory,
    /// Velocity errors `e_c = v_c − ν`, forward and yaw rate, two panels (seed Figs. 9, 15).
    VelocityErrors,
    /// Posture errors `e_x`, `e_y`, `e_θ` in the body frame, three panels (seed Fig. 14).
    PostureErrors,
    /// Two selected output weights of the NN and the weight norms (seed Figs. 10, 12, 16);
    /// only drawn when some series has NN data.
    NnWeights,
    /// Wheel torques `τ_R`, `τ_L` delivered by the actuators, two panels.
    Torques,
    /// The kinematic Lyapunov function V₁ (logarithmic axis when it spans two decades).
    Lyapunov,
    /// Every signal a controller publishes other than the NN controller's (a sliding surface,
    /// a solver status …), one panel per signal: one figure per controller that has such
    /// signals, `{stem}_{controller}` (e.g. `circle_signals_mpc.png`).
    Signals,
    /// Box plots of a scenario's metrics across the replicates of a population study, one
    /// panel per metric ([`crate::write_boxplots`]); not drawn by [`write_figures`].
    BoxPlots,
    /// Tracking error against control effort over each controller's gain sweep, one panel per
    /// scenario ([`crate::write_pareto`], file `pareto.svg`); not drawn by [`write_figures`].
    Pareto,
    /// The paired differences of a verdict's comparisons with their intervals, against the
    /// practical margin ([`crate::write_forest`], files `forest_{id}.svg`); not drawn by
    /// [`write_figures`].
    Forest,
}

impl FigureKind {
    /// The kinds [`write_figures`] draws, in its order (the population study's
    /// [`FigureKind::BoxPlots`] and [`FigureKind::Pareto`] have their own functions).
    pub const ALL: [FigureKind; 7] = [
        FigureKind::Trajectory,
        FigureKind::VelocityErrors,
        FigureKind::PostureErrors,
        FigureKind::NnWeights,
        FigureKind::Torques,
        FigureKind::Lyapunov,
        FigureKind::Signals,
    ];

    /// The part of the file name after the scenario: `trajectory`, `velocity_errors`,
    /// `posture_errors`, `nn_weights`, `torques`, `lyapunov`, `signals`, `boxplots`, `pareto`, `forest`.
    pub fn slug(self) -> &'static str {
        match self {
            FigureKind::Trajectory => "trajectory",
            FigureKind::VelocityErrors => "velocity_errors",
            FigureKind::PostureErrors => "posture_errors",
            FigureKind::NnWeights => "nn_weights",
            FigureKind::Torques => "torques",
            FigureKind::Lyapunov => "lyapunov",
            FigureKind::Signals => "signals",
            FigureKind::BoxPlots => "boxplots",
            FigureKind::Pareto => "pareto",
            FigureKind::Forest => "forest",
        }
    }

    /// A short title, e.g. `x–y trajectory`.
    pub fn title(self) -> &'static str {
        match self {
            FigureKind::Trajectory => "x–y trajectory",
            FigureKind::VelocityErrors => "velocity errors e_c",
            FigureKind::PostureErrors => "posture errors",
            FigureKind::NnWeights => "NN weights",
            FigureKind::Torques => "wheel torques",
            FigureKind::Lyapunov => "Lyapunov function V₁",
            FigureKind::Signals => "controller signals",
            FigureKind::BoxPlots => "metrics across replicates",
            FigureKind::Pareto => "tracking error against control effort",
            FigureKind::Forest => "paired differences against the margin",
        }
    }

    /// The seed paper's figures this one corresponds to, if any.
    pub fn seed_figures(self) -> Option<&'static str> {
        match self {
            FigureKind::Trajectory => Some("Figs. 8, 11, 13"),
            FigureKind::VelocityErrors => Some("Figs. 9, 15"),
            FigureKind::PostureErrors => Some("Fig. 14"),
            FigureKind::NnWeights => Some("Figs. 10, 12, 16"),
            FigureKind::Torques
            | FigureKind::Lyapunov
            | FigureKind::Signals
            | FigureKind::BoxPlots
            | FigureKind::Pareto
            | FigureKind::Forest => None,
        }
    }

    /// What is plotted, for captions.
    pub fn description(self) -> &'static str {
        match self {
            FigureKind::Trajectory => {
                "Path of point A of each robot against the reference path (dashed), same scale on both axes; dots mark the starts. \
                 Where the paths overlap at full scale, a second panel shows the reference plus k × (position − reference) after \
                 the transient, with k (a power of ten times 1, 2 or 5) chosen so the largest steady-state error is about 5 % of the path's size."
            }
            FigureKind::VelocityErrors => {
                "Velocity-loop errors e_c = v_c − ν: forward speed e_v (m/s) and yaw rate e_ω (rad/s) over the whole run, then the same \
                 after the transient (the study's first 20 % of the run unless set otherwise) with the y-axis fitted to that part."
            }
            FigureKind::PostureErrors => {
                "Tracking errors of the true pose in the robot frame: e_x, e_y (m) and e_θ (rad), and the position error \
                 ‖(e_x, e_y)‖ on a logarithmic axis, so steady states that differ by decades stay apart; the dashed line marks the end of the transient."
            }
            FigureKind::NnWeights => {
                "Output weights Ŵ[1][0] (hidden unit 1 → force) and Ŵ[2][1] (hidden unit 2 → yaw torque), and the Frobenius norms ‖Ŵ‖ (solid) and ‖V̂‖ (dashed)."
            }
            FigureKind::Torques => {
                "Wheel torques delivered by the actuators, right τ_R and left τ_L (N·m). The y-axes are fitted to the torques after the \
                 transient, so the steady state is visible; where the transient goes off that scale the panel says so, and a last panel \
                 shows the transient at full range (τ_R solid, τ_L dashed)."
            }
            FigureKind::Lyapunov => {
                "Kinematic Lyapunov function V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y (m²); logarithmic axis when it spans two decades or more."
            }
            FigureKind::Signals => {
                "The controller's own published signals (other than the NN weights), one panel per signal."
            }
            FigureKind::BoxPlots => {
                "One panel per metric, one box per controller over the replicates (same draws for every controller): the box spans the \
                 quartiles (linear interpolation between order statistics), the thick bar is the median, the whiskers reach the most \
                 extreme values within 1.5 × IQR of the box (Tukey), dots beyond them are outliers, and the black cross is the mean."
            }
            FigureKind::Pareto => {
                "Mean tracking error against mean control effort E = ∫‖τ‖² dt (N²·m²·s) over a sweep of each controller's gains, \
                 log–log axes, points joined in order of gain scale. Filled markers are Pareto-optimal within their controller's \
                 sweep (no other gain scale has both less effort and less error), hollow ones are dominated; the ringed point is the \
                 default gains (scale 1); the dashed vertical line is the common effort budget at which errors are compared."
            }
            FigureKind::Forest => {
                "One row per paired comparison: the mean difference subject − opponent over the replicates both completed (marker) \
                 and its confidence interval (bar; Bonferroni over the claim's comparisons). The grey band is ± the comparison's \
                 practical margin around zero. A superiority comparison is reproduced when its interval lies wholly left of the \
                 band, a non-inferiority one when it lies wholly left of the band's right edge; either is refuted when the interval \
                 lies wholly right of the band, and inconclusive otherwise. Colour, marker and the word on the right give the outcome."
            }
        }
    }
}

/// A figure written by [`write_figures`].
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// What it shows.
    pub kind: FigureKind,
    /// The SVG file.
    pub svg: PathBuf,
    /// The PNG file (same drawing).
    pub png: PathBuf,
    /// The title drawn on it: `"{scenario} — {kind title}"`.
    pub title: String,
    /// The controllers drawn, in legend order (the reference is not listed).
    pub series: Vec<String>,
    /// Facts about this drawing for its caption (a zoom factor, values left out of a log
    /// axis …); the report shows them after the kind's description.
    pub notes: Vec<String>,
}

/// Options of [`write_figures_with`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FigureOptions {
    /// Length of the initial transient, s from the first logged time: the zoom panels, the
    /// torque axes and the trajectory's error magnification use the part of the run after it.
    /// `None`: [`wmr_sim::metrics::DEFAULT_TRANSIENT_FRACTION`] (20 %) of the run, as the
    /// study's metrics do by default.
    pub transient: Option<f64>,
}

/// Draws every figure of a scenario into `dir` (created if needed), as
/// `{stem}.svg` and `{stem}.png` with `stem = file_stem(scenario, kind)`, e.g.
/// `circle_trajectory.svg`, `circle_velocity_errors.png`. Same as [`write_figures_with`] with
/// the default options (the transient is the first 20 % of the run).
///
/// A figure with nothing to draw is not written: the NN weights when no series has NN data,
/// the velocity errors when every `e_c` is NaN (open-loop runs), anything when `series` is
/// empty. Non-finite values are gaps in the lines. Files are written atomically.
pub fn write_figures(dir: &Path, scenario: &str, series: &[Series]) -> Result<Vec<Figure>, ReportError> {
    write_figures_with(dir, scenario, series, &FigureOptions::default())
}

/// [`write_figures`] with options: the transient excluded from the steady-state views.
pub fn write_figures_with(dir: &Path, scenario: &str, series: &[Series], options: &FigureOptions) -> Result<Vec<Figure>, ReportError> {
    fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir { path: dir.to_path_buf(), source })?;
    let colours = style::colours(series.iter().map(|s| s.controller));
    let coloured: Vec<(Series, Rgb)> = series.iter().copied().zip(colours).collect();
    let tr = Transient::of(series, options.transient);
    let mut out = Vec::new();
    let mut write = |kind: FigureKind, stem: String, spec: Spec, drawn: Vec<String>| -> Result<(), ReportError> {
        let (svg, png) = write_pair(dir, &stem, &spec)?;
        let notes = spec.panels.iter().flat_map(|p| p.notes.iter().cloned()).collect();
        out.push(Figure { kind, svg, png, title: spec.title, series: drawn, notes });
        Ok(())
    };
    for kind in FigureKind::ALL {
        if kind == FigureKind::Signals {
            // One figure per controller: each has its own signals (a figure of every signal of
            // nine controllers would be dozens of panels tall).
            for one in &coloured {
                if let Some((mut spec, drawn)) = build(kind, scenario, std::slice::from_ref(one), &tr) {
                    let name = one.0.controller;
                    spec.title = format!("{} — {} signals", printable(scenario, 80), printable(style::label(name), 60));
                    write(kind, format!("{}_{}", file_stem(scenario, kind), wmr_sim::io::sanitize(name)), spec, drawn)?;
                }
            }
            continue;
        }
        if let Some((spec, drawn)) = build(kind, scenario, &coloured, &tr) {
            write(kind, file_stem(scenario, kind), spec, drawn)?;
        }
    }
    Ok(out)
}

/// The run's time span and where its transient ends.
#[derive(Clone, Copy, Debug)]
struct Transient {
    /// First and last finite time of any series, s.
    span: Option<(f64, f64)>,
    /// End of the transient, s.
    end: f64,
}

impl Transient {
    fn of(series: &[Series], transient: Option<f64>) -> Self {
        let span = data::bounds(series.iter().flat_map(|s| s.rows.iter().map(|r| r.t)));
        let end = span.map_or(0.0, |(t0, t1)| match transient {
            Some(d) if d.is_finite() => t0 + d.max(0.0),
            _ => t0 + wmr_sim::metrics::DEFAULT_TRANSIENT_FRACTION * (t1 - t0),
        });
        Transient { span, end }
    }

    /// `(end of transient, end of run)` when there is a transient and a run after it.
    fn after(&self) -> Option<(f64, f64)> {
        let (t0, t1) = self.span?;
        (self.end > t0 && self.end < t1).then_some((self.end, t1))
    }

    /// `(start of run, end of transient)` when there is a transient and a run after it.
    fn during(&self) -> Option<(f64, f64)> {
        let (t0, _) = self.span?;
        self.after().map(|(e, _)| (t0, e))
    }
}

// ---------------------------------------------------------------------------------------------
// Specs

struct Line {
    /// The controller it belongs to (`None` for the reference).
    controller: Option<String>,
    label: Option<String>,
    colour: Rgb,
    dash: Dash,
    segments: Segments,
}

#[derive(Clone, Copy)]
enum YScale {
    Linear,
    /// Logarithmic; values below the floor are drawn at it.
    Log {
        floor: f64,
    },
}

struct Panel {
    y_desc: String,
    lines: Vec<Line>,
    /// Filled dots (start markers).
    markers: Vec<((f64, f64), Rgb)>,
    y_scale: YScale,
    /// Own x range (a zoom onto part of the run) instead of the figure's shared one.
    x_window: Option<(f64, f64)>,
    /// Own y range (fitted to part of the data; the rest is clipped at the edges).
    y_window: Option<(f64, f64)>,
    /// Vertical dashed grey lines with a label (the end of the transient).
    vlines: Vec<(f64, String)>,
    /// Short facts drawn above the panel (and listed in the figure's caption).
    notes: Vec<String>,
}

impl Panel {
    fn new(y_desc: impl Into<String>, lines: Vec<Line>) -> Self {
        Panel {
            y_desc: y_desc.into(),
            lines,
            markers: Vec::new(),
            y_scale: YScale::Linear,
            x_window: None,
            y_window: None,
            vlines: Vec::new(),
            notes: Vec::new(),
        }
    }
}

struct Spec {
    title: String,
    size: (u32, u32),
    x_desc: &'static str,
    panels: Vec<Panel>,
    /// Same metres per pixel on both axes (the x–y plane); each panel then has its own ranges.
    equal_aspect: bool,
}

type Extract = fn(&LogRow) -> f64;

/// Whether a signal is the NN controller's (those the NN weights figure draws, and the rest of
/// its diagnostics, which no figure draws).
fn is_nn_signal(name: &str) -> bool {
    wmr_core::control::nn::NN_SIGNALS.iter().any(|s| s.name == name)
}

/// The value of the series' signal `name` in a row (NaN when the series has no such signal).
fn signal_of<'s>(s: &Series<'_>, name: &str) -> Option<impl Fn(&LogRow) -> f64 + 's> {
    let i = s.signals.iter().position(|g| g.name == name)?;
    Some(move |r: &LogRow| r.signals.get(i).unwrap_or(f64::NAN))
}

/// One panel of a signal `name`, one line per series that publishes it.
fn signal_panel(y_desc: &str, series: &[(Series, Rgb)], name: &str) -> Panel {
    let lines = series
        .iter()
        .filter_map(|(s, c)| Some(series_line(s, s.rows, *c, signal_of(s, name)?)))
        .filter(|l| !l.segments.is_empty())
        .collect();
    Panel::new(y_desc, lines)
}

/// The solid, labelled line of `y(t)` of one series over `rows` (all or part of its rows).
fn series_line(s: &Series<'_>, rows: &[LogRow], colour: Rgb, y: impl Fn(&LogRow) -> f64) -> Line {
    Line {
        controller: Some(s.controller.to_string()),
        label: Some(printable(style::label(s.controller), 60)),
        colour,
        dash: Dash::Solid,
        segments: data::time_series(rows, MAX_POINTS_PER_SERIES, |r| r.t, y),
    }
}

/// The rows of a time-ordered log with `t` in `[from, to]`.
fn rows_in(rows: &[LogRow], (from, to): (f64, f64)) -> &[LogRow] {
    let a = rows.partition_point(|r| r.t < from);
    let b = rows.partition_point(|r| r.t <= to).max(a);
    &rows[a..b]
}

/// The signals of the signals figure: every name some series publishes that is not one of the
/// NN controller's, in order of first appearance.
fn other_signals<'a>(series: &[(Series<'a>, Rgb)]) -> Vec<&'a Signal> {
    let mut out: Vec<&Signal> = Vec::new();
    for sig in series.iter().flat_map(|(s, _)| s.signals.iter()) {
        if !is_nn_signal(sig.name) && !out.iter().any(|o| o.name == sig.name) {
            out.push(sig);
        }
    }
    out
}

/// One panel of `y(t)` per series.
fn time_panel(y_desc: &str, series: &[(Series, Rgb)], y: Extract) -> Panel {
    let lines = series.iter().map(|(s, c)| series_line(s, s.rows, *c, y)).filter(|l| !l.segments.is_empty()).collect();
    Panel::new(y_desc, lines)
}

/// `y(t)` after the transient only, with the axes fitted to that part; `None` when there is
/// no transient or no finite value after it.
fn zoom_panel(y_desc: &str, series: &[(Series, Rgb)], y: Extract, tr: &Transient) -> Option<Panel> {
    let window = tr.after()?;
    let lines: Vec<Line> =
        series.iter().map(|(s, c)| series_line(s, rows_in(s.rows, window), *c, y)).filter(|l| !l.segments.is_empty()).collect();
    if lines.is_empty() {
        return None;
    }
    let mut p = Panel::new(format!("{y_desc}, zoom"), lines);
    p.x_window = Some(window);
    p.notes.push(format!("zoom: t ≥ {} s, after the transient", short(window.0)));
    Some(p)
}

/// `‖(e_x, e_y)‖` on a logarithmic axis (zeros drawn at the floor), the end of the transient
/// marked; `None` when no value is positive.
fn position_error_log_panel(series: &[(Series, Rgb)], tr: &Transient) -> Option<Panel> {
    let mut p = time_panel("‖(e_x, e_y)‖ [m], log", series, |r| r.error[0].hypot(r.error[1]));
    let YScale::Log { floor } = forced_log(&p.lines)? else { return None };
    p.y_scale = YScale::Log { floor };
    p.lines.iter_mut().flat_map(|l| l.segments.iter_mut().flatten()).for_each(|pt| pt.1 = pt.1.max(floor));
    if let Some((end, _)) = tr.after() {
        p.vlines.push((end, "transient end".into()));
    }
    Some(p)
}

/// The torque panels: `τ_R` and `τ_L` over the whole run with the y-axis fitted to the part
/// after the transient (the rest clipped, and said so), and, when something was clipped, the
/// transient at full range (`τ_R` solid, `τ_L` dashed).
fn torque_panels(series: &[(Series, Rgb)], tr: &Transient) -> Vec<Panel> {
    let mut panels = vec![time_panel("τ_R [N·m]", series, |r| r.torque[0]), time_panel("τ_L [N·m]", series, |r| r.torque[1])];
    let (Some(after), Some(during)) = (tr.after(), tr.during()) else { return panels };
    let mut clipped = false;
    for (k, p) in panels.iter_mut().enumerate() {
        let steady = data::bounds(series.iter().flat_map(|(s, _)| rows_in(s.rows, after).iter().map(move |r| r.torque[k])));
        let all = data::bounds(p.lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|pt| pt.1));
        let (Some(steady), Some((lo, hi))) = (steady, all) else { continue };
        let w = padded(Some(steady), true);
        if lo < w.start || hi > w.end {
            clipped = true;
            p.y_window = Some((w.start, w.end));
            for l in &mut p.lines {
                l.segments = data::clip_y(&l.segments, w.start, w.end);
            }
            let peak = if hi - w.end > w.start - lo { hi } else { lo };
            p.notes.push(format!(
                "{} axis fitted to t ≥ {} s; the transient reaches {} N·m (last panel)",
                if k == 0 { "τ_R" } else { "τ_L" },
                short(after.0),
                short(peak)
            ));
        }
    }
    if clipped {
        let mut lines = Vec::new();
        for (s, c) in series {
            let rows = rows_in(s.rows, during);
            let mut r = series_line(s, rows, *c, |r| r.torque[0]);
            let mut l = series_line(s, rows, *c, |r| r.torque[1]);
            (l.dash, l.label) = (Dash::Dashed, None);
            r.segments.retain(|seg| !seg.is_empty());
            lines.extend([r, l].into_iter().filter(|l| !l.segments.is_empty()));
        }
        let mut p = Panel::new("τ_R solid, τ_L dashed [N·m]", lines);
        p.x_window = Some(during);
        p.notes.push(format!("the transient, t ≤ {} s, at full range", short(during.1)));
        panels.push(p);
    }
    panels
}

/// The spec of a figure and the controllers it draws, or `None` when there is nothing to draw.
fn build(kind: FigureKind, scenario: &str, series: &[(Series, Rgb)], tr: &Transient) -> Option<(Spec, Vec<String>)> {
    let panels = match kind {
        FigureKind::Trajectory => std::iter::once(trajectory_panel(series)).chain(magnified_panel(series, tr)).collect(),
        FigureKind::VelocityErrors => {
            let ev: Extract = |r| r.e_c[0];
            let ew: Extract = |r| r.e_c[1];
            let mut p = vec![time_panel("e_v [m/s]", series, ev), time_panel("e_ω [rad/s]", series, ew)];
            if p.iter().any(|p| !p.lines.is_empty()) {
                p.extend(zoom_panel("e_v [m/s]", series, ev, tr));
                p.extend(zoom_panel("e_ω [rad/s]", series, ew, tr));
            }
            p
        }
        FigureKind::PostureErrors => {
            let mut p = vec![
                time_panel("e_x [m]", series, |r| r.error[0]),
                time_panel("e_y [m]", series, |r| r.error[1]),
                time_panel("e_θ [rad]", series, |r| r.error[2]),
            ];
            p.extend(position_error_log_panel(series, tr));
            p
        }
        FigureKind::NnWeights => vec![
            signal_panel("Ŵ[1][0] (unit 1 → force)", series, "nn_w_1_0"),
            signal_panel("Ŵ[2][1] (unit 2 → torque)", series, "nn_w_2_1"),
            norm_panel(series),
        ],
        FigureKind::Signals => other_signals(series)
            .into_iter()
            .map(|sig| {
                let unit = if sig.unit.is_empty() || sig.unit == "1" { String::new() } else { format!(" [{}]", sig.unit) };
                signal_panel(&printable(&format!("{}{unit}", sig.name), 60), series, sig.name)
            })
            .collect(),
        FigureKind::Torques => torque_panels(series, tr),
        FigureKind::Lyapunov => {
            let mut p = time_panel("V₁ [m²]", series, |r| r.v1);
            p.y_scale = log_scale_for(&p.lines);
            if let YScale::Log { floor } = p.y_scale {
                p.lines.iter_mut().flat_map(|l| l.segments.iter_mut().flatten()).for_each(|pt| pt.1 = pt.1.max(floor));
            }
            vec![p]
        }
        FigureKind::BoxPlots | FigureKind::Pareto | FigureKind::Forest => return None,
    };
    let panels: Vec<Panel> = panels;
    let drawn: Vec<String> = series
        .iter()
        .map(|(s, _)| s.controller)
        .filter(|name| panels.iter().flat_map(|p| &p.lines).any(|l| l.controller.as_deref() == Some(*name)))
        .fold(Vec::new(), |mut acc, name| {
            if !acc.iter().any(|a| a == name) {
                acc.push(name.to_string());
            }
            acc
        });
    if drawn.is_empty() {
        return None;
    }
    let (size, x_desc) = match kind {
        FigureKind::Trajectory => ((TRAJECTORY_SIZE.0, TITLE_HEIGHT + (TRAJECTORY_SIZE.1 - TITLE_HEIGHT) * panels.len() as u32), "x [m]"),
        _ => ((WIDTH, TITLE_HEIGHT + PANEL_HEIGHT * panels.len().max(2) as u32), TIME_DESC),
    };
    let title = format!("{} — {}", printable(scenario, 80), kind.title());
    Some((Spec { title, size, x_desc, panels, equal_aspect: kind == FigureKind::Trajectory }, drawn))
}

/// A number with three significant digits for notes: `12.3`, `0.0456`, `2.5e-6`.
pub(crate) fn short(v: f64) -> String {
    format_number(v)
}

/// Reference path (from the first series that has one) and each robot's path, with start dots.
fn trajectory_panel(series: &[(Series, Rgb)]) -> Panel {
    let mut lines = Vec::new();
    let reference = series
        .iter()
        .map(|(s, _)| data::path(s.rows, MAX_POINTS_PER_SERIES, |r| (r.ref_pose[0], r.ref_pose[1])))
        .find(|segs| !segs.is_empty());
    if let Some(segments) = reference {
        lines.push(Line { controller: None, label: Some("reference".into()), colour: style::REFERENCE, dash: Dash::Dashed, segments });
    }
    let mut markers = Vec::new();
    for (s, c) in series {
        let segments = data::path(s.rows, MAX_POINTS_PER_SERIES, |r| (r.pose[0], r.pose[1]));
        if let Some(first) = segments.first().and_then(|seg| seg.first()) {
            markers.push((*first, *c));
            let (controller, label) = (Some(s.controller.to_string()), Some(printable(style::label(s.controller), 60)));
            lines.push(Line { controller, label, colour: *c, dash: Dash::Solid, segments });
        }
    }
    let mut p = Panel::new("y [m]", lines);
    p.markers = markers;
    p
}

/// Fraction of the path's size the largest steady-state error is magnified to.
const MAGNIFIED_FRACTION: f64 = 0.05;

/// The magnification `k` of the error panel: the largest power of ten times 1, 2 or 5 with
/// `k · max_error ≤ MAGNIFIED_FRACTION · size`, or `None` when that is below 2 (the error is
/// visible at full scale) or there is no error.
fn magnification(max_error: f64, size: f64) -> Option<f64> {
    if !(max_error > 0.0 && size > 0.0 && max_error.is_finite() && size.is_finite()) {
        return None;
    }
    let want = MAGNIFIED_FRACTION * size / max_error;
    let p = 10f64.powf(want.log10().floor());
    let k = [5.0, 2.0, 1.0].into_iter().map(|m| m * p).find(|k| *k <= want * (1.0 + 1e-9))?;
    (k >= 2.0 && k.is_finite()).then_some(k)
}

/// After the transient: the reference and, per robot, `reference + k · (position −
/// reference)`, so errors too small to see at full scale show; `None` where the paths are
/// already apart at full scale (k < 2), or there is no reference.
fn magnified_panel(series: &[(Series, Rgb)], tr: &Transient) -> Option<Panel> {
    let window = tr.after()?;
    let err = |r: &LogRow| (r.pose[0] - r.ref_pose[0]).hypot(r.pose[1] - r.ref_pose[1]);
    let max_error = data::bounds(series.iter().flat_map(|(s, _)| rows_in(s.rows, window).iter().map(err)))?.1;
    let extent = data::bounds(series.iter().flat_map(|(s, _)| s.rows.iter().map(|r| r.ref_pose[0])))
        .zip(data::bounds(series.iter().flat_map(|(s, _)| s.rows.iter().map(|r| r.ref_pose[1]))))
        .map(|(x, y)| (x.1 - x.0).max(y.1 - y.0))?;
    let k = magnification(max_error, extent)?;
    let mut lines = Vec::new();
    let reference = series
        .iter()
        .map(|(s, _)| data::path(rows_in(s.rows, window), MAX_POINTS_PER_SERIES, |r| (r.ref_pose[0], r.ref_pose[1])))
        .find(|segs| !segs.is_empty())?;
    lines.push(Line {
        controller: None,
        label: Some("reference".into()),
        colour: style::REFERENCE,
        dash: Dash::Dashed,
        segments: reference,
    });
    for (s, c) in series {
        let segments = data::path(rows_in(s.rows, window), MAX_POINTS_PER_SERIES, |r| {
            (r.ref_pose[0] + k * (r.pose[0] - r.ref_pose[0]), r.ref_pose[1] + k * (r.pose[1] - r.ref_pose[1]))
        });
        if !segments.is_empty() {
            let (controller, label) = (Some(s.controller.to_string()), Some(printable(style::label(s.controller), 60)));
            lines.push(Line { controller, label, colour: *c, dash: Dash::Solid, segments });
        }
    }
    let mut p = Panel::new("y [m], error magnified", lines);
    p.notes.push(format!(
        "error ×{k:.0}: reference + {k:.0} × (position − reference), t ≥ {} s (largest error {} m)",
        short(window.0),
        short(max_error)
    ));
    Some(p)
}

/// ‖Ŵ‖ (solid) and ‖V̂‖ (dashed) of each series that publishes them; the legend lists the
/// controllers once.
fn norm_panel(series: &[(Series, Rgb)]) -> Panel {
    let mut lines = Vec::new();
    for (s, c) in series {
        for (dash, name) in [(Dash::Solid, "nn_w_norm"), (Dash::Dashed, "nn_v_norm")] {
            let Some(y) = signal_of(s, name) else { continue };
            let segments = data::time_series(s.rows, MAX_POINTS_PER_SERIES, |r| r.t, y);
            lines.push(Line { controller: Some(s.controller.to_string()), label: None, colour: *c, dash, segments });
        }
    }
    lines.retain(|l| !l.segments.is_empty());
    Panel::new("‖Ŵ‖ solid, ‖V‖ dashed", lines)
}

/// Logarithmic when every value is ≥ 0, some > 0, and the positive ones span ≥ 2 decades.
fn log_scale_for(lines: &[Line]) -> YScale {
    match forced_log(lines) {
        Some(YScale::Log { floor }) => {
            let hi = data::bounds(lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|p| p.1)).map_or(0.0, |b| b.1);
            let min_pos = data::bounds(lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|p| p.1).filter(|y| *y > 0.0));
            if min_pos.is_some_and(|b| hi / b.0 >= 100.0) {
                YScale::Log { floor }
            } else {
                YScale::Linear
            }
        }
        _ => YScale::Linear,
    }
}

/// A logarithmic scale for values that are all ≥ 0 with some > 0: the floor is the smallest
/// positive value, but at least 10⁻¹⁰ × the largest. `None` otherwise.
fn forced_log(lines: &[Line]) -> Option<YScale> {
    let ys = || lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|p| p.1);
    let (lo, hi) = data::bounds(ys())?;
    let min_pos = data::bounds(ys().filter(|y| *y > 0.0))?.0;
    (lo >= 0.0).then_some(YScale::Log { floor: min_pos.max(hi * 1e-10) })
}

// ---------------------------------------------------------------------------------------------
// Drawing

impl Drawing for Spec {
    fn size(&self) -> (u32, u32) {
        self.size
    }
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw(root, self)
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, spec: &Spec) -> Result<(), String> {
    let body = root.titled(&spec.title, font(22.0)).map_err(|e| e.to_string())?;
    let body = legend_strip(&body, &legend_entries(spec))?;
    let areas = body.split_evenly((spec.panels.len().max(1), 1));
    let xs_of = |p: &Panel| p.lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|pt| pt.0).collect::<Vec<_>>();
    let shared_x = padded(data::bounds(spec.panels.iter().filter(|p| p.x_window.is_none()).flat_map(xs_of)), spec.equal_aspect);
    let last = spec.panels.len().saturating_sub(1);
    for (i, (panel, area)) in spec.panels.iter().zip(&areas).enumerate() {
        let y_bounds = data::bounds(panel.lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|p| p.1));
        // A zoomed panel labels its own time axis: it differs from the one below it.
        let x_desc = if i == last || panel.x_window.is_some() || spec.equal_aspect { spec.x_desc } else { "" };
        let x_range = match panel.x_window {
            Some((a, b)) => padded(Some((a, b)), false),
            None if spec.equal_aspect => padded(data::bounds(xs_of(panel).into_iter()), true),
            None => shared_x.clone(),
        };
        let caption = panel.notes.join("; ");
        match panel.y_scale {
            YScale::Log { floor } => {
                let (lo, hi) = y_bounds.unwrap_or((floor, floor * 10.0));
                let (lo, hi) = (lo.max(floor) / 1.5, hi.max(lo * 10.0) * 1.5);
                let fmt = tick_formatter(lo, hi, true);
                draw_panel(area, panel, &caption, x_range, (lo..hi).log_scale(), (lo, hi), x_desc, fmt)?;
            }
            YScale::Linear => {
                let mut x = x_range;
                let mut y = match panel.y_window {
                    Some((a, b)) => a..b,
                    None => padded(y_bounds, true),
                };
                if spec.equal_aspect {
                    let (pw, ph) = plot_size(area, &caption)?;
                    equalise(&mut x, &mut y, pw, ph);
                }
                let fmt = tick_formatter(y.start, y.end, false);
                let span = (y.start, y.end);
                draw_panel(area, panel, &caption, x, y, span, x_desc, fmt)?;
            }
        }
    }
    Ok(())
}

/// Each labelled line of a spec once, in order.
fn legend_entries(spec: &Spec) -> Vec<LegendEntry> {
    let mut entries: Vec<LegendEntry> = Vec::new();
    for l in spec.panels.iter().flat_map(|p| &p.lines) {
        if let Some(label) = l.label.as_deref() {
            if !entries.iter().any(|e| e.label == label) {
                entries.push(LegendEntry { label: label.to_string(), colour: l.colour, swatch: Swatch::Line(l.dash) });
            }
        }
    }
    entries
}

#[allow(clippy::too_many_arguments)]
fn draw_panel<DB, Y>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    caption: &str,
    x: Range<f64>,
    y: Y,
    y_span: (f64, f64),
    x_desc: &str,
    y_fmt: impl Fn(&f64) -> String,
) -> Result<(), String>
where
    DB: DrawingBackend,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let x_fmt = tick_formatter(x.start, x.end, false);
    let mut chart = chart_builder(area, caption).build_cartesian_2d(x, y).map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(panel.y_desc.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(font(14.0))
        .axis_desc_style(font(16.0))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .x_labels(10)
        .y_labels(6)
        .draw()
        .map_err(err)?;
    let grey = ShapeStyle::from(RGBColor(120, 120, 120)).stroke_width(1);
    for (xv, label) in &panel.vlines {
        chart.draw_series(DashedLineSeries::new([(*xv, y_span.0), (*xv, y_span.1)], 6, 5, grey)).map_err(err)?;
        let style = font(13.0).color(&RGBColor(90, 90, 90)).pos(Pos::new(HPos::Left, VPos::Top));
        chart.draw_series(std::iter::once(EmptyElement::at((*xv, y_span.1)) + Text::new(label.clone(), (4, 4), style))).map_err(err)?;
    }
    for line in &panel.lines {
        let shape = ShapeStyle::from(rgb(line.colour)).stroke_width(LINE_WIDTH);
        for seg in &line.segments {
            match line.dash {
                Dash::Solid => polyline(area, seg.iter().map(|p| chart.backend_coord(p)), shape),
                Dash::Dashed => chart.draw_series(DashedLineSeries::new(seg.iter().copied(), 9, 6, shape)).map(|_| ()).map_err(err),
            }?;
        }
    }
    chart.draw_series(panel.markers.iter().map(|(p, c)| Circle::new(*p, 5, ShapeStyle::from(rgb(*c)).filled()))).map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magnification_is_a_1_2_5_step_at_most_five_percent() {
        assert_eq!(magnification(1e-3, 3.0), Some(100.0)); // 5 % of 3 m / 1 mm = 150 → 100
        assert_eq!(magnification(1e-6, 3.0), Some(1e5)); // 150 000 → 100 000
        assert_eq!(magnification(4e-4, 3.0), Some(200.0)); // 375 → 200
        assert_eq!(magnification(1e-4, 3.0), Some(1000.0)); // 1500 → 1000
        assert_eq!(magnification(0.05, 3.0), Some(2.0)); // 3 → 2
        assert_eq!(magnification(0.1, 3.0), None); // 1.5 < 2
        assert_eq!(magnification(0.0, 3.0), None);
        assert_eq!(magnification(f64::NAN, 3.0), None);
    }

    #[test]
    fn log_scale_only_for_positive_data_over_two_decades() {
        let line = |ys: &[f64]| Line {
            controller: None,
            label: None,
            colour: style::REFERENCE,
            dash: Dash::Solid,
            segments: vec![ys.iter().enumerate().map(|(i, y)| (i as f64, *y)).collect()],
        };
        assert!(matches!(log_scale_for(&[line(&[1.0, 1e-3, 0.0])]), YScale::Log { .. }));
        assert!(matches!(log_scale_for(&[line(&[1.0, 0.5])]), YScale::Linear));
        assert!(matches!(log_scale_for(&[line(&[1.0, -1e-3])]), YScale::Linear));
        assert!(matches!(log_scale_for(&[line(&[0.0, 0.0])]), YScale::Linear));
    }
}
