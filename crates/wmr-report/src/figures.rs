//! The figures of one scenario (the seed's Figs. 8–16), drawn with plotters to SVG and PNG.
//!
//! Each figure is first turned into a [`Spec`] — panels of decimated polylines with their
//! labels, colours and axis scales — once, and the spec is then drawn on both backends.

use crate::data::{self, Segments};
use crate::style::{self, Rgb};
use crate::{file_stem, write_atomic, ReportError, Series};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use wmr_core::control::Signal;
use wmr_sim::log::LogRow;

/// Most points drawn per series and panel; longer logs are decimated (min/max per bucket for
/// time series, a stride for x–y paths), so a 120 s × 1 kHz run draws as fast as a short one.
pub const MAX_POINTS_PER_SERIES: usize = 4000;

/// The embedded font: DejaVu Sans, subset to Latin, Greek, punctuation, sub/superscripts and a
/// few math symbols (`assets/README.md`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");

/// The family name the font is registered under. PNG text is drawn with the embedded font; SVG
/// text names this list as its CSS `font-family`, so a viewer without DejaVu Sans falls back to
/// its own sans-serif font.
const FONT_FAMILY: &str = "DejaVu Sans, Verdana, sans-serif";

const TIME_DESC: &str = "t [s]";
const WIDTH: u32 = 1100;
const PANEL_HEIGHT: u32 = 280;
const TITLE_HEIGHT: u32 = 40;
const TRAJECTORY_SIZE: (u32, u32) = (960, 860);
const LINE_WIDTH: u32 = 2;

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
}

