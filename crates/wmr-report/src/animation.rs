//! The report's playback as an animated GIF, for slides: every robot on the x–y plane, with
//! the reference path (dashed), each controller's trail and its body (a triangle pointing
//! along the heading θ) in the controller's colour ([`crate::style`]), the reference's current
//! point (a grey ring), a legend, and the time stamp with the playback speed.
//!
//! Frame `k` shows simulated time `t₀ + k · speed / fps` (the last one exactly the end of the
//! run), each robot interpolated linearly between its two nearest logged rows (the heading on
//! the shortest arc), as the HTML playback does. A run longer than
//! [`AnimationOptions::max_duration`] × the speed is played faster, at the smallest speed of
//! the sequence 1, 1.25, 1.5, 2, 2.5, 3, 4, 5, 6, 8 × 10ⁿ that fits: so at most
//! `max_duration × fps + 1` frames (601 at the defaults), whatever the run's length. The
//! time stamp says which speed was used.
//!
//! **Encoding.** The frames are drawn with plotters' bitmap backend (same font and colours as
//! the PNG figures) and encoded with the `gif` crate directly, not with plotters'
//! `gif_backend`: that backend writes to a file path (not atomically), quantises every frame on
//! its own with NeuQuant (a palette per frame, so a controller's colour shifts between frames,
//! slow, and it pulls in the `image` crate), and stores every frame whole. Here one global
//! palette holds the controllers' exact colours, their tints towards white and a grey ramp
//! (anti-aliased text and circles map to the nearest entry), and each frame after the first
//! stores only the rectangle that changed, with unchanged pixels transparent
//! (disposal "keep"): a 30 s playback of three robots is a few megabytes instead of tens.
//! Nothing depends on the clock, a hash order or threads, so the same input gives the same
//! bytes.

use crate::data;
use crate::figures;
use crate::plot::{self, Dash, LegendEntry, Swatch};
use crate::style::{self, Rgb};
use crate::{write_atomic, ReportError, Series};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::borrow::Cow;
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Highest frame rate, frames/s: GIF frame delays are whole hundredths of a second, and
/// browsers slow down frames shorter than 2/100 s.
pub const MAX_FPS: u32 = 50;

/// Options of [`render`] and [`write()`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnimationOptions {
    /// Frames per second, 1 to [`MAX_FPS`] (default 20).
    pub fps: u32,
    /// Simulated seconds per second of animation: 1 is real time (the default), 2 twice as
    /// fast. Must be finite and > 0.
    pub speed: f64,
    /// Longest animation, s (default 30): a run that would take longer at `speed` is played
    /// faster (module docs), which caps the number of frames at `max_duration × fps + 1`.
    pub max_duration: f64,
    /// How long the last frame stays before the animation starts again, s (default 2; 0 to
    /// 600).
    pub hold: f64,
    /// Width and height, pixels (default 960 × 540, 16:9); each 240 to 4096.
    pub size: (u32, u32),
}

impl Default for AnimationOptions {
    fn default() -> Self {
        AnimationOptions { fps: 20, speed: 1.0, max_duration: 30.0, hold: 2.0, size: (960, 540) }
    }
}

/// An encoded animation and what it holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    /// The GIF file's bytes.
    pub gif: Vec<u8>,
    /// Number of frames.
    pub frames: usize,
    /// Frames per second.
    pub fps: u32,
    /// The speed played at, simulated s per s: the requested one, or faster where the run did
    /// not fit [`AnimationOptions::max_duration`].
    pub speed: f64,
    /// Width and height, pixels.
    pub size: (u32, u32),
}

/// The animation's file name for a scenario: `"{stem}_animation.gif"`, `stem` being
/// the scenario stem of all its artefacts ([`wmr_sim::runner::scenario_stem`], as for the
/// figures, [`crate::file_stem`], and the CSV logs), e.g.
/// `circle_animation.gif` beside `circle_trajectory.png`.
///
/// ```
/// assert_eq!(wmr_report::animation::file_name("circle"), "circle_animation.gif");
/// assert!(!wmr_report::animation::file_name("../x").contains('/'));
/// ```
pub fn file_name(scenario: &str) -> String {
    format!("{}_animation.gif", wmr_sim::runner::scenario_stem(scenario))
}

