//! Input errors: every message names the file, the key, the value and what was expected.
//! Long decimals in values and expectations are printed compactly ([`compact_numbers`]).
//!
//! A base module: every layer can report with it. The errors of weight files ([`WeightsError`])
//! and of sampled-reference CSVs ([`SampledError`]) are defined here, for [`InputError`] to
//! wrap, and re-exported at their old paths `weights::WeightsError`, `sampled::SampledError`.

use crate::spline::{SplineError, MIN_WAYPOINTS};
use crate::text::compact_numbers;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

/// One problem found in an input file.
#[derive(Clone, Debug, PartialEq)]
pub struct InputIssue {
    /// Dotted key path inside the file (`robot.wheel_radius`, `controller[1].gains.kp`), or the
    /// CSV column; empty when the problem is with the file as a whole.
    pub key: String,
    /// The offending value as written (or as understood), if any.
    pub value: Option<String>,
    /// What was expected, in words.
    pub expected: String,
    /// 1-based line (and column) in the file, when known.
    pub line: Option<(usize, usize)>,
}

impl InputIssue {
    /// An issue about `key` with `value`, expecting `expected`.
    pub fn new(key: impl Into<String>, value: impl fmt::Display, expected: impl Into<String>) -> Self {
        Self { key: key.into(), value: Some(value.to_string()), expected: expected.into(), line: None }
    }
}

/// A value that is accepted but is probably not what was meant (a unit slip: an angle in
/// degrees, a length in millimetres). Never an error: the CLI prints it as `warning: …`.
#[derive(Clone, Debug, PartialEq)]
pub struct InputWarning {
    /// The file (or a built-in scenario's name).
    pub file: String,
    /// Dotted key path inside the file.
    pub key: String,
    /// The value, with its unit as the file's schema reads it (`30 rad`).
    pub value: String,
    /// What is odd about it and what was probably meant (`more than 2π; degrees? write 0.5236`).
    pub message: String,
    /// 1-based line and column in the file, when known.
    pub line: Option<(usize, usize)>,
}

impl fmt::Display for InputWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((l, c)) = self.line {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": key `{}` = {}: {}", self.key, compact_numbers(&self.value), compact_numbers(&self.message))
    }
}

/// Errors reading or checking user input (exit code 2 in the CLI).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A weight file (`docs/weights.md`) that cannot be read or is invalid.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// A sampled-reference CSV that cannot be read or is invalid.
    #[error(transparent)]
    Sampled(#[from] SampledError),
    /// A built-in file that cannot be turned into a TOML table (a defect, reported as input).
    #[error("{file}: {message}")]
    Builtin {
        /// The built-in's name (`builtin:study_line`).
        file: String,
        /// What went wrong.
        message: String,
    },
    /// The file was read but is invalid; all problems found are listed.
    #[error("{}", format_issues(file, issues))]
    Invalid {
        /// The file (or a built-in scenario's name).
        file: String,
        /// Everything wrong with it.
        issues: Vec<InputIssue>,
    },
}

/// An input named on the command line: an existing file path (or any name ending in `.toml`)
/// is read with `load`; anything else is looked up among `builtins` (`(name, text)`) and parsed
/// with `parse(text, "builtin:NAME")`; an unknown name is an error that lists the built-ins.
/// `what` names the kind of input in that message (`"scenario"`, `"sweep"`, `"tune"`).
pub fn file_or_builtin<T>(
    arg: &str,
    builtins: &[(&str, &str)],
    what: &str,
    load: impl FnOnce(&std::path::Path) -> Result<T, InputError>,
    parse: impl FnOnce(&str, &str) -> Result<T, InputError>,
) -> Result<T, InputError> {
    let p = std::path::Path::new(arg);
    if p.exists() || arg.ends_with(".toml") {
        return load(p);
    }
    match builtins.iter().find(|(n, _)| *n == arg) {
        Some((n, text)) => parse(text, &format!("builtin:{n}")),
        None => {
            let names: Vec<&str> = builtins.iter().map(|(n, _)| *n).collect();
            Err(InputError::one(
                arg,
                InputIssue {
                    key: String::new(),
                    value: None,
                    expected: format!("a {what} file or a built-in {what} name ({})", names.join(", ")),
                    line: None,
                },
            ))
        }
    }
}

impl InputError {
    /// An [`InputError::Invalid`] with a single issue.
    pub fn one(file: impl Into<String>, issue: InputIssue) -> Self {
        Self::Invalid { file: file.into(), issues: vec![issue] }
    }

    /// An [`InputError::Io`] for `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io { path: path.to_path_buf(), source }
    }
}