impl FigureKind {
    /// All kinds, in the order [`write_figures`] draws them.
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
    /// `posture_errors`, `nn_weights`, `torques`, `lyapunov`, `signals`.
    pub fn slug(self) -> &'static str {
        match self {
            FigureKind::Trajectory => "trajectory",
            FigureKind::VelocityErrors => "velocity_errors",
            FigureKind::PostureErrors => "posture_errors",
            FigureKind::NnWeights => "nn_weights",
            FigureKind::Torques => "torques",
            FigureKind::Lyapunov => "lyapunov",
            FigureKind::Signals => "signals",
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
        }
    }

    /// The seed paper's figures this one corresponds to, if any.
    pub fn seed_figures(self) -> Option<&'static str> {
        match self {
            FigureKind::Trajectory => Some("Figs. 8, 11, 13"),
            FigureKind::VelocityErrors => Some("Figs. 9, 15"),
            FigureKind::PostureErrors => Some("Fig. 14"),
            FigureKind::NnWeights => Some("Figs. 10, 12, 16"),
            FigureKind::Torques | FigureKind::Lyapunov | FigureKind::Signals => None,
        }
    }

    /// One sentence on what is plotted, for captions.
    pub fn description(self) -> &'static str {
        match self {
            FigureKind::Trajectory => {
                "Path of point A of each robot against the reference path (dashed), same scale on both axes; dots mark the starts."
            }
            FigureKind::VelocityErrors => {
                "Velocity-loop errors e_c = v_c − ν: forward speed e_v (m/s) and yaw rate e_ω (rad/s)."
            }
            FigureKind::PostureErrors => "Tracking errors of the true pose in the robot frame: e_x, e_y (m) and e_θ (rad).",
            FigureKind::NnWeights => {
                "Output weights Ŵ[1][0] (hidden unit 1 → force) and Ŵ[2][1] (hidden unit 2 → yaw torque), and the Frobenius norms ‖Ŵ‖ (solid) and ‖V̂‖ (dashed)."
            }
            FigureKind::Torques => "Wheel torques delivered by the actuators, right τ_R and left τ_L (N·m).",
            FigureKind::Lyapunov => {
                "Kinematic Lyapunov function V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y (m²); logarithmic axis when it spans two decades or more."
            }
            FigureKind::Signals => {
                "The controller's own published signals (other than the NN weights), one panel per signal."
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
}

/// Draws every figure of a scenario into `dir` (created if needed), as
/// `{stem}.svg` and `{stem}.png` with `stem = file_stem(scenario, kind)`, e.g.
/// `circle_trajectory.svg`, `circle_velocity_errors.png`.
///
/// A figure with nothing to draw is not written: the NN weights when no series has NN data,
/// the velocity errors when every `e_c` is NaN (open-loop runs), anything when `series` is
/// empty. Non-finite values are gaps in the lines. Files are written atomically.
pub fn write_figures(dir: &Path, scenario: &str, series: &[Series]) -> Result<Vec<Figure>, ReportError> {
    fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir { path: dir.to_path_buf(), source })?;
    let colours = style::colours(series.iter().map(|s| s.controller));
    let coloured: Vec<(Series, Rgb)> = series.iter().copied().zip(colours).collect();
    let mut out = Vec::new();
    let mut write = |kind: FigureKind, stem: String, spec: Spec, drawn: Vec<String>| -> Result<(), ReportError> {
        let svg_path = dir.join(format!("{stem}.svg"));
        let png_path = dir.join(format!("{stem}.png"));
        write_atomic(&svg_path, render_svg(&spec, &svg_path)?.as_bytes())?;
        write_atomic(&png_path, &render_png(&spec, &png_path)?)?;
        out.push(Figure { kind, svg: svg_path, png: png_path, title: spec.title, series: drawn });
        Ok(())
    };
    for kind in FigureKind::ALL {
        if kind == FigureKind::Signals {
            // One figure per controller: each has its own signals (a figure of every signal of
            // nine controllers would be dozens of panels tall).
            for one in &coloured {
                if let Some((mut spec, drawn)) = build(kind, scenario, std::slice::from_ref(one)) {
                    let name = one.0.controller;
                    spec.title = format!("{} — {} signals", printable(scenario, 80), printable(style::label(name), 60));
                    write(kind, format!("{}_{}", file_stem(scenario, kind), wmr_sim::io::sanitize(name)), spec, drawn)?;
                }
            }
            continue;
        }
        if let Some((spec, drawn)) = build(kind, scenario, &coloured) {
            write(kind, file_stem(scenario, kind), spec, drawn)?;
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Specs

#[derive(Clone, Copy, PartialEq)]
enum Dash {
    Solid,
    Dashed,
}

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
}

struct Spec {
    title: String,
    size: (u32, u32),
    x_desc: &'static str,
    panels: Vec<Panel>,
    /// Same metres per pixel on both axes (the x–y plane).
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
    let lines =
        series.iter().filter_map(|(s, c)| Some(series_line(s, *c, signal_of(s, name)?))).filter(|l| !l.segments.is_empty()).collect();
    Panel { y_desc: y_desc.to_string(), lines, markers: Vec::new(), y_scale: YScale::Linear }
}

/// The solid, labelled line of `y(t)` of one series.
fn series_line(s: &Series<'_>, colour: Rgb, y: impl Fn(&LogRow) -> f64) -> Line {
    Line {
        controller: Some(s.controller.to_string()),
        label: Some(printable(style::label(s.controller), 60)),
        colour,
        dash: Dash::Solid,
        segments: data::time_series(s.rows, MAX_POINTS_PER_SERIES, |r| r.t, y),
    }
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
    let lines = series.iter().map(|(s, c)| series_line(s, *c, y)).filter(|l| !l.segments.is_empty()).collect();
    Panel { y_desc: y_desc.to_string(), lines, markers: Vec::new(), y_scale: YScale::Linear }
}

/// The spec of a figure and the controllers it draws, or `None` when there is nothing to draw.
fn build(kind: FigureKind, scenario: &str, series: &[(Series, Rgb)]) -> Option<(Spec, Vec<String>)> {
    let panels = match kind {
        FigureKind::Trajectory => vec![trajectory_panel(series)],
        FigureKind::VelocityErrors => vec![time_panel("e_v [m/s]", series, |r| r.e_c[0]), time_panel("e_ω [rad/s]", series, |r| r.e_c[1])],
        FigureKind::PostureErrors => vec![
            time_panel("e_x [m]", series, |r| r.error[0]),
            time_panel("e_y [m]", series, |r| r.error[1]),
            time_panel("e_θ [rad]", series, |r| r.error[2]),
        ],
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
        FigureKind::Torques => vec![time_panel("τ_R [N·m]", series, |r| r.torque[0]), time_panel("τ_L [N·m]", series, |r| r.torque[1])],
        FigureKind::Lyapunov => {
            let mut p = time_panel("V₁ [m²]", series, |r| r.v1);
            p.y_scale = log_scale_for(&p.lines);
            if let YScale::Log { floor } = p.y_scale {
                p.lines.iter_mut().flat_map(|l| l.segments.iter_mut().flatten()).for_each(|pt| pt.1 = pt.1.max(floor));
            }
            vec![p]
        }
    };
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
        FigureKind::Trajectory => (TRAJECTORY_SIZE, "x [m]"),
        _ => ((WIDTH, TITLE_HEIGHT + PANEL_HEIGHT * panels.len().max(2) as u32), TIME_DESC),
    };
    let title = format!("{} — {}", printable(scenario, 80), kind.title());
    Some((Spec { title, size, x_desc, panels, equal_aspect: kind == FigureKind::Trajectory }, drawn))
}

/// User text for drawing: at most `max` characters, control characters (not allowed in SVG's
/// XML) replaced by U+FFFD.
fn printable(s: &str, max: usize) -> String {
    s.chars().take(max).map(|c| if c.is_control() { '\u{fffd}' } else { c }).collect()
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
    Panel { y_desc: "y [m]".into(), lines, markers, y_scale: YScale::Linear }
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
    Panel { y_desc: "‖Ŵ‖ solid, ‖V‖ dashed".into(), lines, markers: Vec::new(), y_scale: YScale::Linear }
}

/// Logarithmic when every value is ≥ 0, some > 0, and the positive ones span ≥ 2 decades.
fn log_scale_for(lines: &[Line]) -> YScale {
    let ys = || lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|p| p.1);
    let Some((lo, hi)) = data::bounds(ys()) else {
        return YScale::Linear;
    };
    let min_pos = data::bounds(ys().filter(|y| *y > 0.0)).map(|b| b.0);
    match min_pos {
        Some(mp) if lo >= 0.0 && hi / mp >= 100.0 => YScale::Log { floor: mp.max(hi * 1e-10) },
        _ => YScale::Linear,
    }
}