/// Renders the playback of a scenario's series as a GIF (module docs). `None` when no series
/// has a finite position to draw. Errors: an option out of its range (named, with the range),
/// or a drawing failure.
pub fn render(scenario: &str, series: &[Series], options: &AnimationOptions) -> Result<Option<Animation>, ReportError> {
    let path = PathBuf::from(file_name(scenario));
    let err = |message: String| ReportError::Render { path: path.clone(), message };
    check(options).map_err(err)?;
    if !plot::register_font() {
        return Err(ReportError::Font { path });
    }
    let Some(plan) = Plan::new(scenario, series, options) else { return Ok(None) };
    encode(&plan, options).map(Some).map_err(err)
}

/// [`render`]s the playback and writes it atomically to `dir/`[`file_name`]`(scenario)`
/// (`dir` is created if needed). Returns the file and the animation, or `None` (nothing
/// written) when there is nothing to draw.
pub fn write(
    dir: &Path,
    scenario: &str,
    series: &[Series],
    options: &AnimationOptions,
) -> Result<Option<(PathBuf, Animation)>, ReportError> {
    let Some(animation) = render(scenario, series, options)? else { return Ok(None) };
    fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir { path: dir.to_path_buf(), source })?;
    let path = dir.join(file_name(scenario));
    write_atomic(&path, &animation.gif)?;
    Ok(Some((path, animation)))
}