fn format_issues(file: &str, issues: &[InputIssue]) -> String {
    let mut s = String::new();
    for (i, it) in issues.iter().enumerate() {
        if i > 0 {
            s.push('\n');
        }
        s.push_str(file);
        if let Some((l, c)) = it.line {
            s.push_str(&format!(":{l}:{c}"));
        }
        s.push_str(": ");
        if !it.key.is_empty() {
            s.push_str(&format!("key `{}`", it.key));
            if let Some(v) = &it.value {
                s.push_str(&format!(" = {}", compact_numbers(v)));
            }
            s.push_str(": ");
        } else if let Some(v) = &it.value {
            s.push_str(&format!("{}: ", compact_numbers(v)));
        }
        s.push_str("expected ");
        s.push_str(&compact_numbers(&it.expected));
    }
    s
}

/// What can go wrong reading or writing a weight file ([`crate::weights`], which re-exports it).
/// Every variant names the file (`file`: the path as given, or the name passed to
/// [`from_json_str`](crate::weights::from_json_str)) and, where it applies, the key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WeightsError {
    /// The file could not be read.
    #[error("{file}: cannot read the weight file: {source}")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        source: io::Error,
    },
    /// The file (or its temporary file) could not be written or renamed into place.
    #[error("{file}: cannot write the weight file: {source}")]
    Write {
        /// The file.
        file: String,
        /// The I/O error.
        source: io::Error,
    },
    /// Not JSON, or not an object of the expected keys and types: syntax errors, missing keys,
    /// unknown keys, wrong types, and numbers too large for an f64 (serde_json's message).
    #[error("{file}: line {line}, column {column}: {message}")]
    Json {
        /// The file.
        file: String,
        /// 1-based line of the error (0 when serde_json gives none).
        line: usize,
        /// 1-based column of the error (0 when serde_json gives none).
        column: usize,
        /// serde_json's description.
        message: String,
    },
    /// A key holds a well-typed but wrong value (`format`, `version`, `inputs`, `activation`,
    /// `bias_unit`, `hidden`) or a number is not a number.
    #[error("{file}: `{key}` is {found}; expected {expected}")]
    Value {
        /// The file.
        file: String,
        /// The key, e.g. `version` or `w[3][1]`.
        key: String,
        /// What was found, as written in the file.
        found: String,
        /// What was expected, in words.
        expected: String,
    },
    /// `v` or `w` (or one of their rows, named `v[j]`/`w[k]`) has the wrong length.
    #[error("{file}: `{key}` has {found} {unit}; expected {expected} ({why})")]
    Shape {
        /// The file.
        file: String,
        /// `v`, `w`, `v[j]` or `w[k]`.
        key: String,
        /// Length found.
        found: usize,
        /// Length expected.
        expected: usize,
        /// `rows` or `numbers`.
        unit: &'static str,
        /// Why that length.
        why: String,
    },
    /// A weight is NaN or ±∞ (when saving), or `null` where a number belongs (when loading:
    /// JSON has no NaN/∞ and some writers put `null` in their place).
    #[error("{file}: `{key}` is {found}; expected a finite number")]
    NonFinite {
        /// The file.
        file: String,
        /// The entry, e.g. `v[2][5]`.
        key: String,
        /// What was found (`NaN`, `inf`, `null`).
        found: String,
    },
}
/// Pushes an issue `key[i]` for each entry of `xs` that is not finite.
pub(crate) fn check_finite_all(key: &str, xs: &[f64], issues: &mut Vec<InputIssue>) {
    for (i, x) in xs.iter().enumerate() {
        if !x.is_finite() {
            issues.push(InputIssue::new(format!("{key}[{i}]"), x, "a finite number"));
        }
    }
}

/// Pushes an issue `key` when `x` is not a finite number > 0.
pub(crate) fn check_pos(key: String, x: f64, issues: &mut Vec<InputIssue>) {
    if !(x.is_finite() && x > 0.0) {
        issues.push(InputIssue::new(key, x, "a finite number > 0"));
    }
}

/// Largest accepted (by `crate::sampled`) `|wrap(theta − atan2(ẏ, ẋ))|` at a sample, rad (≈ 11.5°).
pub const THETA_TOLERANCE: f64 = 0.2;