// ---------------------------------------------------------------------------------------------
// Drawing

fn register_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font(FONT_FAMILY, FontStyle::Bold, FONT).is_ok()
    })
}

fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font()).color(&BLACK)
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn render_svg(spec: &Spec, path: &Path) -> Result<String, ReportError> {
    if !register_font() {
        return Err(ReportError::Font { path: path.to_path_buf() });
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, spec.size).into_drawing_area();
        draw(&root, spec).and_then(|()| root.present().map_err(|e| e.to_string()))
    }
    .map_err(|message| ReportError::Render { path: path.to_path_buf(), message })?;
    Ok(svg)
}

fn render_png(spec: &Spec, path: &Path) -> Result<Vec<u8>, ReportError> {
    if !register_font() {
        return Err(ReportError::Font { path: path.to_path_buf() });
    }
    let (w, h) = spec.size;
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let backend = BitMapBackend::with_buffer_and_format(&mut pixels, spec.size)
            .map_err(|e| ReportError::Render { path: path.to_path_buf(), message: e.to_string() })?;
        let root: DrawingArea<BitMapBackend, Shift> = backend.into_drawing_area();
        draw(&root, spec).and_then(|()| root.present().map_err(|e| e.to_string()))
    }
    .map_err(|message| ReportError::Render { path: path.to_path_buf(), message })?;
    let encode = |pixels: &[u8]| -> Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        let mut writer = enc.write_header()?;
        writer.write_image_data(pixels)?;
        writer.finish()?;
        Ok(out)
    };
    encode(&pixels).map_err(|e| ReportError::Encode { path: path.to_path_buf(), message: e.to_string() })
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, spec: &Spec) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let body = root.titled(&spec.title, font(22.0)).map_err(|e| e.to_string())?;
    let body = legend_strip(&body, spec)?;
    let areas = body.split_evenly((spec.panels.len().max(1), 1));
    let x_range = padded(
        data::bounds(spec.panels.iter().flat_map(|p| p.lines.iter()).flat_map(|l| l.segments.iter().flatten()).map(|p| p.0)),
        spec.equal_aspect,
    );
    let last = spec.panels.len().saturating_sub(1);
    for (i, (panel, area)) in spec.panels.iter().zip(&areas).enumerate() {
        let y_bounds = data::bounds(panel.lines.iter().flat_map(|l| l.segments.iter().flatten()).map(|p| p.1));
        let x_desc = if i == last { spec.x_desc } else { "" };
        match panel.y_scale {
            YScale::Log { floor } => {
                let (lo, hi) = y_bounds.unwrap_or((floor, floor * 10.0));
                let (lo, hi) = (lo.max(floor) / 1.5, hi.max(lo * 10.0) * 1.5);
                draw_panel(area, panel, x_range.clone(), (lo..hi).log_scale(), x_desc, tick_formatter(lo, hi, true))?;
            }
            YScale::Linear => {
                let mut x = x_range.clone();
                let mut y = padded(y_bounds, true);
                if spec.equal_aspect {
                    let (pw, ph) = plot_size(area)?;
                    equalise(&mut x, &mut y, pw, ph);
                }
                let fmt = tick_formatter(y.start, y.end, false);
                draw_panel(area, panel, x, y, x_desc, fmt)?;
            }
        }
    }
    Ok(())
}