fn check(o: &AnimationOptions) -> Result<(), String> {
    if !(1..=MAX_FPS).contains(&o.fps) {
        return Err(format!("animation fps = {}: expected a whole number from 1 to {MAX_FPS}", o.fps));
    }
    if !(o.speed.is_finite() && o.speed > 0.0) {
        return Err(format!("animation speed = {}: expected a finite number > 0", o.speed));
    }
    if !(o.max_duration.is_finite() && o.max_duration > 0.0) {
        return Err(format!("animation max_duration = {} s: expected a finite number > 0", o.max_duration));
    }
    if !(0.0..=600.0).contains(&o.hold) {
        return Err(format!("animation hold = {} s: expected 0 to 600 s", o.hold));
    }
    let (w, h) = o.size;
    if !(240..=4096).contains(&w) || !(240..=4096).contains(&h) {
        return Err(format!("animation size = {w} × {h} pixels: expected 240 to 4096 each"));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// What to draw

/// A logged sample: `[t (s), x (m), y (m), θ (rad)]`.
type Sample = [f64; 4];

/// One robot: its samples (finite times, in order) and colour.
struct Robot {
    samples: Vec<Sample>,
    colour: Rgb,
}

/// Everything the frames need, computed once.
struct Plan {
    title: String,
    legend: Vec<LegendEntry>,
    reference: Option<Vec<Sample>>,
    robots: Vec<Robot>,
    /// x and y ranges of the data (padded), m.
    extent: (Range<f64>, Range<f64>),
    /// The simulated time of each frame, s.
    times: Vec<f64>,
    /// The speed played at.
    speed: f64,
}

/// The samples of rows with a finite time.
fn samples(rows: &[crate::LogRow], pick: impl Fn(&crate::LogRow) -> [f64; 3]) -> Vec<Sample> {
    rows.iter()
        .filter(|r| r.t.is_finite())
        .map(|r| {
            let [x, y, th] = pick(r);
            [r.t, x, y, th]
        })
        .collect()
}

fn has_position(s: &[Sample]) -> bool {
    s.iter().any(|p| p[1].is_finite() && p[2].is_finite())
}

/// The smallest of 1, 1.25, 1.5, 2, 2.5, 3, 4, 5, 6, 8 × 10ⁿ that is ≥ `v` (`v` > 0, finite).
fn nice_ceil(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    [1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= v * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// The frame times and the speed: `t₀ + k · speed / fps` up to the end `t₁` (always the last
/// frame), the speed raised (to a [`nice_ceil`] value) where `(t₁ − t₀) / speed` exceeds
/// `max_duration`.
fn frame_times(t0: f64, t1: f64, o: &AnimationOptions) -> (Vec<f64>, f64) {
    let span = (t1 - t0).max(0.0);
    let mut speed = o.speed;
    if span / speed > o.max_duration {
        speed = nice_ceil(span / o.max_duration);
    }
    let step = speed / f64::from(o.fps);
    // Intervals between frames; the relative tolerance absorbs rounding of `span / step`.
    let intervals = if span > 0.0 { (span / step * (1.0 - 1e-12)).ceil() as usize } else { 0 };
    let times = (0..=intervals).map(|k| if k == intervals { t1 } else { t0 + k as f64 * step }).collect();
    (times, speed)
}

impl Plan {
    fn new(scenario: &str, series: &[Series], o: &AnimationOptions) -> Option<Plan> {
        let colours = style::colours(series.iter().map(|s| s.controller));
        let mut legend = Vec::new();
        let reference = series.iter().map(|s| samples(s.rows, |r| r.ref_pose)).find(|s| has_position(s));
        if reference.is_some() {
            legend.push(LegendEntry { label: "reference".into(), colour: style::REFERENCE, swatch: Swatch::Line(Dash::Dashed) });
        }
        let mut robots = Vec::new();
        for (s, colour) in series.iter().zip(colours) {
            let samples = samples(s.rows, |r| r.pose);
            if has_position(&samples) {
                legend.push(LegendEntry {
                    label: plot::printable(style::label(s.controller), 60),
                    colour,
                    swatch: Swatch::Line(Dash::Solid),
                });
                robots.push(Robot { samples, colour });
            }
        }
        if robots.is_empty() {
            return None;
        }
        let all = || robots.iter().flat_map(|r| r.samples.iter()).chain(reference.iter().flatten());
        let (t0, t1) = data::bounds(all().map(|p| p[0]))?;
        let xs = data::bounds(all().filter(|p| p[2].is_finite()).map(|p| p[1]))?;
        let ys = data::bounds(all().filter(|p| p[1].is_finite()).map(|p| p[2]))?;
        // As the HTML playback: 6 % of the larger side (at least 0.2 m) around the data.
        let pad = 0.06 * (xs.1 - xs.0).max(ys.1 - ys.0).max(0.2);
        let extent = (xs.0 - pad..xs.1 + pad, ys.0 - pad..ys.1 + pad);
        if !(extent.0.start.is_finite() && extent.0.end.is_finite() && extent.1.start.is_finite() && extent.1.end.is_finite()) {
            return None;
        }
        let (times, speed) = frame_times(t0, t1, o);
        let title = format!("{} — playback", plot::printable(scenario, 80));
        Some(Plan { title, legend, reference, robots, extent, times, speed })
    }
}

/// Index of the last sample with `t ≤ time`, if any.
fn index_at(s: &[Sample], time: f64) -> Option<usize> {
    s.partition_point(|p| p[0] <= time).checked_sub(1)
}

/// Position and heading at `time`, interpolated between the samples around it (the heading on
/// the shortest arc); the last sample after the end; `None` before the first sample or where
/// the position is not finite.
fn state_at(s: &[Sample], time: f64) -> Option<(usize, [f64; 3])> {
    let i = index_at(s, time)?;
    let [ti, x, y, th] = s[i];
    if !(x.is_finite() && y.is_finite()) {
        return None;
    }
    let th = if th.is_finite() { th } else { 0.0 };
    let Some(&[tj, xj, yj, thj]) = s.get(i + 1) else { return Some((i, [x, y, th])) };
    if !(tj > ti && xj.is_finite() && yj.is_finite()) {
        return Some((i, [x, y, th]));
    }
    let a = ((time - ti) / (tj - ti)).clamp(0.0, 1.0);
    let d = if thj.is_finite() { (thj - th).sin().atan2((thj - th).cos()) } else { 0.0 };
    Some((i, [x + a * (xj - x), y + a * (yj - y), th + a * d]))
}

// ---------------------------------------------------------------------------------------------
// Drawing

const TITLE_HEIGHT: u32 = 36;
const TRAIL_WIDTH: u32 = 2;
const OUTLINE: Rgb = Rgb(0x22, 0x22, 0x22);
const RING: Rgb = Rgb(0x44, 0x44, 0x44);

/// Data (m) to backend pixels, linear on each axis (the plot has equal scales).
#[derive(Clone, Copy)]
struct Map {
    x: (f64, f64),
    y: (f64, f64),
}

impl Map {
    fn px(&self, x: f64, y: f64) -> (f64, f64) {
        (self.x.0 + self.x.1 * x, self.y.0 + self.y.1 * y)
    }
    fn pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let (u, v) = self.px(x, y);
        (u.round() as i32, v.round() as i32)
    }
}

/// The parts that do not move: white, title, legend, axes with grid, the reference path.
/// Returns the data-to-pixel map of the plot.
fn draw_static<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plan: &Plan) -> Result<Map, String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let title = Text::new(plan.title.as_str(), (12, TITLE_HEIGHT as i32 / 2), plot::font(20.0).pos(Pos::new(HPos::Left, VPos::Center)));
    root.draw(&title).map_err(err)?;
    let (_, body) = root.split_vertically(TITLE_HEIGHT);
    let body = plot::legend_strip(&body, &plan.legend)?;
    let (pw, ph) = plot::plot_size(&body, "")?;
    let (mut x, mut y) = plan.extent.clone();
    plot::equalise(&mut x, &mut y, pw, ph);
    let (x_fmt, y_fmt) = (plot::tick_formatter(x.start, x.end, false), plot::tick_formatter(y.start, y.end, false));
    let mut chart = plot::chart_builder(&body, "").build_cartesian_2d(x.clone(), y.clone()).map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(plot::font(14.0))
        .axis_desc_style(plot::font(16.0))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .x_labels(10)
        .y_labels(8)
        .draw()
        .map_err(err)?;
    let (a, b) = (chart.backend_coord(&(x.start, y.start)), chart.backend_coord(&(x.end, y.end)));
    let sx = f64::from(b.0 - a.0) / (x.end - x.start);
    let sy = f64::from(b.1 - a.1) / (y.end - y.start);
    let map = Map { x: (f64::from(a.0) - sx * x.start, sx), y: (f64::from(a.1) - sy * y.start, sy) };
    if let Some(reference) = &plan.reference {
        let shape = ShapeStyle::from(plot::rgb(style::REFERENCE)).stroke_width(TRAIL_WIDTH);
        for seg in data::path(reference, figures::MAX_POINTS_PER_SERIES, |p| (p[1], p[2])) {
            chart.draw_series(DashedLineSeries::new(seg, 9, 6, shape)).map_err(err)?;
        }
    }
    Ok(map)
}

/// Draws the trail of samples `from..=to` (split where a position is not finite).
fn draw_trail<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, map: &Map, s: &[Sample], shape: ShapeStyle) -> Result<(), String> {
    for seg in s.split(|p| !(p[1].is_finite() && p[2].is_finite())) {
        if seg.len() >= 2 {
            plot::polyline(area, seg.iter().map(|p| map.pixel(p[1], p[2])), shape)?;
        }
    }
    Ok(())
}