/// Why a CSV file cannot make a sampled reference. `file` is the path (or the name given to
/// [`crate::sampled::SampledReference::from_reader`]); `line` is 1-based.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SampledError {
    /// The file cannot be opened.
    #[error("{file}: cannot open: {source}")]
    Open {
        /// File name.
        file: String,
        /// The I/O error.
        source: io::Error,
    },
    /// Reading failed (including text that is not UTF-8).
    #[error("{file}:{line}: cannot read: {source}")]
    Read {
        /// File name.
        file: String,
        /// Line being read.
        line: usize,
        /// The I/O error.
        source: io::Error,
    },
    /// The file ends before a header line (empty, or only blank lines and comments).
    #[error("{file}:{line}: end of file before the header line (expected \"t,x,y\" or \"t,x,y,theta\")")]
    NoHeader {
        /// File name.
        file: String,
        /// Last line of the file (1 for an empty file).
        line: usize,
    },
    /// The first line that is not a comment holds data, not the header.
    #[error("{file}:{line}: expected the header line \"t,x,y\" or \"t,x,y,theta\", found data \"{found}\"")]
    MissingHeader {
        /// File name.
        file: String,
        /// The line.
        line: usize,
        /// Its text.
        found: String,
    },
    /// The header stops before a required column.
    #[error("{file}:{line}: header lacks column \"{column}\" (expected \"t,x,y\" or \"t,x,y,theta\")")]
    MissingColumn {
        /// File name.
        file: String,
        /// The header line.
        line: usize,
        /// The missing column's name.
        column: &'static str,
    },
    /// A header column has the wrong name (or is out of order).
    #[error("{file}:{line}: header column {position} is \"{found}\", expected \"{expected}\"")]
    WrongColumn {
        /// File name.
        file: String,
        /// The header line.
        line: usize,
        /// 1-based position in the header.
        position: usize,
        /// The name found.
        found: String,
        /// The name expected there.
        expected: &'static str,
    },
    /// The header has a column after `t,x,y,theta`.
    #[error("{file}:{line}: header column {position} \"{found}\" is one too many (expected \"t,x,y\" or \"t,x,y,theta\")")]
    ExtraColumn {
        /// File name.
        file: String,
        /// The header line.
        line: usize,
        /// 1-based position in the header.
        position: usize,
        /// The name found.
        found: String,
    },
    /// A data line has fewer fields than the header.
    #[error("{file}:{line}: column \"{column}\" is missing (the line has {found} fields, the header {expected})")]
    MissingField {
        /// File name.
        file: String,
        /// The line.
        line: usize,
        /// The first missing column.
        column: &'static str,
        /// Number of fields on the line.
        found: usize,
        /// Number of header columns.
        expected: usize,
    },
    /// A data line has more fields than the header.
    #[error("{file}:{line}: column {position}: unexpected field \"{text}\" (the header has {expected} columns)")]
    ExtraField {
        /// File name.
        file: String,
        /// The line.
        line: usize,
        /// 1-based position of the first extra field.
        position: usize,
        /// Its text.
        text: String,
        /// Number of header columns.
        expected: usize,
    },
    /// A field is not a number.
    #[error("{file}:{line}: column \"{column}\": \"{text}\" is not a number")]
    NotANumber {
        /// File name.
        file: String,
        /// The line.
        line: usize,
        /// The column.
        column: &'static str,
        /// The field's text.
        text: String,
    },
    /// A field is NaN or infinite.
    #[error("{file}:{line}: column \"{column}\": {value} is not finite")]
    NonFinite {
        /// File name.
        file: String,
        /// The line.
        line: usize,
        /// The column.
        column: &'static str,
        /// The value.
        value: f64,
    },
    /// A time is not greater than the one before.
    #[error("{file}:{line}: column \"t\": t = {t} is not greater than the previous t = {prev} (line {prev_line})")]
    NotIncreasing {
        /// File name.
        file: String,
        /// The line.
        line: usize,
        /// The time on this line, s.
        t: f64,
        /// The previous time, s.
        prev: f64,
        /// The previous data line.
        prev_line: usize,
    },
    /// Fewer data rows than a spline needs.
    #[error("{file}:{line}: end of file after {rows} data row(s), at least {MIN_WAYPOINTS} are needed")]
    TooFewRows {
        /// File name.
        file: String,
        /// Last line of the file.
        line: usize,
        /// Number of data rows read.
        rows: usize,
    },
    /// `theta` disagrees with the direction of motion of the spline through `(x, y)`.
    #[error(
        "{file}:{line}: column \"theta\": {theta} rad differs from the direction of motion {heading} rad by {diff} rad \
         (more than {THETA_TOLERANCE} rad; is theta in degrees, or the robot driving backwards?)"
    )]
    ThetaMismatch {
        /// File name.
        file: String,
        /// The line.
        line: usize,
        /// `theta` on this line, rad.
        theta: f64,
        /// `atan2(ẏ, ẋ)` of the spline at this sample, rad.
        heading: f64,
        /// `wrap(theta − heading)`, rad.
        diff: f64,
    },
    /// A spline error that has no line (cannot happen for data read from a file; kept so that no
    /// error is lost).
    #[error("{file}: {source}")]
    Spline {
        /// File name.
        file: String,
        /// The spline's error.
        source: SplineError,
    },
}
