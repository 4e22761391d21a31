//! # wmr-report — figures and a self-contained HTML report for wmr runs
//!
//! Two layers, both fed only with the simulator's per-tick [`LogRow`]s and plain strings:
//!
//! - [`write_figures`] draws, for one scenario, the seed paper's Figs. 8–16: the x–y trajectory
//!   of every controller against the reference (equal axis scale), the velocity errors `e_c`,
//!   the posture errors `(e_x, e_y, e_θ)`, the NN weights (when a run has NN data), the wheel
//!   torques, the Lyapunov function V₁, and every other signal a controller publishes. Each figure is written twice, as SVG and as PNG. The
//!   PNGs render their text with a font embedded in this crate (a subset of DejaVu Sans, see
//!   `assets/README.md`), so they look the same on a machine with no fonts installed.
//!   The error, torque and trajectory figures also show the steady state after the transient
//!   (zoom panels, a log-scale error norm, torque axes fitted to the steady state, an
//!   error-magnified x–y panel; [`FigureOptions`]).
//! - [`write_boxplots`] and [`write_pareto`] draw the population study's figures: metrics across
//!   replicates as box plots, and tracking error against control effort over gain sweeps.
//! - [`write_forest`] draws a forest plot of verdicts: one row per paired comparison, its mean
//!   difference and interval against a band of ± its margin, coloured and labelled by outcome.
//! - [`envelope`] draws the robustness envelope of `wmr envelope`: a claim × variant grid of
//!   the verdicts' outcomes, and its self-contained page.
//! - [`write_report`] writes one HTML file with no external resources: a first screen with
//!   every claim's outcome and its forest plot, the verdicts with their paired comparisons, the
//!   setup stated once, the Pareto figure, per-scenario
//!   parameters, robot-vs-model differences, metrics, run statuses, the figures (SVG embedded as
//!   `data:` images) and an animated playback of all robots on the x–y plane, with zoom and
//!   follow.
//!
//! A controller keeps its colour in every figure and in the playback ([`style`]). Everything
//! taken from a scenario — names, descriptions, parameters, table cells — is escaped, so a
//! scenario file cannot inject markup into the report or escape the output folder through a
//! file name ([`file_stem`]).
//!
//! ```no_run
//! use std::path::Path;
//! use wmr_report::{write_figures, write_report, Report, ScenarioReport, Series};
//! # let (pd, ct, nn): (Vec<wmr_sim::log::LogRow>, Vec<_>, Vec<_>) = (vec![], vec![], vec![]);
//! use wmr_core::control::nn::NN_SIGNALS;
//! let series = [
//!     Series { controller: "kinematic_pd", rows: &pd, signals: &[] },
//!     Series { controller: "computed_torque", rows: &ct, signals: &[] },
//!     Series { controller: "nn", rows: &nn, signals: &NN_SIGNALS },
//! ];
//! let out = Path::new("out");
//! let figures = write_figures(out, "circle", &series)?;
//! let report = Report {
//!     title: "wmr study".into(),
//!     scenarios: vec![ScenarioReport { name: "circle".into(), figures, series: series.to_vec(), ..Default::default() }],
//!     ..Default::default()
//! };
//! write_report(&out.join("report.html"), &report)?;
//! # Ok::<(), wmr_report::ReportError>(())
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

// Layers, bottom up (no module uses one above it): `style` and `data`; `plot`, the plotting kit
// (font, colours, legends, axes, number format, SVG/PNG backends); `figures` (a scenario's
// figures, `Figure`, `FigureKind`); `study` (verdicts, box plots, Pareto figure); `forest` (the
// verdicts' forest plots); `html` (the report page); `envelope`, `sweep` and `animation` on top.
pub mod animation;
mod data;
pub mod envelope;
mod figures;
mod forest;
mod html;
mod plot;
mod study;
pub mod style;
pub mod sweep;

#[cfg(test)]
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