/// The robot's body: a triangle 21 px long pointing along θ (as the HTML playback's), filled
/// with its colour and outlined in dark grey. Pixel y grows downwards, so the heading is
/// mirrored.
fn draw_body<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (cx, cy): (f64, f64),
    th: f64,
    colour: Rgb,
    scale: f64,
) -> Result<(), String> {
    let (s, c) = th.sin_cos();
    let pts: Vec<(i32, i32)> = [(13.0, 0.0), (-8.0, 7.5), (-8.0, -7.5)]
        .iter()
        .map(|&(u, v): &(f64, f64)| {
            let (u, v) = (u * scale, v * scale);
            ((cx + u * c + v * s).round() as i32, (cy - u * s + v * c).round() as i32)
        })
        .collect();
    area.draw(&Polygon::new(pts.clone(), plot::rgb(colour).filled())).map_err(|e| e.to_string())?;
    let mut closed = pts;
    closed.push(closed[0]);
    area.draw(&PathElement::new(closed, ShapeStyle::from(plot::rgb(OUTLINE)).stroke_width(1))).map_err(|e| e.to_string())
}

/// `t = 12.35 s (real time)` or `t = 12.35 s (2.5× real time)`.
fn time_stamp(t: f64, speed: f64) -> String {
    if speed == 1.0 {
        format!("t = {t:.2} s (real time)")
    } else {
        // Shortest round trip of the speed to 4 significant digits: `2`, `2.5`, `1.333`.
        format!("t = {t:.2} s ({}× real time)", plot::format_number(speed).parse::<f64>().unwrap_or(speed))
    }
}

