//! # wmr-report — figures and a self-contained HTML report for wmr runs
//!
//! Two layers, both fed only with the simulator's per-tick [`LogRow`]s and plain strings:
//!
//! - [`write_figures`] draws, for one scenario, the seed paper's Figs. 8–16: the x–y trajectory
//!   of every controller against the reference (equal axis scale), the velocity errors `e_c`,
//!   the posture errors `(e_x, e_y, e_θ)`, the NN weights (when a run has NN data), the wheel
//!   torques and the Lyapunov function V₁. Each figure is written twice, as SVG and as PNG. The
//!   PNGs render their text with a font embedded in this crate (a subset of DejaVu Sans, see
//!   `assets/README.md`), so they look the same on a machine with no fonts installed.
//! - [`write_report`] writes one HTML file with no external resources: verdicts, per-scenario
//!   parameters, robot-vs-model differences, metrics, run statuses, the figures (SVG embedded as
//!   `data:` images) and an animated playback of all robots on the x–y plane.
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
//! let series = [
//!     Series { controller: "kinematic_pd", rows: &pd },
//!     Series { controller: "computed_torque", rows: &ct },
//!     Series { controller: "nn", rows: &nn },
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

mod data;
mod figures;
mod html;
pub mod style;

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

pub use figures::{write_figures, Figure, FigureKind, MAX_POINTS_PER_SERIES};
pub use html::{render_report, write_report, Difference, Report, RunStatus, ScenarioReport, StatusLevel, Table, Verdict, PLAYBACK_HZ};
pub use wmr_sim::log::LogRow;

/// The log of one controller's run in a scenario.
#[derive(Clone, Copy, Debug)]
pub struct Series<'a> {
    /// Controller name, e.g. `"kinematic_pd"`, `"computed_torque"`, `"nn"`: it picks the colour
    /// and the legend label ([`style`]).
    pub controller: &'a str,
    /// One row per control tick, in time order.
    pub rows: &'a [LogRow],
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

/// Longest sanitised scenario name kept in a file name (characters).
const MAX_STEM_CHARS: usize = 64;

/// The file-name stem for a scenario's figure: `"{scenario}_{kind}"`, made of `[A-Za-z0-9_-]`
/// only, so a name read from a user's scenario file cannot leave the output folder.
///
/// Every other character becomes `_`, a leading `-` becomes `_`, an empty name becomes
/// `scenario`, and names are cut at 64 characters. When any of that changed the name, an
/// 8-digit hash of the original is appended (`-1a2b3c4d`), so two names that differ only in
/// replaced characters (`"a b"`, `"a/b"`) still get different files.
///
/// ```
/// use wmr_report::{file_stem, FigureKind};
/// assert_eq!(file_stem("circle", FigureKind::Trajectory), "circle_trajectory");
/// let s = file_stem("../../etc/passwd", FigureKind::Torques);
/// assert!(s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'));
/// ```
pub fn file_stem(scenario: &str, kind: FigureKind) -> String {
    format!("{}_{}", sanitize_name(scenario), kind.slug())
}

/// Sanitises a name to `[A-Za-z0-9_-]` (see [`file_stem`]).
fn sanitize_name(name: &str) -> String {
    let mut out: String =
        name.chars().take(MAX_STEM_CHARS).map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect();
    if out.starts_with('-') {
        out.replace_range(0..1, "_");
    }
    if out.is_empty() {
        out.push_str("scenario");
    }
    if out != name {
        out.push_str(&format!("-{:08x}", fnv1a32(name.as_bytes())));
    }
    out
}

/// 32-bit FNV-1a: a stable hash (unlike `std`'s, which may change between releases).
fn fnv1a32(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0x811c_9dc5_u32, |h, &b| (h ^ u32::from(b)).wrapping_mul(0x0100_0193))
}

/// Writes `bytes` to `path` atomically: to `path.tmp` first, then renamed over `path`, so a
/// reader never sees a half-written file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.flush()
    });
    let result = result.and_then(|()| fs::rename(&tmp, path));
    result.map_err(|source| {
        let _ = fs::remove_file(&tmp);
        ReportError::Write { path: path.to_path_buf(), source }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn safe(s: &str) -> bool {
        !s.is_empty() && !s.starts_with('-') && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    }

    #[test]
    fn plain_names_are_kept() {
        assert_eq!(sanitize_name("straight_line-2"), "straight_line-2");
        assert_eq!(file_stem("circle", FigureKind::NnWeights), "circle_nn_weights");
    }

    #[test]
    fn hostile_names_are_sanitised_and_distinct() {
        let names = ["../x", "..\\x", "a b", "a/b", "a_b-", "", "-rf", ".", "..", "<script>alert(1)</script>", "θ", "a\0b"];
        let stems: Vec<String> = names.iter().map(|n| sanitize_name(n)).collect();
        for s in &stems {
            assert!(safe(s), "{s:?}");
        }
        let mut sorted = stems.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), stems.len(), "{stems:?}");
    }

    #[test]
    fn long_names_are_cut() {
        let long = "x".repeat(1000);
        let s = sanitize_name(&long);
        assert!(s.len() <= MAX_STEM_CHARS + 9 && safe(&s));
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert!(!dir.path().join("a.txt.tmp").exists());
        let err = write_atomic(&dir.path().join("missing/a.txt"), b"x").unwrap_err();
        assert!(err.to_string().contains("missing"), "{err}");
    }
}