const LEGEND_FONT: f64 = 15.0;
const LEGEND_ROW: i32 = 24;
const SWATCH: i32 = 26;

/// Draws the figure's legend (each labelled line once, in order) in rows under the title and
/// returns the area left for the panels. A legend outside the panels never hides data.
fn legend_strip<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, spec: &Spec) -> Result<DrawingArea<DB, Shift>, String> {
    let mut entries: Vec<(&str, Rgb, Dash)> = Vec::new();
    for l in spec.panels.iter().flat_map(|p| &p.lines) {
        if let Some(label) = l.label.as_deref() {
            if !entries.iter().any(|e| e.0 == label) {
                entries.push((label, l.colour, l.dash));
            }
        }
    }
    if entries.is_empty() {
        return Ok(area.clone());
    }
    let style = font(LEGEND_FONT);
    let (width, _) = area.dim_in_pixel();
    let max_row = i32::try_from(width).unwrap_or(i32::MAX).saturating_sub(60);
    // Greedy rows of (entry, width).
    let mut rows: Vec<Vec<(usize, i32)>> = vec![Vec::new()];
    let mut row_w = 0;
    for (k, (label, _, _)) in entries.iter().enumerate() {
        let (tw, _) = area.estimate_text_size(label, &style).map_err(|e| e.to_string())?;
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
            let (label, colour, dash) = entries[k];
            let shape = ShapeStyle::from(rgb(colour)).stroke_width(LINE_WIDTH + 1);
            match dash {
                Dash::Solid => strip.draw(&PathElement::new(vec![(x, y), (x + SWATCH, y)], shape)),
                Dash::Dashed => strip
                    .draw(&PathElement::new(vec![(x, y), (x + 10, y)], shape))
                    .and_then(|()| strip.draw(&PathElement::new(vec![(x + 16, y), (x + SWATCH, y)], shape))),
            }
            .map_err(|e| e.to_string())?;
            let text = Text::new(label, (x + SWATCH + 8, y), style.pos(Pos::new(HPos::Left, VPos::Center)));
            strip.draw(&text).map_err(|e| e.to_string())?;
            x += w;
        }
    }
    Ok(rest)
}

fn chart_builder<'a, 'b, DB: DrawingBackend>(area: &'a DrawingArea<DB, Shift>) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.margin(10).margin_right(24).x_label_area_size(46).y_label_area_size(86);
    b
}

/// Pixel size of the plotting area a chart on `area` gets.
fn plot_size<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> Result<(u32, u32), String> {
    let chart = chart_builder(area).build_cartesian_2d(0.0..1.0, 0.0..1.0).map_err(|e| e.to_string())?;
    Ok(chart.plotting_area().dim_in_pixel())
}

/// Widens one range so both axes have the same units per pixel, keeping both centred.
fn equalise(x: &mut Range<f64>, y: &mut Range<f64>, pw: u32, ph: u32) {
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
fn padded(b: Option<(f64, f64)>, pad: bool) -> Range<f64> {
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
fn tick_formatter(lo: f64, hi: f64, log: bool) -> impl Fn(&f64) -> String {
    let span = (hi - lo).abs();
    let big = lo.abs().max(hi.abs());
    move |v: &f64| {
        let v = *v;
        if v == 0.0 || !v.is_finite() {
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

fn draw_panel<DB, Y>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x: Range<f64>,
    y: Y,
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
    let mut chart = chart_builder(area).build_cartesian_2d(x, y).map_err(err)?;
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
    for line in &panel.lines {
        let shape = ShapeStyle::from(rgb(line.colour)).stroke_width(LINE_WIDTH);
        for seg in &line.segments {
            match line.dash {
                Dash::Solid => chart.draw_series(LineSeries::new(seg.iter().copied(), shape)),
                Dash::Dashed => chart.draw_series(DashedLineSeries::new(seg.iter().copied(), 9, 6, shape)),
            }
            .map_err(err)?;
        }
    }
    chart.draw_series(panel.markers.iter().map(|(p, c)| Circle::new(*p, 5, ShapeStyle::from(rgb(*c)).filled()))).map_err(err)?;
    Ok(())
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