/// Draws what moves at `time` onto a frame that already holds the static parts and the trails
/// up to the previous frame: the piece of each trail from its last sample to the robot, the
/// reference's current point, the robots and the time stamp.
fn draw_moving<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plan: &Plan, map: &Map, time: f64) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (w, _) = root.dim_in_pixel();
    let scale = (f64::from(w) / 960.0).clamp(0.6, 3.0);
    let mut bodies = Vec::new();
    for r in &plan.robots {
        let Some((i, [x, y, th])) = state_at(&r.samples, time) else { continue };
        let shape = ShapeStyle::from(plot::rgb(r.colour)).stroke_width(TRAIL_WIDTH);
        let last = r.samples[i];
        plot::polyline(root, [map.pixel(last[1], last[2]), map.pixel(x, y)].into_iter(), shape)?;
        bodies.push((map.px(x, y), th, r.colour));
    }
    for (p, th, colour) in bodies {
        draw_body(root, p, th, colour, scale)?;
    }
    if let Some((_, [x, y, _])) = plan.reference.as_deref().and_then(|s| state_at(s, time)) {
        let ring = ShapeStyle::from(plot::rgb(RING)).stroke_width(2);
        root.draw(&Circle::new(map.pixel(x, y), (5.5 * scale).round() as i32, ring)).map_err(err)?;
    }
    let stamp = time_stamp(time, plan.speed);
    let at = (i32::try_from(w).unwrap_or(i32::MAX) - 12, TITLE_HEIGHT as i32 / 2);
    root.draw(&Text::new(stamp, at, plot::font(18.0).pos(Pos::new(HPos::Right, VPos::Center)))).map_err(err)
}

// ---------------------------------------------------------------------------------------------
// Palette and encoding