pub use figures::{write_figures, write_figures_with, Figure, FigureKind, FigureOptions, MAX_POINTS_PER_SERIES};
pub use forest::{outcome_colour, write_forest, ForestOptions};
pub use html::{render_report, write_report, Difference, Envelope, Report, RunStatus, ScenarioReport, StatusLevel, Table, PLAYBACK_HZ};
pub use plot::format_number;
pub use study::{
    pareto_optimal, write_boxplots, write_pareto, BoxStats, Claim, Comparison, Front, MetricSamples, Outcome, ParetoPanel, ParetoPoint,
    Verdict,
};
pub use sweep::{write_sweep_report, SweepReportSpec};
pub use wmr_sim::log::LogRow;

/// The log of one controller's run in a scenario.
#[derive(Clone, Copy, Debug)]
pub struct Series<'a> {
    /// Controller name, e.g. `"kinematic_pd"`, `"computed_torque"`, `"nn"`: it picks the colour
    /// and the legend label ([`style`]).
    pub controller: &'a str,
    /// One row per control tick, in time order.
    pub rows: &'a [LogRow],
    /// The names of the values in each row's [`LogRow::signals`] (the controller's
    /// [`wmr_core::control::Controller::signals`]; `RunRecord::signals` of a run).
    pub signals: &'a [wmr_core::control::Signal],
}

/// Why a figure or the report could not be written. Every variant names the file concerned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// The output folder could not be created.
    #[error("cannot create directory {}: {source}", path.display())]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// A file could not be written (or its temporary file renamed into place).
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// A figure's SVG could not be read back to embed it in the report.
    #[error("cannot read figure {}: {source}", path.display())]
    ReadFigure {
        /// The SVG file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// The plotting library reported an error while drawing a figure.
    #[error("cannot render {}: {message}", path.display())]
    Render {
        /// The figure file being drawn.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// The PNG encoder failed.
    #[error("cannot encode {}: {message}", path.display())]
    Encode {
        /// The PNG file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// The embedded font could not be registered with the plotting library (a build defect,
    /// not a data error).
    #[error("the embedded font is not a valid TrueType font (needed for {})", path.display())]
    Font {
        /// The figure that needed it.
        path: PathBuf,
    },
}

/// The file-name stem for a scenario's figure: `"{stem}_{kind}"`, where `stem` is the one stem
/// every artefact of the scenario starts with ([`wmr_sim::runner::scenario_stem`]: its CSV logs,
/// figures, box plots and animation): the name made safe by [`wmr_sim::io::sanitize`]
/// (`[A-Za-z0-9_-]` only, cut at 64 characters, an 8-digit hash of the original appended
/// whenever a character was replaced or cut), so a name read from a user's scenario file cannot
/// leave the output folder, and two names that differ only in replaced characters (`"a b"`,
/// `"a/b"`) still get different files.
///
/// ```
/// use wmr_report::{file_stem, FigureKind};
/// assert_eq!(file_stem("circle", FigureKind::Trajectory), "circle_trajectory");
/// let s = file_stem("../../etc/passwd", FigureKind::Torques);
/// assert!(s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'));
/// ```
pub fn file_stem(scenario: &str, kind: FigureKind) -> String {
    format!("{}_{}", wmr_sim::runner::scenario_stem(scenario), kind.slug())
}

/// Writes `bytes` to `path` atomically ([`wmr_sim::io::write_atomic`]: a fresh temporary file,
/// synced, renamed into place; a symbolic link at `path` is refused), so a reader never sees a
/// half-written file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    wmr_sim::io::write_atomic(path, bytes).map_err(|source| ReportError::Write { path: path.to_path_buf(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_names_are_kept() {
        assert_eq!(file_stem("straight_line-2", FigureKind::Torques), "straight_line-2_torques");
        assert_eq!(file_stem("circle", FigureKind::NnWeights), "circle_nn_weights");
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1, "a temporary file was left behind");
        let err = write_atomic(&dir.path().join("missing/a.txt"), b"x").unwrap_err();
        assert!(err.to_string().contains("missing"), "{err}");
    }
}