/// `a` moved a fraction `f` of the way to `b`.
fn mix(a: Rgb, b: Rgb, f: f64) -> Rgb {
    let m = |x: u8, y: u8| (f64::from(x) + f * (f64::from(y) - f64::from(x))).round() as u8;
    Rgb(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

/// The global palette: white, black, the controllers' and the reference's exact colours, a
/// 16-step grey ramp with the grid's greys, then each colour's tints towards white (¼, ½, ¾)
/// and its mix with the outline (½). At most 255 entries; the next index is the transparent
/// one.
fn palette(plan: &Plan) -> Vec<Rgb> {
    let white = Rgb(255, 255, 255);
    let mut inks: Vec<Rgb> = plan.robots.iter().map(|r| r.colour).collect();
    inks.push(style::REFERENCE);
    let mut p = vec![white, Rgb(0, 0, 0)];
    p.extend(inks.iter().copied());
    p.extend((0..16u8).map(|k| Rgb(17 * k, 17 * k, 17 * k)));
    p.extend([Rgb(215, 215, 215), Rgb(242, 242, 242), Rgb(120, 120, 120)]);
    for &c in &inks {
        p.extend([0.25, 0.5, 0.75].map(|f| mix(c, white, f)));
        p.push(mix(c, OUTLINE, 0.5));
    }
    let mut out: Vec<Rgb> = Vec::new();
    for c in p {
        if out.len() < 255 && !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

/// The 15-bit colour (5 bits per channel) of a pixel.
fn bucket(r: u8, g: u8, b: u8) -> usize {
    (usize::from(r >> 3) << 10) | (usize::from(g >> 3) << 5) | usize::from(b >> 3)
}

/// For each 15-bit colour, the palette index nearest to its centre (squared RGB distance, the
/// lowest index on ties); each palette colour's own bucket is forced to it (the earlier entry
/// where two share one), so exact colours stay exact.
fn lookup_table(palette: &[Rgb]) -> Vec<u8> {
    let mut table: Vec<u8> = (0..1usize << 15)
        .map(|k| {
            let centre = [(k >> 10) & 31, (k >> 5) & 31, k & 31].map(|c| ((c << 3) | 4) as i32);
            let d = |p: &Rgb| {
                let e = [i32::from(p.0) - centre[0], i32::from(p.1) - centre[1], i32::from(p.2) - centre[2]];
                e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
            };
            palette.iter().enumerate().min_by_key(|(i, p)| (d(p), *i)).map_or(0, |(i, _)| i as u8)
        })
        .collect();
    for (i, p) in palette.iter().enumerate().rev() {
        table[bucket(p.0, p.1, p.2)] = i as u8;
    }
    table
}

/// The delay of frame `k` of `n`, hundredths of a second: frame `k` is shown from `k / fps` to
/// `(k + 1) / fps`, rounded so the delays add up; the last one at least `hold`.
fn delay(k: usize, n: usize, o: &AnimationOptions) -> u16 {
    let at = |k: usize| (100.0 * k as f64 / f64::from(o.fps)).round() as u64;
    let d = at(k + 1) - at(k);
    let d = if k + 1 == n { d.max((100.0 * o.hold).round() as u64) } else { d };
    u16::try_from(d).unwrap_or(u16::MAX)
}

/// The rectangle `(left, top, width, height)` where `a` and `b` (RGB, `w` pixels a row) differ.
fn changed(a: &[u8], b: &[u8], w: usize) -> Option<(usize, usize, usize, usize)> {
    let rows: Vec<usize> = (0..a.len() / (3 * w)).filter(|&y| a[3 * w * y..3 * w * (y + 1)] != b[3 * w * y..3 * w * (y + 1)]).collect();
    let (&top, &bottom) = (rows.first()?, rows.last()?);
    let (mut left, mut right) = (w, 0);
    for &y in &rows {
        let (ra, rb) = (&a[3 * w * y..3 * w * (y + 1)], &b[3 * w * y..3 * w * (y + 1)]);
        if let Some(l) = (0..w).find(|&x| ra[3 * x..3 * x + 3] != rb[3 * x..3 * x + 3]) {
            left = left.min(l);
            let r = (l..w).rev().find(|&x| ra[3 * x..3 * x + 3] != rb[3 * x..3 * x + 3]).unwrap_or(l);
            right = right.max(r);
        }
    }
    Some((left, top, right + 1 - left, bottom + 1 - top))
}

/// A drawing area on an RGB buffer of `size` pixels.
fn on_buffer(buf: &mut [u8], size: (u32, u32)) -> Result<DrawingArea<BitMapBackend<'_>, Shift>, String> {
    Ok(BitMapBackend::with_buffer_and_format(buf, size).map_err(|e| e.to_string())?.into_drawing_area())
}

fn encode(plan: &Plan, o: &AnimationOptions) -> Result<Animation, String> {
    let (w, h) = o.size;
    let (wu, hu) = (w as usize, h as usize);
    // The static parts, then the trails drawn onto them frame by frame.
    let mut trails = vec![255u8; wu * hu * 3];
    let map = {
        let root = on_buffer(&mut trails, (w, h))?;
        let map = draw_static(&root, plan)?;
        root.present().map_err(|e| e.to_string())?;
        map
    };
    let palette = palette(plan);
    let table = lookup_table(&palette);
    let transparent = palette.len() as u8;
    let mut bytes: Vec<u8> = palette.iter().flat_map(|c| [c.0, c.1, c.2]).collect();
    bytes.extend([255, 0, 255]);
    let mut gif = Vec::new();
    let mut encoder = gif::Encoder::new(&mut gif, w as u16, h as u16, &bytes).map_err(|e| e.to_string())?;
    encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| e.to_string())?;
    let mut drawn: Vec<usize> = vec![0; plan.robots.len()];
    let mut frame = vec![0u8; wu * hu * 3];
    let mut previous: Option<Vec<u8>> = None;
    let n = plan.times.len();
    for (k, &time) in plan.times.iter().enumerate() {
        {
            let root = on_buffer(&mut trails, (w, h))?;
            for (r, done) in plan.robots.iter().zip(drawn.iter_mut()) {
                if let Some(i) = index_at(&r.samples, time) {
                    if i > *done {
                        let shape = ShapeStyle::from(plot::rgb(r.colour)).stroke_width(TRAIL_WIDTH);
                        draw_trail(&root, &map, &r.samples[*done..=i], shape)?;
                        *done = i;
                    }
                }
            }
            root.present().map_err(|e| e.to_string())?;
        }
        frame.copy_from_slice(&trails);
        {
            let root = on_buffer(&mut frame, (w, h))?;
            draw_moving(&root, plan, &map, time)?;
            root.present().map_err(|e| e.to_string())?;
        }
        let (rect, buffer) = match &previous {
            None => ((0, 0, wu, hu), frame.chunks_exact(3).map(|p| table[bucket(p[0], p[1], p[2])]).collect::<Vec<u8>>()),
            Some(prev) => match changed(prev, &frame, wu) {
                None => ((0, 0, 1, 1), vec![transparent]),
                Some((l, t, cw, ch)) => {
                    let mut buf = Vec::with_capacity(cw * ch);
                    for y in t..t + ch {
                        for x in l..l + cw {
                            let i = 3 * (y * wu + x);
                            let (p, q) = (&frame[i..i + 3], &prev[i..i + 3]);
                            buf.push(if p == q { transparent } else { table[bucket(p[0], p[1], p[2])] });
                        }
                    }
                    ((l, t, cw, ch), buf)
                }
            },
        };
        let f = gif::Frame {
            delay: delay(k, n, o),
            dispose: gif::DisposalMethod::Keep,
            transparent: previous.is_some().then_some(transparent),
            left: rect.0 as u16,
            top: rect.1 as u16,
            width: rect.2 as u16,
            height: rect.3 as u16,
            buffer: Cow::Owned(buffer),
            ..gif::Frame::default()
        };
        encoder.write_frame(&f).map_err(|e| e.to_string())?;
        match &mut previous {
            Some(p) => p.copy_from_slice(&frame),
            None => previous = Some(frame.clone()),
        }
    }
    encoder.into_inner().map_err(|e| e.to_string())?;
    Ok(Animation { gif, frames: n, fps: o.fps, speed: plan.speed, size: (w, h) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_speeds() {
        assert_eq!(nice_ceil(1.0), 1.0);
        assert_eq!(nice_ceil(2.0), 2.0);
        assert_eq!(nice_ceil(2.003), 2.5);
        assert_eq!(nice_ceil(0.9), 1.0);
        assert_eq!(nice_ceil(8.5), 10.0);
        assert_eq!(nice_ceil(0.013), 0.015);
    }

    #[test]
    fn frame_times_end_at_the_run_and_respect_the_cap() {
        let o = AnimationOptions::default();
        let (t, s) = frame_times(0.0, 5.0, &o);
        assert_eq!((t.len(), s), (101, 1.0));
        assert_eq!(*t.last().unwrap(), 5.0);
        assert!(t.windows(2).all(|w| (w[1] - w[0] - 0.05).abs() < 1e-12));
        // 60 s at most 30 s long: twice as fast, 601 frames.
        let (t, s) = frame_times(0.0, 60.0, &o);
        assert_eq!((t.len(), s), (601, 2.0));
        // Not a whole number of steps: the last frame is the end of the run.
        let (t, _) = frame_times(0.0, 1.01, &o);
        assert_eq!(t.len(), 22);
        assert_eq!(*t.last().unwrap(), 1.01);
        assert_eq!(frame_times(3.0, 3.0, &o).0, vec![3.0]);
    }

    #[test]
    fn delays_add_up_and_the_last_frame_holds() {
        let o = AnimationOptions { fps: 30, hold: 0.0, ..Default::default() };
        let total: u32 = (0..30).map(|k| u32::from(delay(k, 30, &o))).sum();
        assert_eq!(total, 100);
        let o = AnimationOptions::default();
        assert_eq!(delay(0, 10, &o), 5);
        assert_eq!(delay(9, 10, &o), 200);
    }

    #[test]
    fn interpolation_and_heading_on_the_short_arc() {
        let s = vec![[0.0, 0.0, 0.0, 3.0], [1.0, 1.0, 2.0, -3.0], [2.0, f64::NAN, 0.0, 0.0]];
        assert!(state_at(&s, -0.1).is_none());
        let (i, [x, y, th]) = state_at(&s, 0.5).unwrap();
        assert_eq!(i, 0);
        assert!((x - 0.5).abs() < 1e-12 && (y - 1.0).abs() < 1e-12);
        // Halfway from 3 to −3 rad the short way round is through π.
        assert!((th - (3.0 + (2.0 * std::f64::consts::PI - 6.0) / 2.0)).abs() < 1e-12, "{th}");
        assert!(state_at(&s, 2.5).is_none(), "a non-finite last position is not drawn");
        assert_eq!(state_at(&s[..2], 9.0).unwrap().1, [1.0, 2.0, -3.0]);
    }

    #[test]
    fn palette_keeps_exact_colours() {
        let pal = vec![Rgb(255, 255, 255), Rgb(0, 0, 0), Rgb(0x00, 0x9e, 0x73), Rgb(0x7f, 0xbf, 0x7b)];
        let t = lookup_table(&pal);
        for (i, c) in pal.iter().enumerate() {
            assert_eq!(usize::from(t[bucket(c.0, c.1, c.2)]), i);
        }
        assert_eq!(t[bucket(250, 250, 250)], 0);
        assert_eq!(t[bucket(10, 10, 10)], 1);
    }

    #[test]
    fn changed_rectangle() {
        let a = vec![0u8; 4 * 3 * 3];
        let mut b = a.clone();
        assert_eq!(changed(&a, &b, 4), None);
        b[3 * (4 + 2)] = 1; // (x 2, y 1)
        b[3 * (2 * 4 + 1) + 2] = 1; // (x 1, y 2)
        assert_eq!(changed(&a, &b, 4), Some((1, 1, 2, 2)));
    }

    #[test]
    fn bad_options_are_named() {
        for (o, want) in [
            (AnimationOptions { fps: 0, ..Default::default() }, "fps = 0"),
            (AnimationOptions { fps: 51, ..Default::default() }, "1 to 50"),
            (AnimationOptions { speed: f64::NAN, ..Default::default() }, "speed = NaN"),
            (AnimationOptions { speed: -1.0, ..Default::default() }, "speed = -1"),
            (AnimationOptions { max_duration: 0.0, ..Default::default() }, "max_duration = 0"),
            (AnimationOptions { hold: -1.0, ..Default::default() }, "hold = -1"),
            (AnimationOptions { size: (100, 540), ..Default::default() }, "100 × 540"),
        ] {
            let e = check(&o).unwrap_err();
            assert!(e.contains(want), "{e}");
        }
        assert!(check(&AnimationOptions::default()).is_ok());
    }
}
